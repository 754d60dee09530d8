"""Process-wide requests the command line makes before the heavy modules load.

``scarasim`` sets :data:`announce_compilation` on a terminal; ``common.jit`` reads it when it
loads (so ``scarasim fk``, which never loads numba, pays nothing for it).
"""

from __future__ import annotations

#: Say once on stderr when a simulation kernel really compiles (a cache miss).
announce_compilation = False
