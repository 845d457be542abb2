"""Writing results: to stdout, or atomically to a file.

A file is written to a temporary file in the same folder and renamed over the
target only when the whole text exists, so a failing command leaves no partial
(or truncated) output file behind.
"""

from __future__ import annotations

import os
import pathlib
import sys
import tempfile


def write_text(path: str | os.PathLike | None, text: str) -> None:
    """Write ``text`` to ``path`` atomically; ``None`` or ``"-"`` means stdout."""
    if path is None or str(path) == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    write_bytes(path, text.encode("utf-8"))


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file + rename)."""
    target = pathlib.Path(path)
    folder = target.parent if str(target.parent) else pathlib.Path(".")
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
