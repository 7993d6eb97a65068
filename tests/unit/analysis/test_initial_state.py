"""Chosen initial states (issue 16): zero, static equilibrium, a seeded random perturbation, or the last
sample of a previous result; recorded in the result and its file."""

import numpy as np
import pytest

import epicycle
from epicycle.analysis.initial_states import state_of
from epicycle.cli.main import main
from epicycle.errors import ConfigError
from epicycle.model.equations import static_equilibrium
from epicycle.model.system import System


def _cfg(fan, **kw):
    base = {"solver.duration_s": 0.01, "solver.lead_time_s": 0.0}
    base.update({f"solver.{k}": v for k, v in kw.items()})
    return fan.replace(base)


def test_random_initial_state_is_seeded_and_recorded(fan, tmp_path):
    a = epicycle.simulate(_cfg(fan, initial_state="random", initial_state_seed=3))
    b = epicycle.simulate(_cfg(fan, initial_state="random", initial_state_seed=3))
    c = epicycle.simulate(_cfg(fan, initial_state="random", initial_state_seed=4))
    z = epicycle.simulate(_cfg(fan))
    np.testing.assert_array_equal(a.dataset.F_sp.values, b.dataset.F_sp.values)
    assert not np.array_equal(a.dataset.theta.values[0], c.dataset.theta.values[0])
    assert np.all(z.dataset.theta.values[0] == 0) and np.any(a.dataset.theta.values[0] != 0)
    assert "random (seed 3" in a.dataset.attrs["initial_state"]
    a.to_netcdf(tmp_path / "a.nc")
    assert "seed 3" in epicycle.load_result(tmp_path / "a.nc").dataset.attrs["initial_state"]


def test_static_initial_state_is_the_static_equilibrium(fan):
    cfg = _cfg(fan.replace({"operating.input_torque_percent": 200.0}), initial_state="static")
    sim = epicycle.simulate(cfg)
    q, _ = static_equilibrium(System.from_config(cfg, warn=False))
    n = q.size
    np.testing.assert_allclose(sim.dataset.theta.values[0], q[:n], rtol=1e-12, atol=0)
    assert np.all(sim.dataset.omega.values[0] == 0)


def test_a_run_continues_from_the_last_sample_of_another(fan):
    cfg = _cfg(fan.replace({"operating.input_torque_percent": 200.0}))
    first = epicycle.simulate(cfg)
    y0, t0, note = state_of(first)
    second = epicycle.simulate(cfg, y0=y0, t0=t0, initial_note=note)
    assert second.dataset.time.values[0] == pytest.approx(t0)
    np.testing.assert_array_equal(second.dataset.theta.values[0], first.dataset.theta.values[-1])
    # continuing is the same as one longer run, to the solver's accuracy
    longer = epicycle.simulate(cfg.replace({"solver.duration_s": 0.02}))
    k = int(np.argmin(np.abs(longer.dataset.time.values - second.dataset.time.values[-1])))
    scale = np.max(np.abs(longer.dataset.F_sp.values))
    assert np.max(np.abs(longer.dataset.F_sp.values[k] - second.dataset.F_sp.values[-1])) <= 1e-4 * scale


def test_bad_initial_states_are_one_line_errors(fan, tmp_path, capsys):
    with pytest.raises(ConfigError, match="solver.initial_state = 'hot'"):
        fan.replace({"solver.initial_state": "hot"})
    assert main(["simulate", "--initial-state", str(tmp_path / "none.nc")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_cli_random_initial_state_with_seed(tmp_path, capsys):
    import json
    assert main(["simulate", "--initial-state", "random", "--seed", "3", "--duration", "0.01", "--json",
                 "--out", str(tmp_path / "r.nc")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "random (seed 3" in out["initial_state"]
    assert "seed 3" in epicycle.load_result(tmp_path / "r.nc").dataset.attrs["initial_state"]
