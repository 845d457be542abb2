"""Tests written for a surviving mutant of stochastic/ of the seed-32 blind sample (the others are in
test_mutants_stochastic32.py and test_mutants_expm32.py).

Oracle: ``single_thread``'s documented contract, "limit BLAS to one thread": threadpoolctl's own report of the
loaded thread pools (``threadpool_info``) inside and outside the context. A process with an OpenMP runtime
loaded beside OpenBLAS (GNU libgomp, as any OpenMP-built extension brings) keeps its OpenMP threads; only the
BLAS pool drops to 1, and both are restored on exit.
"""

from __future__ import annotations

import ctypes.util
import json
import os
import subprocess
import sys

import pytest

_PROBE = """
import ctypes, json
ctypes.CDLL({lib!r})                      # an OpenMP runtime in the process, before threadpoolctl looks
import numpy                              # OpenBLAS
from threadpoolctl import threadpool_info
from errbudget.stochastic.blas_threads import single_thread
pools = lambda: {{p["user_api"]: p["num_threads"] for p in threadpool_info()}}
before = pools()
with single_thread():
    inside = pools()
print(json.dumps([before, inside, pools()]))
"""


@pytest.mark.skipif(ctypes.util.find_library("gomp") is None, reason="no OpenMP runtime (libgomp) on this machine")
def test_single_thread_limits_blas_only_and_leaves_openmp_threads_alone():
    """kills seed-32 blas_threads.single_thread.__enter__ #10 (``user_api="blas"`` dropped: every pool,
    OpenMP included, limited to one thread).

    A fresh interpreter (the controller is found once per process, so the OpenMP runtime must be loaded
    before the first use) with libgomp and OpenBLAS: inside the context the BLAS pool has 1 thread and the
    OpenMP pool the 3 it was started with (OMP_NUM_THREADS = 3, so that a limit to 1 shows on a
    one-core machine too); after it, both have their counts again.
    """
    lib = ctypes.util.find_library("gomp")
    env = dict(os.environ, OMP_NUM_THREADS="3")      # a count above 1 on any machine (OpenBLAS caps its own)
    out = subprocess.run([sys.executable, "-c", _PROBE.format(lib=lib)], capture_output=True, text=True,
                         check=True, env=env)
    before, inside, after = json.loads(out.stdout)
    assert before["openmp"] == 3 and "blas" in before
    assert inside["blas"] == 1
    assert inside["openmp"] == before["openmp"]
    assert after == before
