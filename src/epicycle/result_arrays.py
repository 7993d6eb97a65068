"""A result's variables as numpy arrays, and the netCDF writer that needs nothing else.

A :class:`~epicycle.result.Simulation` holds its variables as :class:`ResultArrays` (name ->
dims, values, attributes) and builds the xarray Dataset from them only when ``.dataset`` is
asked for.  Its summary, its sensor channels and its netCDF file come from the arrays, so that
``epicycle simulate --out`` imports neither xarray nor pandas nor dask: with them the paper's 2 s
run peaked at 258 MB, the issue's budget is 200 MB (benchmarks/bench_startup.py).

:func:`write_netcdf_arrays` writes what xarray's netCDF4 backend writes for the same Dataset
(floating-point variables with a NaN ``_FillValue``, text as variable-length strings, lists of
text as string attributes); a test reads both files with xarray and holds them identical.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["ResultArrays", "arrays_from_dataset", "arrays_to_dataset", "write_netcdf_arrays"]


class ResultArrays(NamedTuple):
    """A result's content without xarray: ``data`` and ``coords`` map a name to
    (dims, values, attrs), ``attrs`` are the global attributes."""

    data: dict
    coords: dict
    attrs: dict

    def values(self, name) -> np.ndarray:
        """The values of variable or coordinate ``name``."""
        entry = self.data[name] if name in self.data else self.coords[name]
        return np.asarray(entry[1])

    def __contains__(self, name):
        return name in self.data or name in self.coords

    @property
    def sizes(self) -> dict:
        out = {}
        for dims, values, _ in (*self.coords.values(), *self.data.values()):
            out.update(zip(dims, np.shape(values)))
        return out


def normalised(entries) -> dict:
    """``{name: values | (dims, values[, attrs])}`` as ``{name: (dims, ndarray, attrs)}`` (a bare
    value: a dimension coordinate of its own name)."""
    out = {}
    for name, entry in entries.items():
        if not isinstance(entry, tuple):
            entry = ((name,), entry)
        dims, values, attrs = (entry + ({},))[:3]
        out[name] = ((dims,) if isinstance(dims, str) else tuple(dims), np.asarray(values), dict(attrs))
    return out


def arrays_to_dataset(arrays: ResultArrays):
    """The xarray Dataset of ``arrays`` (on xarray's fast path: the arrays are taken as they are,
    which also spares the first Dataset of a process xarray's probe for dask arrays, ~0.2 s)."""
    import pandas as pd
    import xarray as xr

    def variables(entries):
        return {name: xr.Variable(dims, values, attrs, fastpath=True) for name, (dims, values, attrs) in entries.items()}
    coords = variables(arrays.coords)
    # the pandas indexes built here: xarray's default path asks whether the values are a dask
    # collection, which imports dask (~0.1 s, measured)
    indexes = {name: xr.indexes.PandasIndex(pd.Index(var.values), name) for name, var in coords.items()}
    return xr.Dataset(variables(arrays.data), coords=xr.Coordinates(coords, indexes=indexes), attrs=dict(arrays.attrs))


def arrays_from_dataset(ds) -> ResultArrays:
    """The :class:`ResultArrays` of an xarray Dataset (a loaded or changed result)."""
    coords = {name: (v.dims, v.values, dict(v.attrs)) for name, v in ds.coords.items()}
    data = {name: (v.dims, v.values, dict(v.attrs)) for name, v in ds.data_vars.items()}
    return ResultArrays(data, coords, dict(ds.attrs))


def _set_attributes(obj, attrs):
    for key, value in attrs.items():
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
            obj.setncattr_string(key, list(value))
        elif isinstance(value, (bool, np.bool_)):
            raise TypeError(f"netCDF attribute {key!r}: a boolean (write it as 0 / 1)")
        else:
            obj.setncattr(key, value)


def write_netcdf_arrays(arrays: ResultArrays, path) -> None:
    """Write ``arrays`` to a netCDF4 file at ``path`` with the netCDF4 library alone."""
    import netCDF4
    with netCDF4.Dataset(str(path), "w", format="NETCDF4") as nc:
        for dim, size in arrays.sizes.items():
            nc.createDimension(dim, size)
        for name, (dims, values, attrs) in (*arrays.coords.items(), *arrays.data.items()):
            if values.dtype.kind in "UO":
                var = nc.createVariable(name, str, dims)
                var[:] = values.astype(object)
            else:
                fill = np.nan if values.dtype.kind == "f" else None
                var = nc.createVariable(name, values.dtype, dims, fill_value=fill)
                var[:] = values
            _set_attributes(var, attrs)
        _set_attributes(nc, arrays.attrs)
