"""`scarasim workspace --plot FILE`: the suffix picks the format; one matplotlib's Agg cannot
write is a one-line error before anything is computed or written."""

from __future__ import annotations

import pytest

from scarasim import cli


@pytest.mark.parametrize("name", ["out.txt", "out.jpeg", "out", "out.png.bak"])
def test_unsupported_suffix_is_one_line_and_writes_nothing(tmp_path, capsys, name):
    target = tmp_path / name
    code = cli.main(["workspace", "paper", "--plot", str(target)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err == (f"scarasim workspace: error: --plot {target}: must end in .png, .pdf or "
                   ".svg (the figure's format follows the suffix)\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name, magic", [("ws.pdf", b"%PDF"), ("ws.SVG", b"<?xml"),
                                         ("ws.png", b"\x89PNG")])
def test_supported_suffixes_write_that_format(tmp_path, capsys, name, magic):
    target = tmp_path / name
    assert cli.main(["workspace", "paper", "--plot", str(target)]) == 0
    assert target.read_bytes()[:len(magic)] == magic
    assert f"wrote {target}" in capsys.readouterr().out
