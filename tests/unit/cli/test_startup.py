"""Fast start (issue 12): the commands that need no numerics load none of the heavy libraries.

The timing target (``preset list`` within 2x of ``import numpy``) is measured by
``benchmarks/bench_startup.py``, not here; this test checks the cause, the imports.
"""

import subprocess
import sys

import pytest

HEAVY = ("scipy.signal", "xarray", "numba", "matplotlib", "dask", "distributed", "zarr", "netCDF4", "h5py")


@pytest.mark.parametrize("argv", [["--help"], ["preset", "list"], ["preset", "show", "fan2016"], ["frequencies"],
                                  ["frequencies", "--json"], ["simulate", "--crack-lenght", "5"],
                                  ["simulate", "--torque", "50"]])
def test_light_commands_do_not_import_heavy_modules(argv):
    code = ("import sys\nfrom epicycle.cli.main import main\ntry:\n    rc = main(%r)\nexcept SystemExit as e:\n"
            "    rc = e.code\nprint('HEAVY', [m for m in %r if m in sys.modules])" % (argv, HEAVY))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("HEAVY")]
    assert line, out.stderr[-2000:]
    assert line[0] == "HEAVY []", (argv, line[0])


def test_importing_the_cli_and_the_package_is_light():
    code = ("import sys, epicycle, epicycle.cli.main, epicycle.config, epicycle.solvers.options, epicycle.solvers.methods\n"
            "print([m for m in %r if m in sys.modules])" % (HEAVY,))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr[-2000:]
