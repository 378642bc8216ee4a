"""The zarr archive of a study: one labelled xarray dataset over a ``sample`` dimension.

Layout (``docs/archive-format.md``): every sampled input and every output as a
variable with ``units`` and ``long_name``; ``status`` (CF flags pending / ok /
failed / invalid), ``error``, ``wall_time`` and ``worker`` per sample; the
design's unit-cube coordinates and Saltelli blocks; ``chunk_hash`` per chunk;
the sensitivity results over ``output`` and ``factor`` dimensions; provenance
in the global attributes (study text and hash, seeds, preset and fixed
parameters, versions, platform, times).

Crash safety: the template is written under a temporary name and renamed into
place only when complete. Afterwards only chunk-aligned region writes happen,
all from one writer (the ``run`` process), one zarr chunk per sample chunk, so
no two writes touch the same zarr chunk; zarr writes each chunk file atomically.
A chunk is committed by writing its status last: a crash before that leaves the
chunk pending, and it is evaluated again on resume.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import os
import platform
import shutil
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import checkpoints
from .errors import ArchiveError
from .models import Model
from .sampling import Design, bootstrap_seed, design_seed
from .schema import Study
from .status import FLAG_MEANINGS, FLAG_VALUES

if TYPE_CHECKING:
    import xarray as xr
    import zarr

__all__ = ["Archive", "open_archive", "archive_path", "versions", "chunk_digest", "FORMAT_VERSION",
           "HASHED_PER_SAMPLE"]

FORMAT_VERSION = 1
STATE_KEY = "gearuq_state"
HASHED_PER_SAMPLE = ("status", "error")


def open_archive(path: str | Path) -> xr.Dataset:
    """The archive at ``path`` (``OUT/NAME.zarr``) as a lazy, read-only xarray Dataset.

    The same as ``xarray.open_zarr(path, consolidated=False)``, after checking that ``path`` is a gearuq archive
    (:class:`~gearuq.study.errors.ArchiveError` otherwise). ``docs/archive-format.md`` describes what it holds.
    """
    return Archive.open(path).dataset()


def archive_path(study: Study, out_dir: str | Path) -> Path:
    """``OUT_DIR/NAME.zarr``; the name is validated (no separators, no '..') and must stay inside OUT_DIR."""
    out = Path(out_dir).resolve()
    path = (out / f"{study.name}.zarr").resolve()
    if path.parent != out:
        raise ArchiveError(f"study name {study.name!r} would write outside {out}")
    return path


def versions() -> dict[str, str]:
    """Versions of gearuq, its dependencies and Python, for provenance."""
    from importlib import metadata

    out = {"gearuq": _gearuq_version(), "python": sys.version.split()[0]}
    for dist in ("numpy", "scipy", "numba", "xarray", "zarr", "dask", "distributed", "SALib", "matplotlib"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def _gearuq_version() -> str:
    from .. import __version__

    return __version__


def now() -> str:
    """The current UTC time, ISO 8601 to the second (as the archive records times)."""
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def chunk_digest(values: NDArray[Any]) -> str:
    """sha256 of one variable's values in a chunk (little-endian bytes; strings joined; NaN-stable)."""
    a = np.asarray(values)
    h = hashlib.sha256(f"{a.shape}".encode())
    if a.dtype.kind in "fiub":
        h.update(np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes())
    else:
        h.update("\x1f".join(str(x) for x in a.ravel()).encode())
    return h.hexdigest()


@dataclass
class Archive:
    """A study archive on disk. Open with :meth:`open` (read-only by default) or :meth:`create`."""

    path: Path
    read_only: bool = True
    # the opened group and arrays (metadata read once: the run process is the archive's only writer)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    # -- creation ----------------------------------------------------------------------------------------------
    @classmethod
    def create(cls, path: Path, study: Study, design: Design, model: Model, *, command: str = "") -> Archive:
        """Write the template (design, pending statuses, provenance) atomically at ``path``."""
        import dask.array as da
        import xarray as xr

        path = Path(path)
        for stale in path.parent.glob(path.name + ".tmp-*"):  # a template whose writer died: never complete
            shutil.rmtree(stale, ignore_errors=True)
        tmp = path.with_name(path.name + f".tmp-{os.getpid()}")
        n = len(design)
        chunk = study.execution.chunk_size
        n_chunks = -(-n // chunk)
        coords: dict[str, Any] = {"sample": np.arange(n, dtype=np.int64),
                                  "chunk": np.arange(n_chunks, dtype=np.int64)}
        data: dict[str, Any] = {}
        varying = [i.name for i in study.varying]
        coords["input"] = np.array(varying, dtype=object)
        described = model.parameters(tuple(i.name for i in study.inputs))
        for spec in study.inputs:
            attrs = {"units": described[spec.name].units, "long_name": described[spec.name].long_name,
                     "distribution": spec.distribution_text, "group": spec.group or "",
                     "dependence": spec.dependence}
            data[spec.name] = (("sample",), design.values[spec.name], attrs)
        data["design_unit"] = (("sample", "input"), design.unit,
                               {"long_name": "unit-cube coordinates of the design (before the inverse CDFs)",
                                "units": "1"})
        data["design_block"] = (("sample",), design.block.astype(np.int64),
                                {"long_name": "Saltelli block (sobol) or trajectory (morris) of the sample"})
        data["design_role"] = (("sample",), design.role.astype(object),
                               {"long_name": "role of the sample in its Saltelli block (A, B, AB<k>, BA<k>)"})
        outputs = model.outputs()
        coords.update(model.output_coords())
        for name, out in outputs.items():
            shape = (n,) + tuple(len(coords[d]) for d in out.dims)
            chunks = (chunk,) + tuple(len(coords[d]) for d in out.dims)
            data[name] = (("sample",) + out.dims, da.full(shape, np.nan, chunks=chunks),
                          {"units": out.units, "long_name": out.long_name})
        data["status"] = (("sample",), np.zeros(n, dtype=np.int8),
                          {"long_name": "evaluation status", "flag_values": FLAG_VALUES,
                           "flag_meanings": FLAG_MEANINGS})
        data["error"] = (("sample",), np.full(n, "", dtype=object),
                         {"long_name": "why the sample failed or is invalid ('' when ok)"})
        data["wall_time"] = (("sample",), da.full(n, np.nan, chunks=chunk),
                             {"long_name": "evaluation wall time per sample (chunk time / samples)", "units": "s"})
        data["worker"] = (("sample",), np.full(n, "", dtype=object),
                          {"long_name": "host:pid of the process that evaluated the sample"})
        hashed = sorted(set([i.name for i in study.inputs] + list(outputs) + list(HASHED_PER_SAMPLE)))
        coords["hashed"] = np.array(hashed, dtype=object)
        data["chunk_hash"] = (("chunk", "hashed"), np.full((n_chunks, len(hashed)), "", dtype=object),
                              {"long_name": "sha256 of each variable's values in the chunk, written with the chunk "
                                            "('' while the chunk is pending)"})
        ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords=coords)
        for dim, (units, long_name) in COORD_ATTRS.items():
            if dim in ds.coords:
                ds[dim].attrs.update({"units": units, "long_name": long_name} if units else {"long_name": long_name})
        for var in ds.variables.values():
            if "sample" in var.dims and not hasattr(var.data, "chunks"):
                var.encoding["chunks"] = tuple(chunk if d == "sample" else var.sizes[d] for d in var.dims)
        ds["chunk_hash"].encoding["chunks"] = (1, len(hashed))
        ds.attrs.update(_provenance(study, model, n, command))
        ds.attrs[STATE_KEY] = "template"
        ds.to_zarr(tmp, mode="w-", compute=False, consolidated=False, zarr_format=3)
        arch = cls(tmp, read_only=False)
        arch.set_attrs({STATE_KEY: "ready"})
        checkpoints.reached("template", path)
        os.replace(tmp, path)
        return cls(path, read_only=False)

    @classmethod
    def open(cls, path: str | Path, *, read_only: bool = True) -> Archive:
        path = Path(path)
        if not (path / "zarr.json").is_file():
            raise ArchiveError(f"{path} is not a gearuq archive (no zarr.json)")
        arch = cls(path, read_only=read_only)
        if arch.attrs.get(STATE_KEY) is None:
            raise ArchiveError(f"{path} is not a gearuq archive (no {STATE_KEY} attribute)")
        return arch

    # -- access -------------------------------------------------------------------------------------------------
    def _group(self) -> zarr.Group:
        if "group" not in self._cache:
            import zarr

            store = zarr.storage.LocalStore(self.path, read_only=self.read_only)
            self._cache["group"] = zarr.open_group(store, mode="r" if self.read_only else "r+", zarr_format=3)
        return self._cache["group"]

    def _array(self, name: str) -> zarr.Array:
        arrays = self._cache.setdefault("arrays", {})
        if name not in arrays:
            import zarr

            arr = self._group()[name]
            if not isinstance(arr, zarr.Array):
                raise ArchiveError(f"{self.path}: {name!r} is a group, not an array")
            arrays[name] = arr
        return arrays[name]

    def _forget(self) -> None:
        """Drop the opened handles (after variables were added, removed or resized)."""
        self._cache.clear()

    @property
    def attrs(self) -> dict[str, Any]:
        return dict(self._group().attrs)

    def set_attrs(self, values: Mapping[str, Any]) -> None:
        if self.read_only:
            raise ArchiveError(f"{self.path} is open read-only")
        self._group().attrs.update(dict(values))

    def dataset(self) -> xr.Dataset:
        """The archive as a lazy xarray Dataset (read-only store)."""
        import xarray as xr
        import zarr

        store = zarr.storage.LocalStore(self.path, read_only=True)
        return xr.open_zarr(store, consolidated=False, zarr_format=3)

    def read(self, name: str, sl: slice | None = None) -> NDArray[Any]:
        arr = self._array(name)
        return np.asarray(arr[sl] if sl is not None else arr[...])

    def names(self) -> list[str]:
        return [k for k, _ in self._group().arrays()]

    @property
    def chunk_size(self) -> int:
        return int(self._array("status").chunks[0])

    @property
    def n_samples(self) -> int:
        return int(self._array("status").shape[0])

    def output_names(self) -> list[str]:
        return self._names("outputs")

    def input_names(self) -> list[str]:
        return self._names("inputs")

    def _names(self, key: str) -> list[str]:
        value = self._group().attrs.get(key, [])
        return [str(x) for x in value] if isinstance(value, list) else []

    def shape(self, name: str) -> tuple[int, ...]:
        return tuple(self._array(name).shape)

    def dims(self, name: str) -> tuple[str, ...]:
        """The dimension names of a stored variable (``('sample', ...)`` for a per-sample one)."""
        return _dims(self._array(name))

    # -- writing ------------------------------------------------------------------------------------------------
    def write_chunk(self, chunk: int, values: Mapping[str, NDArray[Any]]) -> None:
        """Write one chunk's outputs and per-sample records, then its hash, then its status (the commit)."""
        if self.read_only:
            raise ArchiveError(f"{self.path} is open read-only")
        size = self.chunk_size
        sl = slice(chunk * size, min((chunk + 1) * size, self.n_samples))
        names = [k for k in values if k != "status"]
        if "hashed" not in self._cache:
            self._cache["hashed"] = [str(x) for x in self.read("hashed")]
        digests = [chunk_digest(values[name] if name in values else self.read(name, sl))
                   for name in self._cache["hashed"]]
        checkpoints.reached("chunk_write", self.path)
        for j, name in enumerate(names):
            self._array(name)[sl] = values[name]
            if j == len(names) // 2:
                checkpoints.reached("mid_write", self.path)
        self._array("chunk_hash")[chunk:chunk + 1] = np.array([digests], dtype=object)
        checkpoints.reached("before_status", self.path)
        self._array("status")[sl] = values["status"]
        checkpoints.reached("after_chunk", self.path)

    def write_dataset(self, ds: xr.Dataset, *, drop: tuple[str, ...] = ()) -> None:
        """Add or replace non-sample variables (the analysis) with xarray."""
        import zarr

        if self.read_only:
            raise ArchiveError(f"{self.path} is open read-only")
        g = self._group()
        for name in [str(v) for v in ds.data_vars] + list(drop):
            if name in g:
                del g[name]
        for dim in (str(d) for d in ds.dims):
            if dim in g and dim not in ("sample", "chunk", "input"):
                del g[dim]
        self._forget()
        g = self._group()
        kept = dict(g.attrs)  # xarray's append mode rewrites the group attributes: keep the provenance
        store = zarr.storage.LocalStore(self.path)
        ds.to_zarr(store, mode="a", consolidated=False, zarr_format=3)
        self._forget()
        g = self._group()
        lost = {k: v for k, v in kept.items() if g.attrs.get(k) != v}
        if lost:
            g.attrs.update(lost)

    def delete_variables(self, names: list[str]) -> None:
        g = self._group()
        for name in names:
            if name in g:
                del g[name]
        self._forget()

    # -- growth (run --extend) ----------------------------------------------------------------------------------
    def extend(self, study: Study, design: Design) -> None:
        """Grow every per-sample variable to ``len(design)`` samples, writing the new inputs (idempotent).

        An ``extending_to`` marker is set first, so a crash midway is completed on the next run.
        """
        self._forget()
        g = self._group()
        n_old, n_new = self.n_samples, len(design)
        self.set_attrs({"extending_to": n_new})
        size = self.chunk_size
        for _, arr in list(g.arrays()):
            if arr.ndim and "sample" in _dims(arr) and arr.shape[0] != n_new:
                arr.resize((n_new,) + arr.shape[1:])
        n_chunks = -(-n_new // size)
        self._forget()  # the handles opened before the resize know the old shapes
        table = self._array("chunk_hash")
        if table.shape[0] != n_chunks:
            table.resize((n_chunks, table.shape[1]))
            self._array("chunk").resize((n_chunks,))
        self._array("chunk")[:] = np.arange(n_chunks)
        self._array("sample")[:] = np.arange(n_new)
        new = slice(n_old, n_new) if n_old < n_new else slice(0, 0)
        for name, values in design.values.items():
            self._array(name)[new] = values[new]
        self._array("design_unit")[new] = design.unit[new]
        self._array("design_block")[new] = design.block[new]
        self._array("design_role")[new] = design.role[new]
        attrs = self.attrs
        history = list(attrs.get("extensions", []))
        if not history or history[-1].get("to") != n_new:
            history.append({"from": int(attrs.get("n_samples", n_old)), "to": n_new, "at": now()})
        self.set_attrs({"n_samples": n_new, "samples": study.samples, "extensions": history,
                        "n_evaluations": n_new, "extending_to": 0})
        self._forget()


COORD_ATTRS = {
    "sample": ("", "index of the evaluation in the design"),
    "chunk": ("", "index of the archive chunk (chunk_size samples)"),
    "input": ("", "sampled input (design dimension)"),
    "hashed": ("", "variable covered by chunk_hash"),
    "time": ("s", "simulation time of the recorded window (after the transient)"),
    "frequency": ("Hz", "frequency of the one-sided spectrum (resolution 1 / record length)"),
    "position": ("m", "line-of-action coordinate of the contact point, from the pinion base tangent point"),
    "phase": ("1", "mesh phase over one mesh cycle (0: a new tooth pair enters)"),
    "vmd_time": ("s", "time of the signal given to VMD (resampled to vmd_sample_rate)"),
    "mode": ("", "VMD mode, ascending centre frequency (1 = IMF1)"),
    "harmonic": ("", "mesh harmonic k of k f_m"),
    "sideband": ("", "sideband offset around the mesh harmonic"),
}


def _dims(arr: zarr.Array) -> tuple[str, ...]:
    meta = arr.metadata
    names = getattr(meta, "dimension_names", None)
    return tuple(names or ())


def _provenance(study: Study, model: Model, n: int, command: str) -> dict[str, Any]:
    about = model.provenance()
    return {
        "title": f"gearuq study {study.name!r}",
        "Conventions": "CF-1.11",
        "gearuq_format": FORMAT_VERSION,
        "gearuq_version": _gearuq_version(),
        "study_name": study.name,
        "study_toml": study.text,
        "study_sha256": study.sha256,
        "study_path": str(study.path) if study.path else "",
        "study_description": study.description,
        "design": study.design,
        "samples": study.samples if study.samples is not None else 0,
        "second_order": study.second_order,
        "seed": study.seed,
        "design_seed": design_seed(study),
        "bootstrap_seed": bootstrap_seed(study),
        "model": about["model"],
        "preset": about["preset"],
        "model_parameters": about["model_parameters"],
        "model_options": about["model_options"],
        "inputs": [i.name for i in study.inputs],
        "factors": list(study.factors),
        "groups": study.factor_inputs,
        "joint_distributions": {g: j.provenance() for g, j in study.joints.items()},
        "outputs": list(model.outputs()),
        "analysed_outputs": list(study.outputs),
        "n_samples": n,
        "n_evaluations": n,
        "versions": versions(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "created": now(),
        "history": f"{now()} created by: {command}" if command else f"{now()} created",
        "runs": [],
    }
