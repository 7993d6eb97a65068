"""Analytic tier: a result's numpy variables and the netCDF writer without xarray
(:mod:`epicycle.result_arrays`): the same file content as xarray's writer, the same summary, and
``epicycle simulate --out`` without xarray, pandas or dask in the process."""

import subprocess
import sys
import warnings

import numpy as np
import pytest
import xarray as xr

import epicycle
from epicycle.result import load_result
from epicycle.result_arrays import ResultArrays, arrays_to_dataset, write_netcdf_arrays


def _run(cfg):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return epicycle.simulate(cfg.replace({"solver.duration_s": 0.02}))


@pytest.mark.parametrize("preset", ["fan2016", "fan2016_lateral"])
def test_written_file_equals_xarrays(tmp_path, preset, monkeypatch):
    """What to_netcdf hands the numpy writer, written by xarray's own netCDF4 writer instead: both
    files read back identical (values, dims, coordinates, every attribute, the sensor channels);
    the result's Dataset is not built for it; a loaded result written again keeps its variables."""
    import epicycle.result as R
    cfg = epicycle.load_preset(preset).replace({"crack.length_mm": 60.0})
    sim = _run(cfg)
    handed = []
    monkeypatch.setattr(R, "write_netcdf_arrays", lambda arrays, path: (handed.append(arrays), write_netcdf_arrays(arrays, path)))
    ours = sim.to_netcdf(tmp_path / "ours.nc", sensor=cfg.sensor)
    assert sim._dataset is None and len(handed) == 1
    arrays_to_dataset(handed[0]).to_netcdf(tmp_path / "theirs.nc")
    read = xr.load_dataset(ours)
    xr.testing.assert_identical(read, xr.load_dataset(tmp_path / "theirs.nc"))
    assert "sensor_total" in read and read.sensor_total.attrs["units"] == ("m/s^2" if preset.endswith("lateral") else "N")
    names = list(sim.dataset.data_vars)
    xr.testing.assert_identical(read[names].drop_attrs(), sim.dataset.drop_attrs())
    again = xr.load_dataset(load_result(ours).to_netcdf(tmp_path / "again.nc"))
    xr.testing.assert_identical(again[names].drop_attrs(deep=False), read[names].drop_attrs(deep=False))


def test_summary_from_arrays_equals_the_datasets(fan):
    sim = _run(fan.replace({"crack.length_mm": 60.0}))
    summ = sim.summary()
    ds = sim.dataset
    np.testing.assert_allclose(summ["F_sp_mean_N"], ds.F_sp.mean("time").values, rtol=1e-14)
    np.testing.assert_allclose(summ["F_rp_p2p_N"], (ds.F_rp.max("time") - ds.F_rp.min("time")).values, rtol=1e-14)
    np.testing.assert_allclose(summ["separated_fraction_sp"], (ds.contact_sp == 0).mean("time").values)
    np.testing.assert_allclose(summ["back_flank_fraction_rp"], (ds.contact_rp == -1).mean("time").values)


def test_the_dataset_shares_the_arrays(fan):
    sim = _run(fan)
    assert np.shares_memory(sim.dataset.F_sp.values, sim.arrays.values("F_sp"))


def test_boolean_attribute_is_refused(tmp_path):
    arrays = ResultArrays({"a": (("time",), np.zeros(3), {})}, {"time": (("time",), np.arange(3.0), {})}, {"flag": True})
    with pytest.raises(TypeError, match="flag"):
        write_netcdf_arrays(arrays, tmp_path / "x.nc")
    arrays_to_dataset(arrays)                        # the Dataset itself takes it


def test_simulate_out_imports_no_xarray(tmp_path):
    """The CLI's simulate --out path: the file is written, and xarray, pandas and dask never load,
    nor scipy.linalg (numba's BLAS probe, which the command skips: epicycle.cli.numba_start)."""
    code = ("import sys\nfrom epicycle.cli.main import main\n"
            f"try:\n    main(['simulate', '--crack-length', '60', '--duration', '0.05', '--out', {str(tmp_path / 'r.nc')!r}])\n"
            "except SystemExit:\n    pass\n"
            "print('LOADED:' + ','.join(m for m in ('xarray', 'pandas', 'dask', 'scipy.linalg') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "LOADED:"
    assert load_result(tmp_path / "r.nc").status.ok



def test_feature_case_imports_no_xarray():
    """What a sweep's worker runs (import the sweep module, run a feature case): the case
    succeeds, and xarray, pandas and scipy.signal never load (the condition indicators, when a
    sweep asks for them, do import scipy.signal)."""
    code = ("import sys, epicycle\nfrom epicycle.diagnosis.sweep import run_sweep\nfrom epicycle.diagnosis.features import FeatureCase\n"
            "from epicycle.signals.sensor import Sensor\n"
            "cfg = epicycle.load_preset('fan2016')\n"
            "r = FeatureCase(cfg.data, cfg.source, {'crack.length_mm': 30.0}, Sensor(), revolutions=3).run()\n"
            "print('STATUS:' + r['status'] + ';' + str(r['A_total'] > 0))\n"
            "print('LOADED:' + ','.join(m for m in ('xarray', 'pandas', 'scipy.signal') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-2] == "STATUS:success;True"
    assert out.strip().splitlines()[-1] == "LOADED:"


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_text = st.text(st.characters(min_codepoint=32, max_codepoint=0x2FF, blacklist_categories=("Cs",)), min_size=1,
                max_size=12)
_names = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)
_attr_values = st.one_of(_text, st.integers(-2 ** 31, 2 ** 31 - 1), st.floats(-1e300, 1e300, allow_nan=False),
                         st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=4).map(np.array),
                         st.lists(_text, min_size=1, max_size=3))


@st.composite
def result_arrays(draw):
    t = draw(st.integers(1, 6))
    k = draw(st.integers(1, 3))
    names = draw(st.lists(_names.filter(lambda s: s not in ("time", "member")), min_size=1, max_size=4, unique=True))
    data = {}
    for name in names:
        kind = draw(st.sampled_from(["f8", "i1", "i8", "f4"]))
        dims = draw(st.sampled_from([("time",), ("time", "member")]))
        shape = (t,) if dims == ("time",) else (t, k)
        if kind.startswith("f"):
            element = st.one_of(st.floats(-1e30, 1e30).map(float if kind == "f8" else np.float32), st.just(float("nan")))
            values = np.asarray(draw(st.lists(element,
                                              min_size=int(np.prod(shape)), max_size=int(np.prod(shape)))),
                                dtype=kind).reshape(shape)
        else:
            lim = 127 if kind == "i1" else 2 ** 40
            values = np.asarray(draw(st.lists(st.integers(-lim, lim), min_size=int(np.prod(shape)),
                                              max_size=int(np.prod(shape)))), dtype=kind).reshape(shape)
        data[name] = (dims, values, draw(st.dictionaries(_names, _attr_values, max_size=3)))
    coords = {"time": (("time",), np.arange(t) * 0.5, {"units": "s"}),
              "member": (("member",), np.array([draw(_text) for _ in range(k)], dtype=object), {})}
    return ResultArrays(data, coords, draw(st.dictionaries(_names, _attr_values, max_size=4)))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(arrays=result_arrays())
def test_writer_equals_xarrays_for_any_content(tmp_path, arrays):
    """Property: for random variables (float64/32 with NaN, int8, int64; 1-D and 2-D), text
    coordinates and attributes (text, integers, floats, numeric arrays, lists of text), the numpy
    writer's file reads back identical to xarray's writer's."""
    ours, theirs = tmp_path / "ours.nc", tmp_path / "theirs.nc"
    write_netcdf_arrays(arrays, ours)
    arrays_to_dataset(arrays).to_netcdf(theirs)
    xr.testing.assert_identical(xr.load_dataset(ours), xr.load_dataset(theirs))
