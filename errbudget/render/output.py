"""Writing results: to stdout, or atomically to a file.

A regular file is written to a temporary file in the same folder and renamed
over the target only when the whole text exists, so a failing command leaves no
partial (or truncated) output file behind. Three cases are not a plain rename:

* a **symbolic link** is written *through*: the temporary file goes next to the
  link's final target and replaces that, so the link stays a link;
* a **special file** — a character or block device (``/dev/null``, a
  terminal), a FIFO that a process reads — is opened and written directly:
  renaming over it would replace the device node with a regular file (which
  root is allowed to do); ``/dev/stdout`` is a link to whatever stdout is and is
  handled by these two rules. A FIFO that no process opens for reading within
  :data:`FIFO_WAIT` seconds is refused (writing would wait for ever), and so is a
  socket;
* a name ending in ``/`` names a folder and is refused (it is not written as a
  file of that name);
* a file the command **reads** (the model file, registered with :func:`protect`)
  is refused, so ``-o model.toml`` cannot overwrite its own input.

Every failure to write — a missing folder, no permission, a name too long for
the file system, a full device, a closed or broken stdout — is an
:class:`~errbudget.errors.InputError` (exit status 2) with one line naming the
file, never a traceback.
"""

from __future__ import annotations

import contextvars
import errno
import fcntl
import os
import pathlib
import stat
import sys
import tempfile
import time

from ..errors import InputError

#: Real paths of the files the running command reads (see :func:`protect`).
_PROTECTED: contextvars.ContextVar[tuple[str, ...]] = contextvars.ContextVar("errbudget_protected", default=())

#: Seconds a FIFO output is given to have a reader before it is refused.
FIFO_WAIT = 1.0

#: Characters of the target's name kept in the temporary file's name (a long name must not
#: make the temporary name too long for the file system when the target's own name fits).
_TMP_NAME_CHARS = 40


def protect(path: str | os.PathLike) -> None:
    """Register ``path`` as an input of the running command: writing output onto it is refused."""
    _PROTECTED.set(_PROTECTED.get() + (os.path.realpath(path),))


def reset_protected() -> contextvars.Token:
    """Start a command with no protected inputs; returns the token to restore the previous state."""
    return _PROTECTED.set(())


def restore_protected(token: contextvars.Token) -> None:
    """Undo :func:`reset_protected` at the end of a command."""
    _PROTECTED.reset(token)


def _reason(exc: BaseException) -> str:
    return getattr(exc, "strerror", None) or " ".join(str(exc).split()) or type(exc).__name__


def _silence_stdout() -> None:
    """Point file descriptor 1 at /dev/null, so that the interpreter's final flush of the text
    that could not be written does not fail again (with a second message and exit status 120)."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(fd, sys.stdout.fileno())
        finally:
            os.close(fd)
    except (OSError, ValueError, AttributeError):
        pass


def write_text(path: str | os.PathLike | None, text: str) -> None:
    """Write ``text`` to ``path`` atomically; ``None`` or ``"-"`` means stdout.

    Raises
    ------
    InputError
        If it cannot be written; for stdout: closed, on a full device, or a
        pipe whose reader has gone (a gate's verdict must not be lost silently).
    """

    if path is None or str(path) == "-":
        stream = sys.stdout
        if stream is None:   # the process was started with file descriptor 1 closed
            raise InputError("cannot write to stdout: it is closed", field="output")
        try:
            stream.write(text)
            stream.flush()
        except (OSError, ValueError) as exc:   # ValueError: I/O operation on a closed file
            _silence_stdout()
            raise InputError(f"cannot write to stdout ({_reason(exc)})", field="output") from None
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


def is_input(real: str) -> bool:
    """Whether the resolved path ``real`` is an input of this command (a model or record file, or a hard link to one)."""
    for p in _PROTECTED.get():
        if p == real:
            return True
        try:
            if os.path.samefile(p, real):   # a hard link to the input
                return True
        except OSError:
            pass
    return False


def check_writable(path: str | os.PathLike, *, field: str = "output"):
    """Refuse, before anything is computed or written, a ``path`` that :func:`write_bytes` could not
    write: an empty name, a folder, an input of the command (the model file), a missing folder, or
    one that cannot be looked up (name too long, no permission). Returns its ``os.stat`` (None for a
    new file) and its real path.

    Raises
    ------
    InputError
        Exit status 2, naming ``field`` (``output`` for ``-o``, ``--plot`` …).
    """

    if not str(path):
        raise InputError("cannot write '': expected a file name", field=field)
    if str(path).endswith(os.sep) or (os.altsep and str(path).endswith(os.altsep)):
        raise InputError(f"cannot write {str(path)!r}: expected a file name, found a folder name (it ends in "
                         f"{str(path)[-1]!r})", field=field)
    try:
        st = os.stat(path)   # follows symbolic links, including /proc's (/dev/stdout -> a pipe)
    except FileNotFoundError:
        st = None
    except OSError as exc:   # ENAMETOOLONG, ELOOP, EACCES …
        raise InputError(f"cannot write {str(path)!r} ({_reason(exc)})", field=field) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise InputError(f"cannot write {str(path)!r}: expected a file name", field=field)
    if st is not None and stat.S_ISSOCK(st.st_mode):
        raise InputError(f"cannot write {str(path)!r}: expected a regular file or a device, found a socket",
                         field=field)
    real = pathlib.Path(os.path.realpath(path))   # the final target of every symbolic link
    if is_input(str(real)):
        raise InputError(f"cannot write {str(path)!r}: it is an input of this command (a model or record file); "
                         "choose another output file", field=field)
    if st is None and not real.parent.is_dir():
        raise InputError(f"cannot write {str(path)!r} (no folder {str(real.parent)!r})", field=field)
    return st, real


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path``: atomically (temporary file + rename) for a regular file,
    through a symbolic link to its target, directly to a device or FIFO.

    Raises
    ------
    InputError
        If the file cannot be written (:func:`check_writable`; no permission, full device …)
        or is an input of the command: exit status 2.
    """

    def fail(reason: str) -> InputError:
        return InputError(f"cannot write {str(path)!r} ({reason})", field="output")

    st, real = check_writable(path)
    if st is not None and stat.S_ISFIFO(st.st_mode):      # a FIFO: in place, and only with a reader
        try:
            fd = _open_fifo(path)
        except OSError as exc:
            raise fail(_reason(exc)) from None
        if fd is None:
            raise InputError(f"cannot write {str(path)!r}: it is a FIFO that no process reads (waited "
                             f"{FIFO_WAIT:g} s; writing would wait for ever)", field="output")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
        except OSError as exc:
            raise fail(_reason(exc)) from None
        return
    if st is not None and not stat.S_ISREG(st.st_mode):   # a device: write in place
        try:
            with open(path, "wb") as fh:
                fh.write(data)
        except OSError as exc:
            raise fail(_reason(exc)) from None
        return
    folder = real.parent
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{real.name[:_TMP_NAME_CHARS]}.", suffix=".tmp")
    except OSError as exc:
        raise fail(_reason(exc)) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, _mode(real))   # mkstemp makes 0600; give the file ordinary permissions
        os.replace(tmp, real)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise fail(_reason(exc)) from None
        raise


def _open_fifo(path) -> int | None:
    """A blocking write descriptor of FIFO ``path`` once a process reads it, or None after :data:`FIFO_WAIT` s.

    Opening a FIFO for writing without ``O_NONBLOCK`` waits until a reader opens it; with it, the
    open fails at once (ENXIO) while there is none, so it is tried again until the deadline.
    """
    deadline = time.monotonic() + FIFO_WAIT
    while True:
        try:
            fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno != errno.ENXIO:
                raise
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.02)
            continue
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        return fd


def refuse_same_file(files: dict) -> None:
    """Refuse two outputs of one command on one file: ``files`` maps each option to its path (None and
    ``-``, stdout, are left out), e.g. ``{"-o": "g.xml", "--junit": "g.xml"}``.

    Raises
    ------
    InputError
        Naming both options and the file (exit status 2): the second write would replace the first.
    """
    seen: dict[str, str] = {}
    for option, path in files.items():
        if path is None or str(path) == "-":
            continue
        real = os.path.realpath(path)
        for other, other_real in seen.items():
            same = other_real == real
            if not same:
                try:
                    same = os.path.samefile(other_real, real)
                except OSError:
                    pass
            if same:
                raise InputError(f"{other} and {option} name the same file {str(path)!r}: give two files "
                                 "(the second write would replace the first)", field=option)
        seen[option] = real


def make_dir(path: str | os.PathLike) -> pathlib.Path:
    """Create folder ``path`` (and parents) if needed.

    Raises
    ------
    InputError
        If it cannot be created (a file of that name exists, no permission …).
    """

    p = pathlib.Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the folder {str(path)!r} ({_reason(exc)})", field="out-dir") from None
    return p

