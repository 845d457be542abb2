"""A sweep streamed to a CSV file as its chunks finish, and an interrupted one resumed.

The rows go to ``FILE.part`` beside the output file, chunk by chunk in grid
order (a chunk is written once every chunk before it is done), and the part
file is renamed to ``FILE`` when the last row is in: so ``FILE`` only ever
appears complete, while a study that does not fit in memory still runs, and an
interrupted one leaves every finished row in ``FILE.part``. With ``resume`` the
part file (or a complete ``FILE``) is read back: its header must be this
sweep's header and every row's parameter values the grid's values at that row
(else :class:`~errbudget.errors.InputError`, exit 2), a torn last line is
dropped, and only the points after the last complete row are computed.

The bytes are those of :func:`errbudget.render.tables.render_sweep` with
``"csv"`` for the whole grid, whether the file was written in one run or resumed.

One run at a time streams into a part file: a run takes an exclusive lock on
``FILE.part.lock`` (holding its process id) before it reads or writes
``FILE.part`` and removes it when it ends, so a second run on the same file,
``--resume`` included, is refused with an :class:`~errbudget.errors.InputError`
naming the first run's process id (exit 2) instead of interleaving its rows.
"""

from __future__ import annotations

import csv
import fcntl
import io
import os
import pathlib
import time

from ..design.metrics import MetricValue
from ..design.sweep import result_of
from ..design.sweep_evaluation import SweepJob
from ..errors import InputError
from ..model.keys import display
from .output import is_input, write_bytes
from .writers import columns_of, csv_dialect, csv_text

#: Suffix of the file an unfinished sweep streams into.
PART_SUFFIX = ".part"
#: Suffix (after :data:`PART_SUFFIX`) of the lock file of the run streaming into a part file.
LOCK_SUFFIX = ".lock"


class PartLock:
    """An exclusive lock on ``part`` for this process: ``flock`` on ``part + ".lock"``, which holds the pid.

    The lock file is removed on :meth:`release`; a run that finds it unlocked (left by a run that was
    killed) takes it over. After locking, the file is checked to still be the one at that name (a run
    releasing it may have removed it in between), else locking starts again.

    Raises
    ------
    InputError
        When another process holds the lock (exit status 2), naming its pid.
    """

    def __init__(self, part: pathlib.Path):
        self.part = part
        self.path = part.with_name(part.name + LOCK_SUFFIX)
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            except OSError as exc:
                raise InputError(f"cannot write {str(self.path)!r} ({exc.strerror or exc})", field="output") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = self._holder(fd)
                os.close(fd)
                raise InputError(f"cannot write {str(part)!r}: another errbudget run ({holder}) is streaming into "
                                 "it; wait for it to finish or stop it, then run again (with --resume to "
                                 "continue its rows)", field="output") from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except OSError:
                same = False
            if same:
                break
            os.close(fd)                    # removed by the run that held it: lock the new one
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self.fd: int | None = fd

    @staticmethod
    def _holder(fd: int) -> str:
        """``pid N`` of the run holding the lock (read from the file; it writes it right after locking)."""
        for _ in range(50):
            text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            if text.isdigit():
                return f"pid {text}"
            time.sleep(0.01)
        return "pid unknown"

    def release(self) -> None:
        """Remove the lock file and unlock (idempotent)."""
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None


def csv_rows(job: SweepJob, first: int, values) -> str:
    """The CSV lines (no header) of grid points ``first …`` with metric ``values``."""
    text = csv_text(columns_of(result_of(job, first, values).rows()))
    return text.split("\n", 1)[1]


def csv_header(job: SweepJob) -> str:
    """The sweep's CSV header line, with its newline."""
    dummy = [tuple(MetricValue(0.0, 0.0) for _ in job.metrics)]
    return csv_text(columns_of(result_of(job, 0, dummy).rows())).split("\n", 1)[0] + "\n"


class CsvStream:
    """Stream ``job`` to the CSV file ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        The output file (a regular file or a new name).
    job : SweepJob
        From :func:`errbudget.design.sweep.prepare`.
    resume : bool
        Continue from ``path + ".part"`` (or a complete ``path``) instead of starting afresh.

    Attributes
    ----------
    part : pathlib.Path
        The file rows are streamed into.
    done, total : int
        Grid points written so far, and in all.
    resumed : int
        Points that were already in the file when the run started.
    """

    def __init__(self, path, job: SweepJob, *, resume: bool = False):
        self.path = str(path)
        self.target = pathlib.Path(os.path.realpath(path))
        if is_input(str(self.target)):
            raise InputError(f"cannot write {self.path!r}: it is an input of this command (a model or record file); "
                             "choose another output file", field="output")
        self.part = self.target.with_name(self.target.name + PART_SUFFIX)
        self.job = job
        self.total = job.size
        self.header = csv_header(job)
        self.lock = PartLock(self.part)             # before the part file is read or written
        try:
            self.resumed = self._existing() if resume else 0
        except BaseException:
            self.lock.release()
            raise
        self.done = self.resumed

    def _existing(self) -> int:
        """Rows already finished (checked against the grid); the part file truncated to them."""
        source = self.part if self.part.exists() else self.target if self.target.exists() else None
        if source is None:
            return 0
        try:
            data = source.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot read {str(source)!r} to resume ({exc})", field="resume") from None
        complete = data[:data.rfind("\n") + 1]           # a torn last line (killed mid-write) is dropped
        if not complete.startswith(self.header):
            found = complete.split("\n", 1)[0]
            raise InputError(f"{str(source)!r} does not hold this sweep: expected the header "
                             f"{self.header.strip()!r}, found {found!r}; remove it or run without --resume",
                             field="resume")
        separator, decimal = csv_dialect()               # the dialect it is written in (--csv-dialect)
        rows = list(csv.reader(io.StringIO(complete[len(self.header):]), delimiter=separator))
        if len(rows) > self.total:
            raise InputError(f"{str(source)!r} has {len(rows)} rows, more than this sweep's {self.total} grid "
                             "points; remove it or run without --resume", field="resume")
        width = len(self.header.rstrip("\n").split(separator))
        for i, row in enumerate(rows):
            point = [display(v.key, x) for v, x in zip(self.job.varies, self.job.point(i))]
            try:
                same = len(row) == width and all(float(c.replace(decimal, ".")) == x for c, x in zip(row, point))
            except ValueError:
                same = False
            if not same:
                raise InputError(f"{str(source)!r} row {i + 2}: expected the grid point "
                                 f"{', '.join(repr(x) for x in point)} of this sweep, found {','.join(row)!r}; "
                                 "remove it or run without --resume", field="resume")
        text = complete.encode("utf-8")
        try:
            if source == self.part:
                with open(self.part, "r+b") as fh:
                    fh.truncate(len(text))
            else:
                self.part.write_bytes(text)
        except OSError as exc:
            raise InputError(f"cannot write {str(self.part)!r} ({exc.strerror or exc})", field="output") from None
        return len(rows)

    def run(self, chunks, *, progress=None) -> None:
        """Stream the missing points as ``chunks`` yields them; rename the part file to the output when complete.

        ``chunks`` is :func:`errbudget.design.sweep.sweep_chunks` of the job from point :attr:`done`
        on: pairs ``((first, stop), values)`` in grid order (the computing stays with the caller;
        this only writes). ``progress(done, total)`` is called after every chunk. An interrupt (or an
        exception after the first row) leaves the part file with every row finished before it; a
        failure before any row (an unreachable scheduler) leaves no file.
        """
        try:
            self._stream(chunks, progress)
        finally:
            self.lock.release()

    def _stream(self, chunks, progress) -> None:
        if not self.resumed:
            write_bytes(self.part, self.header.encode("utf-8"))
        try:
            with self._file() as fh:
                for (a, b), values in chunks:
                    self._write(fh, csv_rows(self.job, a, values))
                    self.done = b
                    if progress is not None:
                        progress(b, self.total)
            self._io(os.replace, self.part, self.target)
        except BaseException as exc:
            if not isinstance(exc, KeyboardInterrupt) and not self.resumed and self.done == 0:
                self.part.unlink(missing_ok=True)        # failed before any row (e.g. no scheduler): no output
            raise

    def _io(self, op, *args):
        """A file operation on the part file; OSError -> InputError naming it (exit 2)."""
        try:
            return op(*args)
        except OSError as exc:
            raise InputError(f"cannot write {str(self.part)!r} ({exc.strerror or exc})", field="output") from None

    def _file(self):
        return self._io(open, self.part, "a", -1, "utf-8", None, "")

    def _write(self, fh, text: str) -> None:
        def write():
            fh.write(text)
            fh.flush()

        self._io(write)
