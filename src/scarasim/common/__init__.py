"""The ground floor: what every layer uses and nothing of the physics.

Errors a user can cause (``errors``), atomic output files (``fileio``), the compile switches
(``jit``), the input files' field trees, checks and JSON Schema (``schema``).  Rule: imports
nothing else of scarasim.
"""
