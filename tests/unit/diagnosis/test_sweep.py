"""Sweeps on Dask into Zarr: resume after SIGKILL, a killed worker, failed cases, bad specs."""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from epicycle.cli.main import main
from epicycle.diagnosis.sweep import OUTPUTS, load_spec, open_sweep, run_sweep, sweep_status

SPEC = """
[base]
preset = "fan2016"
[axes]
"crack.length_mm" = [0, 20, 40, 60, 80, 100]
"operating.input_torque_percent" = [25, 100]
[run]
revolutions = 2
"""


def _spec(tmp_path, text=SPEC):
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    spec = load_spec(_spec(d))
    return run_sweep(spec, d / "ref.zarr", threads=True, workers=2, progress=False)


#: the SIGKILL test's sweep: cases long enough (~0.2 s each) that a kill lands mid-sweep
SPEC_KILL = SPEC.replace("revolutions = 2", "revolutions = 8")


@pytest.fixture(scope="module")
def reference_kill(tmp_path_factory):
    d = tmp_path_factory.mktemp("refk")
    spec = load_spec(_spec(d, SPEC_KILL))
    return run_sweep(spec, d / "refk.zarr", threads=True, workers=2, progress=False)


def _cli(*args):
    return subprocess.Popen([sys.executable, "-m", "epicycle.cli.main", "sweep", *map(str, args), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _done_count(store):
    try:
        return sweep_status(store)["done"]
    except Exception:  # noqa: BLE001 - the store may be mid-write or not yet created
        return 0


def test_sigkill_and_resume_is_bit_identical(tmp_path, reference_kill):
    """Kill the sweep with SIGKILL three times (once 1, 3 and 5 of 12 cases are done, plus a random
    delay), resume until done: every case is present exactly once and every value equals the
    uninterrupted run's, bit for bit.  A kill may land after the last write (during shut-down),
    which is a valid moment too; the first one always leaves most cases missing."""
    spec = _spec(tmp_path, SPEC_KILL)
    store = tmp_path / "s.zarr"
    rng = random.Random(4)
    kills, done_at_kill = 0, []
    for threshold in (1, 3, 5):
        args = [spec, "--out", store, "--threads", "--workers", "2"] + (["--resume"] if store.exists() else [])
        proc = _cli(*args)
        deadline = time.time() + 240
        while proc.poll() is None and _done_count(store) < threshold and time.time() < deadline:
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, 0.1))
        assert proc.poll() is None, "the sweep finished before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        kills += 1
        done_at_kill.append(_done_count(store))
    assert done_at_kill[0] <= 8, done_at_kill
    proc = _cli(spec, "--out", store, "--threads", "--workers", "2", "--resume")
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    assert kills == 3
    st = sweep_status(store)
    assert st == {"total": 12, "done": 12, "failed": 0, "missing": 0, "damaged": 0}
    ds = open_sweep(store)
    for v in OUTPUTS:
        np.testing.assert_array_equal(ds[v].values, reference_kill[v].values, err_msg=v)
    assert (ds["done"].values == 1).all()


def _descendants(pid):
    kids = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in kids.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def test_killed_worker_loses_nothing(tmp_path, reference_kill):
    """A worker SIGKILLed mid-sweep: Dask reruns its cases, the store ends equal to the reference.
    The sweep is the kill test's (~0.2 s cases): with 2-revolution cases a fast machine finished
    before the first look at the store found a case done and a worker to kill (seen once in CI)."""
    reference = reference_kill
    spec = _spec(tmp_path, SPEC_KILL)
    store = tmp_path / "w.zarr"
    proc = _cli(spec, "--out", store, "--workers", "2")
    deadline = time.time() + 120
    victim = None
    while time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
        if store.exists():
            try:
                if sweep_status(store)["done"] >= 1:
                    cmd = {p: Path(f"/proc/{p}/cmdline").read_bytes() for p in _descendants(proc.pid)}
                    workers = [p for p, c in cmd.items() if b"spawn_main" in c]
                    if workers:
                        victim = workers[-1]
                        os.kill(victim, signal.SIGKILL)
                        break
            except Exception:  # noqa: BLE001 - the store may be mid-write
                continue
    out, err = proc.communicate(timeout=300)
    assert victim is not None, "no worker process found to kill"
    assert proc.returncode == 0, err[-2000:]
    ds = open_sweep(store)
    for v in OUTPUTS:
        np.testing.assert_array_equal(ds[v].values, reference[v].values, err_msg=v)


def test_failing_case_is_recorded(tmp_path):
    # a divergence limit so low that the heaviest case fails; the others complete
    text = SPEC.replace('"operating.input_torque_percent" = [25, 100]', '"solver.divergence_limit_rad" = [1.0, 1e-7]')
    store = tmp_path / "f.zarr"
    run_sweep(load_spec(_spec(tmp_path, text)), store, threads=True, workers=2, progress=False)
    st = sweep_status(store)
    assert st["failed"] >= 1 and st["done"] + st["failed"] == 12 and st["missing"] == 0
    assert "divergence" in st["first_failure"] or "diverged" in st["first_failure"]


@pytest.mark.parametrize("text,field", [
    (SPEC.replace('"crack.length_mm"', '"crack.lenght_mm"'), "crack.lenght_mm: unknown key"),
    (SPEC.replace("[0, 20, 40, 60, 80, 100]", "[]"), "axes.crack.length_mm: expected a non-empty list"),
    (SPEC.replace("[0, 20, 40, 60, 80, 100]", '["a"]'), "expected numbers"),
    (SPEC.replace("[0, 20, 40, 60, 80, 100]", "[0, -5]"), "crack.length_mm = -5"),
    (SPEC.replace("revolutions = 2", "revolutions = 0"), "run.revolutions"),
    ("[base]\npreset = 'fan2016'\n", "nothing to sweep"),
])
def test_bad_specs(tmp_path, capsys, text, field):
    assert text != SPEC
    assert main(["sweep", str(_spec(tmp_path, text)), "--out", str(tmp_path / "x.zarr")]) == 2
    err = [e for e in capsys.readouterr().err.splitlines() if e.startswith("epicycle: error:")]
    assert len(err) == 1 and field in err[0], err
    assert not (tmp_path / "x.zarr").exists()


def test_status_of_missing_store(capsys, tmp_path):
    assert main(["sweep", "status", str(tmp_path / "none.zarr")]) == 2
    assert "no such store" in capsys.readouterr().err


def test_case_list_with_indicators_and_signals(tmp_path):
    text = """
[base]
preset = "fan2016"
[[cases]]
"crack.length_mm" = 0
[[cases]]
"crack.length_mm" = 60
"operating.input_torque_percent" = 80
[run]
revolutions = 2
indicators = true
signals = true
"""
    spec = load_spec(_spec(tmp_path, text))
    ds = run_sweep(spec, tmp_path / "c.zarr", threads=True, workers=2, progress=False)
    assert ds.sizes["case"] == 2 and (ds.done.values == 1).all()
    np.testing.assert_array_equal(ds["crack.length_mm"].values, [0.0, 60.0])
    assert np.isnan(ds["operating.input_torque_percent"].values[0])
    assert ds.ind_sideband_ratio_h1.values[1] > 10 * ds.ind_sideband_ratio_h1.values[0]
    sig = ds.signal.values
    assert sig.shape == (2, spec.signal_samples) and np.isfinite(sig[:, :-1]).all()


@pytest.mark.parametrize("text,field", [
    ('[base]\npreset = "fan2016"\n[axes]\n"crack.length_mm" = [0, 60]\n[random]\nseed = "abc"\n', "random.seed"),
    ('[base]\npreset = "fan2016"\n[axes]\n"crack.length_mm" = [0, 60]\n[random]\nseed = -5\n', "random.seed"),
    ('[base]\nconfig = 5\n[axes]\n"crack.length_mm" = [0, 60]\n', "base.config"),
    ('axes = 5\n', "[axes]"),
    ('cases = [1, 2]\n', "cases[0]"),
    ('[random]\nsamples = 1e400\n"crack.length_mm" = [0, 60]\n', "random.samples"),
    ('[random]\nsamples = 100000000\n"crack.length_mm" = [0, 60]\n', "random.samples"),
    ('[axes]\n"crack.length_mm" = [0, nan]\n', "axes.crack.length_mm"),
])
def test_bad_sweep_spec_values_are_refused_in_one_line(tmp_path, capsys, text, field):
    """Issue 31, item 7: every value of a sweep spec validated, a one-line error naming it, exit 2."""
    from epicycle.cli.main import main
    from epicycle.diagnosis.sweep import load_spec
    from epicycle.errors import ConfigError
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_spec(p)
    assert field in str(exc.value) and "\n" not in str(exc.value)
    assert main(["sweep", str(p), "--out", str(tmp_path / "o.zarr")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]
    assert not (tmp_path / "o.zarr").exists()


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_TOML_VALUES = st.one_of(st.integers(-10 ** 20, 10 ** 20), st.floats(allow_nan=True, allow_infinity=True),
                         st.text(max_size=4), st.booleans(), st.lists(st.integers(-3, 3), max_size=3))


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.sampled_from(["base", "axes", "random", "run"]),
       st.sampled_from(["preset", "config", "seed", "samples", "revolutions", "fs_hz", "indicators",
                        "crack.length_mm", "operating.input_torque_percent", "nonsense"]), _TOML_VALUES)
def test_any_sweep_spec_value_is_accepted_or_refused_in_one_line(tmp_path_factory, section, key, value):
    from epicycle.diagnosis.sweep import load_spec
    from epicycle.errors import ConfigError
    from conftest import toml_literal
    text = f'[{section}]\n"{key}" = {toml_literal(value)}\n'
    if section != "axes":
        text += '[axes]\n"crack.length_mm" = [0, 60]\n'
    p = tmp_path_factory.mktemp("spec") / "s.toml"
    p.write_text(text)
    try:
        spec = load_spec(p)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    assert 1 <= int(np.prod(spec.shape)) <= 1_000_000


@settings(max_examples=80, deadline=None, derandomize=True)
@given(st.binary(max_size=300))
def test_any_bytes_as_a_sweep_spec_are_accepted_or_refused_in_one_line(tmp_path_factory, data):
    """File contents under attack: arbitrary bytes (any encoding) as the spec file."""
    from epicycle.diagnosis.sweep import load_spec
    from epicycle.errors import ConfigError
    p = tmp_path_factory.mktemp("bytes") / "s.toml"
    p.write_bytes(data)
    try:
        load_spec(p)
    except ConfigError as exc:
        assert "\n" not in str(exc)


def test_a_sweep_that_rattles_says_so(tmp_path, capsys):
    """Issue 34: the sweep warns, as features does, when its runs rattle (25 % torque: the teeth leave
    the drive flank in most mesh samples, tests/unit/signals/test_path_sensor.py)."""
    spec = _spec(tmp_path, '[base]\npreset = "fan2016"\n[axes]\n"crack.length_mm" = [0, 60]\n'
                           '"operating.input_torque_percent" = [25]\n[run]\nrevolutions = 2\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "r.zarr"), "--threads", "--workers", "1",
                 "--no-progress"]) == 0
    err = [e for e in capsys.readouterr().err.splitlines() if "rattle regime" in e]
    assert len(err) == 1 and "in 2 of 2 runs" in err[0] and "the sweep's amplitudes" in err[0], err
