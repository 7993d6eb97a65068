"""``epicycle pair FILE``: one run and a sweep from a [pair] file; bad files and arguments get one
line naming the field and exit 2."""

import json
import math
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
                     st.sampled_from(['"potential-energy"', '"given"']),
                     st.text(string.ascii_letters, max_size=3).map(json.dumps), st.sampled_from(["true", "false"]))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(["teeth_pinion", "teeth_gear", "base_radius_pinion_mm", "half_backlash_um",
                                        "damping_ratio", "n_harmonics", "stiffness_variation_ratio", "other",
                                        "stiffness_model", "module_mm", "face_width_mm", "poisson_ratio"]),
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


TEETH = EXAMPLE.with_name("gear_pair_teeth.toml")


def test_a_pair_from_its_teeth(capsys):
    from epicycle.model.gear_pair import GearPair
    from epicycle.model.teeth import ToothGeometry
    assert main(["pair", str(TEETH), "--json", "--periods", "50", "--keep", "10"]) == 0
    res = _json(capsys)
    g = [ToothGeometry(z, 3e-3, math.radians(20), 20e-3, bore_radius=r, name="x") for z, r in ((25, 10e-3), (30, 12e-3))]
    direct = GearPair.from_teeth(g[0], g[1], 2e-3, 4e-3, 2500.0)
    assert res["ok"] and res["pair"]["mesh_stiffness_N_per_m"] == pytest.approx(direct.k_mean, rel=1e-12)
    assert res["pair"]["base_radius_pinion_mm"] == pytest.approx(direct.r1 * 1e3, rel=1e-12)


@pytest.mark.parametrize("edit, first", [
    (("stiffness_model", '"potential-energy"', "mesh_stiffness_N_per_m", "3e8"), "pair.mesh_stiffness_N_per_m: not with"),
    (("stiffness_model", '"potential-energy"', "module_mm", None), "pair.module_mm: missing"),
    (("stiffness_model", '"given"', None, None), "pair.bore_radius_gear_mm: not known (a tooth key"),
    (("teeth_pinion", "12", None, None), "pair.teeth_pinion = 12: the teeth are undercut"),
    (("stiffness_model", '"fe"', None, None), "pair.stiffness_model = 'fe': not known"),
    (("bore_radius_pinion_mm", "40", None, None), "pair.bore_radius_pinion_mm = 40: accepted between 0 and the root"),
    (("dedendum_coefficient", "1.0", None, None), "pair.dedendum_coefficient = 1: must exceed"),
])
def test_bad_tooth_pairs_exit_2(tmp_path, capsys, edit, first):
    key, value, key2, value2 = edit
    lines = [ln for ln in TEETH.read_text().splitlines() if ln.split("=")[0].strip() not in (key, key2)]
    lines.append(f"{key} = {value}")
    if key2 and value2:
        lines.append(f"{key2} = {value2}")
    if key == "stiffness_model" and value == '"given"':          # the teeth's file without its model: not known
        lines += ["base_radius_pinion_mm = 35", "base_radius_gear_mm = 42", "mesh_stiffness_N_per_m = 3e8"]
    f = tmp_path / "p.toml"
    f.write_text("\n".join(lines) + "\n")
    assert main(["pair", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert err[len("epicycle: error: "):].startswith(first) and "\n" not in err, err


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(["teeth_pinion", "teeth_gear", "module_mm", "pressure_angle_deg", "face_width_mm",
                                        "bore_radius_pinion_mm", "bore_radius_gear_mm", "addendum_coefficient",
                                        "dedendum_coefficient", "youngs_modulus_GPa", "poisson_ratio",
                                        "stiffness_table_points"]),
                       st.one_of(st.integers(-100, 5000), st.floats(-10, 5000, allow_nan=False, width=32),
                                 st.floats(0.5, 40, width=32)).map(repr),
                       max_size=4))
def test_any_edit_of_the_teeth_example_runs_or_is_refused_in_one_line(tmp_path, capsys, edits):
    lines = [ln for ln in TEETH.read_text().splitlines() if ln.split("=")[0].strip() not in edits]
    f = tmp_path / "edited.toml"
    f.write_text("\n".join(lines + [f"{k} = {v}" for k, v in edits.items()]) + "\n")
    code = main(["pair", str(f), "--periods", "3", "--keep", "1", "--json"])
    out, err = capsys.readouterr()
    if code == 2:
        err = err.strip()
        assert err.startswith("epicycle: error: ") and "\n" not in err and "Traceback" not in err
    else:
        assert code in (0, 1), err
        res = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
        assert res["pair"]["mesh_stiffness_N_per_m"] > 0
