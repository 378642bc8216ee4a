"""``gearuq export``: an archive as netCDF (one file) or CSV (samples and indices) for other tools."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .archive import STUDY_NAME_RE, Archive
from .errors import ArchiveCorrupt, UsageError

__all__ = ["export", "file_stem"]


def file_stem(attrs: Mapping[str, Any], path: Path) -> str:
    """The archive's study name, as files written from it are named: re-validated here (it was validated when the
    archive was written), so a tampered attribute can never name a file outside the destination."""
    name = attrs.get("study_name")
    if not isinstance(name, str) or not STUDY_NAME_RE.fullmatch(name):
        raise ArchiveCorrupt(f"{path}: the attribute study_name {name!r} is not a study name (the archive was "
                             f"edited); `python -m gearuq verify {path}` lists what else differs")
    return name


def _inside(folder: Path, name: str) -> Path:
    target = folder / name
    if target.resolve().parent != folder.resolve():
        raise ArchiveCorrupt(f"{target} would be written outside {folder}")
    return target


def _write(target: Path, write: Callable[[Path], None]) -> None:
    """Write ``target`` whole or not at all (a temporary file beside it, then a rename)."""
    tmp = target.with_name(target.name + ".partial")
    try:
        write(tmp)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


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
    name = file_stem(arch.attrs, Path(path))
    out = Path(out) if out is not None else Path(path).parent
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: is a file, not a folder")
    a_res, o_res = Path(path).resolve(), out.resolve()
    if o_res == a_res or a_res in o_res.parents:
        raise UsageError(f"--out {out} is inside the archive {path}; the archive is never written")
    if fmt not in ("netcdf", "csv"):
        raise ValueError(f"format must be 'netcdf' or 'csv'; got {fmt!r}")
    try:
        ds = arch.dataset().load()
    except Exception as err:  # a damaged chunk or metadata document: say what verify finds (exit 4)
        from .verify import damage

        found = damage(path, err)
        if found is None:
            raise
        raise found from None
    out.mkdir(parents=True, exist_ok=True)
    if fmt == "netcdf":
        target = _inside(out, f"{name}.nc")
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
        _write(target, lambda p: clean.to_netcdf(p, engine="scipy"))
        return [target]
    # columns: the inputs, then the outputs, then the per-sample records, then anything else per sample
    inputs = [v for v in ds.attrs.get("inputs", []) if v in ds]
    outputs = [v for v in ds.attrs.get("outputs", []) if v in ds and ds[v].dims == ("sample",)]
    records = [v for v in ("status", "error", "wall_time", "worker") if v in ds]
    rest = [v for v in ds.data_vars if ds[v].dims == ("sample",) and v not in inputs + outputs + records]
    samples = ds[inputs + outputs + records + rest].to_dataframe()[inputs + outputs + records + rest]
    first = _inside(out, f"{name}_samples.csv")
    _write(first, samples.to_csv)
    files = [first]
    index_vars = [v for v in ds.data_vars if "output" in ds[v].dims and "sample" not in ds[v].dims
                  and set(ds[v].dims) <= {"output", "factor"}]
    if index_vars:
        second = _inside(out, f"{name}_indices.csv")
        table = ds[index_vars].to_dataframe()
        _write(second, table.to_csv)
        files.append(second)
    return files
