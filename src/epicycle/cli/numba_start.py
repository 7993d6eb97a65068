"""Start numba without its BLAS probe: a command line run without all of scipy.linalg.

When numba first compiles or loads a kernel, its target imports ``numba.np.arraymath``, which
probes for BLAS by importing ``scipy.linalg.cython_blas`` and therefore all of ``scipy.linalg``
(``benchmarks/bench_startup.py`` prints the command's peak memory with and without it).  The
probe's answer decides one thing only: whether ``np.correlate`` / ``np.convolve`` of floats in
compiled code use BLAS's dot or a plain loop.  Every real BLAS or LAPACK use (``np.dot``, ``@``,
``np.linalg``) calls numba's ``ensure_blas`` / ``ensure_lapack`` when it is compiled, and that
imports scipy.linalg then.  epicycle's kernels use none of these.

:func:`skip_blas_probe` imports ``numba.np.arraymath`` once with ``scipy.linalg`` hidden from the
import system (a ``None`` entry in ``sys.modules`` makes its import raise ImportError), then removes
the entry, so that scipy.linalg imports normally afterwards.  The ``epicycle`` command calls it
before the commands that run kernels in its own process; the library never does (a user's process
and its numba are the user's).
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["skip_blas_probe"]

_PROBING_MODULE = "numba.np.arraymath"
_PROBED_MODULE = "scipy.linalg"


def skip_blas_probe() -> bool:
    """Import numba's array-math module without its scipy.linalg import.

    Returns True when the probe was skipped; False when there was nothing to save (the module or
    scipy.linalg already imported) or the module could not be imported this way (then it is left to
    numba to import it normally, probe included).
    """
    if _PROBING_MODULE in sys.modules or _PROBED_MODULE in sys.modules:
        return False
    sys.modules[_PROBED_MODULE] = None
    try:
        importlib.import_module(_PROBING_MODULE)
    except ImportError:
        return False
    finally:
        if _PROBED_MODULE in sys.modules and sys.modules[_PROBED_MODULE] is None:
            del sys.modules[_PROBED_MODULE]
    return True
