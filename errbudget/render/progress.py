"""Progress on stderr: a bar on a terminal, a plain line every 10 % in CI logs.

Progress is never written to stdout, which carries the data.
"""

from __future__ import annotations

import sys


class Progress:
    """A ``callback(done, total)`` for long library calls (:func:`errbudget.engine.montecarlo.simulate`).

    Parameters
    ----------
    label : str
        What is being done, e.g. ``"simulating 1000 runs"``.
    stream : file-like, optional
        Where to write; standard error by default.

    Examples
    --------
    >>> import io
    >>> buf = io.StringIO()
    >>> with Progress("simulating 10 runs", stream=buf) as p:
    ...     for k in range(1, 11):
    ...         p(k, 10)
    >>> buf.getvalue().splitlines()[:2]
    ['errbudget: simulating 10 runs: 10%', 'errbudget: simulating 10 runs: 20%']
    """

    WIDTH = 30

    def __init__(self, label: str, *, stream=None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._tenth = 0
        self._drawn = False

    def __call__(self, done: int, total: int) -> None:
        """Report that ``done`` of ``total`` units of work are finished."""
        if total <= 0:
            return
        if self.tty:
            filled = (self.WIDTH * done) // total
            bar = "#" * filled + "-" * (self.WIDTH - filled)
            self.stream.write(f"\rerrbudget: {self.label} [{bar}] {100 * done // total:3d}%")
            self.stream.flush()
            self._drawn = True
            return
        tenth = (10 * done) // total
        if tenth > self._tenth:
            self.stream.write(f"errbudget: {self.label}: {10 * tenth}%\n")
            self.stream.flush()
            self._tenth = tenth

    def close(self) -> None:
        """End the bar's line (on a terminal)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
