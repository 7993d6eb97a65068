"""The sweep store under attack (issue 17): kills at random moments including creation, a changed spec,
two writers, a stale lock, deleted and truncated chunks.  Property/fault-injection tier."""

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from epicycle.errors import ConfigError
from epicycle.sweep import OUTPUTS, load_spec, open_sweep, run_sweep, sweep_status
from epicycle.sweep_store import StoreLock, case_checksum

SPEC = """
[base]
preset = "fan2016"
[axes]
"crack.length_mm" = [0, 30, 60, 90]
"operating.input_torque_percent" = [50, 100]
[run]
revolutions = 2
"""


def _spec(path, text=SPEC):
    path.write_text(text)
    return load_spec(path)


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    d = tmp_path_factory.mktemp("storeref")
    spec = _spec(d / "spec.toml")
    return d, spec, run_sweep(spec, d / "ref.zarr", workers=1, progress=False)


def _cli(spec_path, store, *extra):
    return subprocess.Popen([sys.executable, "-m", "epicycle.cli", "sweep", str(spec_path), "--out", str(store),
                             "--workers", "1", "--no-progress", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _same(ds, ref_ds):
    for v in OUTPUTS:
        np.testing.assert_array_equal(ds[v].values, ref_ds[v].values, err_msg=v)
    assert (ds.done.values == 1).all()


def test_kills_at_random_moments_including_creation_lose_nothing(tmp_path):
    """24 SIGKILLs, seeded, at 0-1.5 s after the process starts (import, store creation, the first
    cases): after each, a resume (or a fresh start if no store was made) continues; at the end every
    case is there once and equals the uninterrupted run bit for bit.  Its cases run 30 revolutions
    (about 0.7 s each here), so that a process cannot finish the sweep inside the kill window: with
    2-revolution cases a fast machine finished it in fewer than 20 rounds (CI, once)."""
    spec_path = tmp_path / "spec.toml"
    spec_text = SPEC.replace("revolutions = 2", "revolutions = 30")
    ref_ds = run_sweep(_spec(spec_path, spec_text), tmp_path / "ref.zarr", workers=1, progress=False)
    store = tmp_path / "k.zarr"
    rng = random.Random(17)
    kills, created_at_kill = 0, []
    for _ in range(24):
        proc = _cli(spec_path, store, *(["--resume"] if store.exists() else []))
        time.sleep(rng.uniform(0.0, 1.5))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            kills += 1
        proc.wait()
        created_at_kill.append(store.exists())
        if store.exists() and sweep_status(store)["missing"] == 0:
            break
    assert kills >= 20, kills
    assert not all(created_at_kill), "no kill landed before the store existed"
    proc = _cli(spec_path, store, *(["--resume"] if store.exists() else []))
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    assert sweep_status(store) == {"total": 8, "done": 8, "failed": 0, "missing": 0, "damaged": 0}
    _same(open_sweep(store), ref_ds)
    assert not list(tmp_path.glob(".k.zarr.creating-*")) and not (tmp_path / "k.zarr.lock").exists()


def test_resume_with_another_spec_of_the_same_shape_is_refused(ref, tmp_path):
    d, spec, _ = ref
    store = tmp_path / "s.zarr"
    shutil.copytree(d / "ref.zarr", store)
    other = _spec(tmp_path / "other.toml", SPEC.replace("[0, 30, 60, 90]", "[0, 10, 20, 30]"))
    with pytest.raises(ConfigError, match="made by another sweep spec"):
        run_sweep(other, store, workers=1, resume=True, progress=False)
    longer = _spec(tmp_path / "longer.toml", SPEC.replace("revolutions = 2", "revolutions = 3"))
    with pytest.raises(ConfigError, match="made by another sweep spec"):
        run_sweep(longer, store, workers=1, resume=True, progress=False)


def test_a_second_writer_is_refused_and_a_stale_lock_taken_over(ref, tmp_path):
    d, spec, ref_ds = ref
    store = tmp_path / "s.zarr"
    lock = StoreLock(store)
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock.path.write_text(f"{os.uname().nodename} {holder.pid}")
        with pytest.raises(ConfigError, match=rf"in use by process {holder.pid}"):
            run_sweep(spec, store, workers=1, progress=False)
        assert not store.exists()
    finally:
        holder.kill()
        holder.wait()
    # the holder is gone (as after a SIGKILL): its lock is stale and is taken over
    ds = run_sweep(spec, store, workers=1, progress=False)
    _same(ds, ref_ds)
    assert not lock.path.exists()


def test_two_sweeps_on_one_new_store(ref, tmp_path):
    d, spec, ref_ds = ref
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(SPEC)
    store = tmp_path / "c.zarr"
    # the second writer is started first, its imports done, and waits for the first one's lock:
    # a CLI started only once the lock exists can arrive after so short a sweep has finished
    waiter = ("import sys, time, pathlib\nimport epicycle.cli, epicycle.sweep\n"
              "print('ready', flush=True)\n"
              "lock, deadline = pathlib.Path(sys.argv[1]), time.time() + 60\n"
              "while not lock.exists() and time.time() < deadline:\n    time.sleep(0.002)\n"
              "sys.exit(epicycle.cli.main(sys.argv[2:]))\n")
    b = subprocess.Popen([sys.executable, "-c", waiter, str(tmp_path / "c.zarr.lock"), "sweep", str(spec_path),
                          "--out", str(store), "--workers", "1", "--no-progress", "--resume"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert b.stdout.readline().strip() == "ready"      # its imports done
    a = _cli(spec_path, store)
    out_b, err_b = b.communicate(timeout=120)
    out_a, err_a = a.communicate(timeout=300)
    assert a.returncode == 0, err_a[-2000:]
    assert b.returncode == 2 and "a second writer is refused" in err_b and len(err_b.strip().splitlines()) == 1
    _same(open_sweep(store), ref_ds)


def _chunk(store, var, index):
    return Path(store) / var / ".".join(map(str, index))


def test_deleted_and_truncated_chunks_are_named_and_recomputed(ref, tmp_path):
    d, spec, ref_ds = ref
    store = tmp_path / "s.zarr"
    shutil.copytree(d / "ref.zarr", store)
    _chunk(store, "A_sun", (1, 0)).unlink()                       # deleted: reads as the fill value
    f = _chunk(store, "A_ring", (2, 1))
    f.write_bytes(f.read_bytes()[:5])                             # truncated: cannot be decoded
    st = sweep_status(store)
    assert st["damaged"] == 2 and st["done"] == 6 and st["missing"] == 2
    assert "crack.length_mm 1" in st["first_damaged"] and "A_sun" in st["first_damaged"]
    with pytest.raises(ConfigError, match=r"A_sun: values do not match.*A_ring: unreadable.*resume the sweep"):
        open_sweep(store)
    ds = run_sweep(spec, store, workers=1, resume=True, progress=False)
    assert ds.attrs["last_run_cases"] == 2 and ds.attrs["last_run_repaired"] == 2
    _same(ds, ref_ds)
    assert sweep_status(store)["damaged"] == 0


def test_a_truncated_done_chunk_reruns_only_that_case(ref, tmp_path):
    d, spec, ref_ds = ref
    store = tmp_path / "s.zarr"
    shutil.copytree(d / "ref.zarr", store)
    f = _chunk(store, "done", (3, 0))
    f.write_bytes(f.read_bytes()[:3])
    st = sweep_status(store)
    assert st["missing"] == 1 and "done: unreadable" in st["first_damaged"]
    # the damaged flag chunk is rewritten by the resume: delete it first, as a repair does
    ds = run_sweep(spec, store, workers=1, resume=True, progress=False)
    assert ds.attrs["last_run_cases"] == 1
    _same(ds, ref_ds)


def test_checksum_names_the_variable():
    a = {"x": np.array(1.0), "y": np.array(2.0)}
    b = dict(a, y=np.array(3.0))
    ca, cb = case_checksum(a), case_checksum(b)
    assert ca[:16] != cb[:16] and ca[16:20] == cb[16:20] and ca[20:24] != cb[20:24]


def test_damaged_variable_metadata_is_named_by_status_and_resume_with_one_line(ref, tmp_path):
    """A garbled A_sun/.zarray: zarr's consolidated copy would hide it from `status` while xarray
    fails on it; both commands name the variable, exit 2, and nothing follows the error line (zarr's
    background reads, cut short, used to print "Task was destroyed but it is pending!" tracebacks)."""
    d, spec, _ = ref
    store = tmp_path / "meta.zarr"
    shutil.copytree(d / "ref.zarr", store)
    (store / "A_sun" / ".zarray").write_text("{bad")
    with pytest.raises(ConfigError, match="the metadata of variable 'A_sun' is unreadable"):
        sweep_status(store)
    for argv in (["sweep", "status", str(store)],
                 ["sweep", str(d / "spec.toml"), "--out", str(store), "--resume", "--workers", "2", "--no-progress"]):
        p = subprocess.run([sys.executable, "-m", "epicycle.cli", *argv], capture_output=True, text=True, timeout=300)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and "variable 'A_sun'" in lines[0], p.stderr
