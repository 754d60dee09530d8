"""MkDocs hook: fills the generated parts of the pages while the site is built.

A line ``<!-- generated: schema robot -->`` (or ``job``, ``study``) becomes the key tables of
that file kind (``gen_schema.py``), ``<!-- generated: cli -->`` the command-line reference
(``gen_cli.py``).  Both are read off the package itself, so the site says what the code does.
An unknown marker stops the build.  Each tutorial notebook ``tutorials/NAME.ipynb`` also
becomes the page ``tutorials/NAME.md`` (``gen_notebooks.py``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import gen_cli  # noqa: E402  (found through the line above)
import gen_notebooks  # noqa: E402
import gen_schema  # noqa: E402
from mkdocs.structure.files import File  # noqa: E402

MARKER = re.compile(r"^<!-- generated: (?P<what>[a-z ]+?) -->$", re.MULTILINE)


def _generated(what: str, page: str) -> str:
    words = what.split()
    if words == ["cli"]:
        return gen_cli.cli_markdown()
    if len(words) == 2 and words[0] == "schema" and words[1] in gen_schema.SCHEMAS:
        return gen_schema.schema_markdown(words[1])
    raise ValueError(f"{page}: unknown marker '<!-- generated: {what} -->'; "
                     f"allowed: cli, schema robot|job|study")


def expand(markdown: str, page: str = "<page>") -> str:
    """``markdown`` with every generated marker replaced by its content."""
    return MARKER.sub(lambda m: _generated(m["what"], page), markdown)


def on_page_markdown(markdown: str, page, config, files) -> str:
    return expand(markdown, page.file.src_uri)


def on_files(files, config):
    for notebook in [f for f in files if f.src_uri.startswith("tutorials/")
                     and f.src_uri.endswith(".ipynb")]:
        page = notebook.src_uri.removesuffix(".ipynb") + ".md"
        files.append(File.generated(config, page,
                                    content=gen_notebooks.notebook_markdown(notebook.abs_src_path)))
    return files
