"""The command line starts numba without its BLAS probe (epicycle.cli.numba_start): scipy.linalg is
not imported for it, and compiled code that does use BLAS still compiles and computes (analytic
tier: the products against numpy's).  Each case runs in a fresh process, since the probe runs once
per process."""

import subprocess
import sys


def _run(code):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.strip().splitlines()


def test_the_probe_is_skipped_and_blas_still_compiles():
    code = """
import sys
import numpy as np
from epicycle.cli.numba_start import skip_blas_probe
print(skip_blas_probe(), skip_blas_probe(), "scipy.linalg" in sys.modules, sys.modules.get("scipy.linalg", 0) is None)
import numba
@numba.njit
def dot(a, b):
    return np.dot(a, b)
@numba.njit
def conv(a, b):
    return np.convolve(a, b)
rng = np.random.default_rng(1)
A, B, u, v = rng.normal(size=(4, 3)), rng.normal(size=(3, 5)), rng.normal(size=7), rng.normal(size=4)
print(np.allclose(dot(A, B), A @ B, rtol=1e-14, atol=0), np.allclose(conv(u, v), np.convolve(u, v), rtol=1e-13, atol=1e-15))
print("scipy.linalg" in sys.modules)
import scipy.linalg
print(np.allclose(scipy.linalg.solve(A[:3], A[:3, 0]), [1, 0, 0]))
"""
    assert _run(code) == ["True False False False", "True True", "True", "True"]


def test_nothing_is_skipped_once_scipy_linalg_is_imported():
    code = """
import scipy.linalg
from epicycle.cli.numba_start import skip_blas_probe
print(skip_blas_probe())
"""
    assert _run(code) == ["False"]


def test_simulate_runs_without_scipy_linalg():
    code = ("import sys\nfrom epicycle.cli.main import main\nrc = main(['simulate', '--duration', '0.02', '--json'])\n"
            "print('RC', rc, 'scipy.linalg' in sys.modules)")
    assert _run(code)[-1] == "RC 0 False"
