"""The tutorial notebooks as Markdown pages of the site.

The notebooks are stored without outputs (the test suite runs them), so a page shows what a
reader runs: the text cells as they are, the code cells as Python blocks, and a link to the
``.ipynb`` file to download.  Written here rather than with a notebook plugin so that the pages
load nothing from outside the site (the plugins' templates import scripts from a CDN).
Used by ``docs/hooks.py``.
"""

from __future__ import annotations

import json
from pathlib import Path


def _source(cell: dict) -> str:
    text = cell.get("source", "")
    return ("".join(text) if isinstance(text, list) else text).strip("\n")


def notebook_markdown(path: str | Path) -> str:
    """Markdown of the notebook at ``path``: its cells in order, then a download link."""
    path = Path(path)
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    out = []
    for cell in cells:
        text = _source(cell)
        if cell["cell_type"] == "code":
            out.append(f"```python\n{text}\n```")
        elif cell["cell_type"] == "markdown":
            out.append(text)
    note = (f'!!! note "Run it yourself"\n    This page is the notebook [`{path.name}`]'
            f"({path.name}) without its outputs.  Download it and run it in Jupyter, or run "
            "every tutorial as a test: `pytest --nbmake docs/tutorials` (the `test` extra "
            "installs nbmake and the kernel).")
    out.insert(1 if out and out[0].startswith("# ") else 0, note)
    return "\n\n".join(out) + "\n"
