"""``epicycle pair FILE``: one run and a sweep from a [pair] file; bad files and arguments get one
line naming the field and exit 2."""

import json
import string
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from epicycle.cli.main import main

EXAMPLE = Path(__file__).resolve().parents[3] / "docs" / "examples" / "gear_pair.toml"


def _json(capsys):
    return json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))


def test_one_run_reports_its_regime(capsys):
    assert main(["pair", str(EXAMPLE), "--json"]) == 0
    res = _json(capsys)
    assert res["ok"] and res["status"].startswith("success")
    assert res["frequency_ratio"] == pytest.approx(0.9, rel=1e-3)
    assert res["pair"]["half_backlash_um"] == 10.0 and res["dynamic_factor"] > 1


def test_sweep_writes_a_result_that_carries_its_pair(tmp_path, capsys):
    import xarray as xr
    out = tmp_path / "pair"
    assert main(["pair", str(EXAMPLE), "--ratios", "0.86:0.95:0.003", "--periods", "200", "--keep", "30",
                 "--out", str(out), "--no-progress", "--json"]) == 0
    res = _json(capsys)
    assert res["failed"] == 0 and res["jumps"]["up"] and res["jumps"]["down"]
    assert res["jumps"]["down"]["from_ratio"] < res["jumps"]["up"]["from_ratio"]
    assert len(res["harmonic_balance"]["jump_up_sweep"]) == 1
    with xr.open_dataset(out / "pair_sweep.nc") as ds:
        assert ds.amplitude.dims == ("direction", "ratio") and list(ds.direction.values) == ["up", "down"]
        assert json.loads(ds.attrs["pair"]) == res["pair"]
        assert json.loads(ds.attrs["options"])["periods"] == 200
    assert (out / "pair_sweep.png").stat().st_size > 1000


@pytest.mark.parametrize("text, first", [
    ("[pair]\nteeth_pinion = 25\n", "pair.teeth_gear: missing"),
    ("[gears]\nteeth_sun = 3\n", "gears: not known in a gear-pair file"),
    ("x = 1\n", "x: not known in a gear-pair file"),
    ("", "pair: missing"),
    ("[pair\n", None),
])
def test_bad_files_exit_2_with_one_line(tmp_path, capsys, text, first):
    f = tmp_path / "p.toml"
    f.write_text(text)
    assert main(["pair", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("epicycle: error: ") and "\n" not in err and "Traceback" not in err
    if first:
        assert err[len("epicycle: error: "):].startswith(first), err


@pytest.mark.parametrize("ratios", ["0.9", "0.9:0.8:0.01", "a:b:c", "0.5:0.9:0", "0:1:0.1", "0.5:0.9:1e-9"])
def test_bad_ratios_exit_2(capsys, ratios):
    assert main(["pair", str(EXAMPLE), "--ratios", ratios]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("epicycle: error: --ratios") and "\n" not in err


def test_a_missing_file_exits_2(tmp_path, capsys):
    assert main(["pair", str(tmp_path / "none.toml")]) == 2
    assert "none.toml" in capsys.readouterr().err


_scalars = st.one_of(st.integers(-10 ** 9, 10 ** 9), st.floats(allow_nan=False, allow_infinity=False, width=32),
                     st.text(string.ascii_letters, max_size=3).map(json.dumps), st.sampled_from(["true", "false"]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(["teeth_pinion", "teeth_gear", "base_radius_pinion_mm", "half_backlash_um",
                                        "damping_ratio", "n_harmonics", "stiffness_variation_ratio", "other"]),
                       _scalars.map(lambda v: v if isinstance(v, str) else repr(v)), max_size=5))
def test_any_edit_of_the_example_runs_or_is_refused_in_one_line(tmp_path, capsys, edits):
    lines = [ln for ln in EXAMPLE.read_text().splitlines() if ln.split("=")[0].strip() not in edits]
    f = tmp_path / "edited.toml"
    f.write_text("\n".join(lines + [f"{k} = {v}" for k, v in edits.items()]) + "\n")
    code = main(["pair", str(f), "--periods", "5", "--keep", "2", "--json"])
    out, err = capsys.readouterr()
    if code == 2:
        err = err.strip()
        assert err.startswith("epicycle: error: ") and "\n" not in err and "Traceback" not in err
    else:
        assert code in (0, 1)
        json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
