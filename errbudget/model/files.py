"""Reading model files safely, and the model files shipped with the package."""

from __future__ import annotations

import hashlib
import os
import pathlib
import stat

from ..errors import InputError

#: Largest model file errbudget reads, bytes (the shipped ones are a few kB).
MAX_FILE_SIZE = 1 << 20


def read_text(path, *, what: str = "model file", max_size: int = MAX_FILE_SIZE) -> str:
    """The text of a regular file (:func:`read_text_hashed` without the hash)."""
    return read_text_hashed(path, what=what, max_size=max_size)[0]


def sha256_hex(data: bytes) -> str:
    """The SHA-256 of ``data`` as 64 lower-case hexadecimal digits."""
    return hashlib.sha256(data).hexdigest()


def read_text_hashed(path, *, what: str = "model file", max_size: int = MAX_FILE_SIZE) -> tuple[str, str]:
    """The text of a regular file and the SHA-256 (hex) of its bytes as read (before decoding).

    The text is that of at most ``max_size`` bytes (default :data:`MAX_FILE_SIZE`), UTF-8 (a BOM is dropped).

    Checks the file before reading it, so a FIFO, a device such as /dev/zero or
    a huge file is refused instead of hanging or filling memory.

    Raises
    ------
    InputError
        Naming the file and what was expected.
    """
    name = str(path)
    try:
        st = os.stat(path)
    except OSError as exc:
        raise InputError(f"cannot read the {what} ({exc.strerror})", source=name) from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a directory" if stat.S_ISDIR(st.st_mode) else "a FIFO" if stat.S_ISFIFO(st.st_mode)
                else "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else "a special file")
        raise InputError(f"expected a regular file, found {kind}", source=name)
    if st.st_size > max_size:
        raise InputError(f"expected a {what} of at most {max_size} bytes, found {st.st_size} bytes",
                         source=name)
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_size + 1)
    except OSError as exc:
        raise InputError(f"cannot read the {what} ({exc.strerror})", source=name) from None
    if len(data) > max_size:
        raise InputError(f"expected a {what} of at most {max_size} bytes", source=name)
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise InputError("expected UTF-8 text, found UTF-16 (save the file as UTF-8)", source=name)
    try:
        return data.decode("utf-8-sig"), sha256_hex(data)
    except UnicodeDecodeError as exc:
        raise InputError(f"expected UTF-8 text, found the byte 0x{data[exc.start]:02x} at offset {exc.start}",
                         source=name) from None


#: The built-in default model: the report's type-1 example system.
DEFAULT_MODEL = "type1-paper"


def shipped_models() -> dict[str, pathlib.Path]:
    """The model files inside the package, by name (file stem)."""
    here = pathlib.Path(__file__).parent.parent / "models"
    return {p.stem: p for p in sorted(here.glob("*.toml"))}

