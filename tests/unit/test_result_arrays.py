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
    """The CLI's simulate --out path: the file is written, and xarray, pandas and dask never load."""
    code = ("import sys\nfrom epicycle.cli import main\n"
            f"try:\n    main(['simulate', '--crack-length', '60', '--duration', '0.05', '--out', {str(tmp_path / 'r.nc')!r}])\n"
            "except SystemExit:\n    pass\n"
            "print('LOADED:' + ','.join(m for m in ('xarray', 'pandas', 'dask') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "LOADED:"
    assert load_result(tmp_path / "r.nc").status.ok
