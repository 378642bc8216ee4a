"""``gearuq export``: an archive as netCDF (one file) or CSV (samples and indices) for other tools."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .archive import Archive

__all__ = ["export"]


def _plain_attrs(attrs: Mapping[Any, Any]) -> dict[str, str | int | float]:
    """Attributes netCDF3 can hold: 32-bit integers, floats, strings (anything else as JSON text)."""
    out: dict[str, str | int | float] = {}
    for k, v in attrs.items():
        if isinstance(v, bool):
            out[str(k)] = int(v)
        elif isinstance(v, int) and not -(2**31) <= v < 2**31:
            out[str(k)] = str(v)  # netCDF3 attributes hold 32-bit integers at most (seeds are 63-bit)
        elif isinstance(v, (str, int, float)):
            out[str(k)] = v
        elif isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v):
            out[str(k)] = ", ".join(v)
        else:
            out[str(k)] = json.dumps(v)
    return out


def export(path: Path, fmt: str, out: Path | None = None) -> list[Path]:
    """Write ``path`` (read-only) as ``NAME.nc`` or ``NAME_samples.csv`` + ``NAME_indices.csv``; return the files."""
    arch = Archive.open(path)
    ds = arch.dataset().load()
    name = ds.attrs.get("study_name", Path(path).stem)
    out = Path(out) if out is not None else Path(path).parent
    out.mkdir(parents=True, exist_ok=True)
    if fmt == "netcdf":
        target = out / f"{name}.nc"
        import xarray as xr

        def plain(var: xr.DataArray) -> xr.Variable:
            values = var.values
            if values.dtype.kind in "OT":  # variable-length strings -> fixed-width for netCDF3
                values = np.array([str(x) for x in values.ravel()], dtype=str).reshape(values.shape)
            elif values.dtype == np.int64:
                values = values.astype(np.int32)  # netCDF3 has no 64-bit integers
            return xr.Variable(var.dims, values, _plain_attrs(var.attrs))

        clean = xr.Dataset({k: plain(v) for k, v in ds.data_vars.items()},
                           coords={k: plain(v) for k, v in ds.coords.items()}, attrs=_plain_attrs(ds.attrs))
        clean.to_netcdf(target, engine="scipy")
        return [target]
    if fmt != "csv":
        raise ValueError(f"format must be 'netcdf' or 'csv'; got {fmt!r}")
    # columns: the inputs, then the outputs, then the per-sample records, then anything else per sample
    inputs = [v for v in ds.attrs.get("inputs", []) if v in ds]
    outputs = [v for v in ds.attrs.get("outputs", []) if v in ds and ds[v].dims == ("sample",)]
    records = [v for v in ("status", "error", "wall_time", "worker") if v in ds]
    rest = [v for v in ds.data_vars if ds[v].dims == ("sample",) and v not in inputs + outputs + records]
    samples = ds[inputs + outputs + records + rest].to_dataframe()[inputs + outputs + records + rest]
    first = out / f"{name}_samples.csv"
    samples.to_csv(first)
    files = [first]
    index_vars = [v for v in ds.data_vars if "output" in ds[v].dims and "sample" not in ds[v].dims
                  and set(ds[v].dims) <= {"output", "factor"}]
    if index_vars:
        second = out / f"{name}_indices.csv"
        ds[index_vars].to_dataframe().to_csv(second)
        files.append(second)
    return files
