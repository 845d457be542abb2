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


def _mode(target: pathlib.Path) -> int:
    """The permission bits the file gets: an existing file's, else 0o666 less the umask."""
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (temporary file + rename).

    Raises
    ------
    InputError
        If the file cannot be written (missing folder, no permission …): exit status 2.
    """
    from .errors import InputError

    target = pathlib.Path(path)
    if not str(path) or target.is_dir():
        raise InputError(f"cannot write {str(path)!r}: expected a file name", field="output")
    folder = target.parent if str(target.parent) else pathlib.Path(".")
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise InputError(f"cannot write {str(path)!r} ({exc.strerror})", field="output") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, _mode(target))   # mkstemp makes 0600; give the file ordinary permissions
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise InputError(f"cannot write {str(path)!r} ({exc.strerror})", field="output") from None
        raise


def make_dir(path: str | os.PathLike) -> pathlib.Path:
    """Create folder ``path`` (and parents) if needed.

    Raises
    ------
    InputError
        If it cannot be created (a file of that name exists, no permission …).
    """
    from .errors import InputError

    p = pathlib.Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder {str(path)!r} ({exc.strerror})", field="out-dir") from None
    return p
