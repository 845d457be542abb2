"""Tests written for a surviving mutant of stochastic/ of the seed-32 blind sample (the others are in
test_mutants_stochastic32.py and test_mutants_expm32.py).

Oracle: ``single_thread``'s documented contract, "limit BLAS to one thread": threadpoolctl's own report of the
loaded thread pools (``threadpool_info``) inside and outside the context. With an OpenMP runtime loaded beside
OpenBLAS (GNU libgomp, as any OpenMP-built extension brings), the OpenMP pool keeps its threads; only the BLAS
pool drops to 1, and both are restored on exit.
"""

from __future__ import annotations

import ctypes
import ctypes.util

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from errbudget.stochastic import blas_threads
from errbudget.stochastic.blas_threads import single_thread


def _pools() -> dict[str, int]:
    return {p["user_api"]: p["num_threads"] for p in threadpool_info()}


@pytest.mark.skipif(ctypes.util.find_library("gomp") is None, reason="no OpenMP runtime (libgomp) on this machine")
def test_single_thread_limits_blas_only_and_leaves_openmp_threads_alone(monkeypatch):
    """kills seed-32 blas_threads.single_thread.__enter__ #10 (``user_api="blas"`` dropped: every pool,
    OpenMP included, limited to one thread).

    libgomp is loaded into this process and the once-per-process controller is found afresh (the cache
    emptied for this test), so that it sees the OpenMP pool; the OpenMP pool is set to 3 threads first (a
    count above 1 on any machine). Inside the context the BLAS pool has 1 thread and the OpenMP pool its 3;
    after it, both have their counts again. Run in this process (not a subprocess), so that mutmut's
    coverage of the function sees the test.
    """
    ctypes.CDLL(ctypes.util.find_library("gomp"))
    monkeypatch.setattr(blas_threads, "_CONTROLLER", [])
    with threadpool_limits(limits=3, user_api="openmp"):
        before = _pools()
        assert before.get("openmp") == 3 and "blas" in before
        with single_thread():
            inside = _pools()
        after = _pools()
    assert inside["blas"] == 1
    assert inside["openmp"] == 3
    assert after == before
