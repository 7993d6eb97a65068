"""``epicycle compile`` (epicycle.cli.precompile): every stepper's specialisations compiled or loaded,
counted by numba's own cache statistics, and bad input refused in one line."""

import json
import subprocess
import sys

import pytest

from epicycle.cli.precompile import STEPPERS, CompileCase
from epicycle.errors import ConfigError

# specialisations per stepper: two models x (specialised, generic); the element responses take
# the same array types for both models
EXPECTED = {"dopri5": 4, "rk4": 4, "rk4-variational": 4, "element-response": 1}


def test_every_specialisation_is_compiled_or_loaded():
    """In a fresh process (a process that already holds a kernel neither compiles nor loads it)."""
    out = subprocess.run([sys.executable, "-m", "epicycle.cli.main", "compile", "--workers", "1", "--no-progress",
                          "--json"], capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, out.stderr[-3000:]
    rows = {r["stepper"]: r for r in json.loads(out.stdout)["steppers"]}
    assert set(rows) == set(STEPPERS) == set(EXPECTED)
    for stepper, r in rows.items():
        assert r["compiled"] + r["loaded"] == EXPECTED[stepper], r
        assert r["seconds"] >= 0


def test_an_unknown_stepper_is_refused():
    with pytest.raises(ConfigError, match="stepper 'euler' not known"):
        CompileCase("euler")


@pytest.mark.parametrize("argv", [["compile", "--workers", "0"], ["compile", "--workers", "two"]])
def test_bad_workers_is_a_one_line_error(argv):
    out = subprocess.run([sys.executable, "-m", "epicycle.cli.main", *argv], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "workers" in out.stderr, out.stderr


def test_a_malformed_scheduler_address_is_a_one_line_error():
    """The case runner's connection (every command with --scheduler): no traceback."""
    out = subprocess.run([sys.executable, "-m", "epicycle.cli.main", "compile", "--scheduler", "foo", "--no-progress"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    line = out.stderr.strip().splitlines()
    assert len(line) == 1 and "scheduler = 'foo'" in line[0] and "--scheduler" in line[0], out.stderr
    import dask

    from epicycle.studies.runner import run_cases
    before = dask.config.get("scheduler", None)
    with pytest.raises(ConfigError, match="no Dask scheduler reached"):
        run_cases([CompileCase("rk4")], scheduler="foo", progress=False)
    assert dask.config.get("scheduler", None) == before      # refused before a client was made
