"""Single-threaded BLAS around long propagations (tiny matrices under threaded OpenBLAS are slow)."""

from __future__ import annotations


class single_thread:
    """Limit BLAS to one thread while a long grid is propagated: tiny matrices under threaded OpenBLAS are many
    times slower.

    Setting the limit costs milliseconds (threadpoolctl scans the loaded libraries), so short grids (a peak
    refinement) skip it, and nested uses (a whole budget around each source's propagation) set it once:
    only the outermost context with ``steps`` >= 32 acts.

    Examples
    --------
    >>> with single_thread(1440):
    ...     pass
    """

    _depth = 0

    def __init__(self, steps: int = 1 << 30):
        self.steps = steps
        self._limit = None

    def __enter__(self):
        if self.steps < 32 or single_thread._depth:
            return self
        controller = _controller()
        if controller is None:  # pragma: no cover - threadpoolctl ships with scikit-learn/scipy stacks
            return self
        self._limit = controller.limit(limits=1, user_api="blas")
        single_thread._depth += 1
        return self

    def __exit__(self, *exc):
        if self._limit is not None:
            single_thread._depth -= 1
            self._limit.restore_original_limits()
        return False


_CONTROLLER: list = []


def _controller():
    """One threadpoolctl controller per process (finding the loaded BLAS libraries costs ~0.1 s)."""
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0]
