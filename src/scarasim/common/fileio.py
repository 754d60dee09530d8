"""Atomic output files: written under a temporary name beside the target, then renamed."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterable


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    A crash or an exception leaves ``path`` as it was (absent or the old version).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; outputs follow the umask
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: str | os.PathLike, text: str | Iterable[bytes]) -> None:
    """Write a text file atomically: ``text`` whole, or an iterable of its UTF-8 encoded
    pieces written one after the other (a long text, such as a run's CSV, never held whole)."""
    with atomic_path(path) as tmp:
        if isinstance(text, str):
            tmp.write_text(text, encoding="utf-8")
            return
        with open(tmp, "wb") as fh:
            for piece in text:
                fh.write(piece)


def save_figure(fig, path: str | os.PathLike, **kwargs) -> None:
    """``fig.savefig`` atomically (the format follows the target's suffix)."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, **kwargs)
