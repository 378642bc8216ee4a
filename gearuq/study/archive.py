"""The zarr archive of a study: one labelled xarray dataset over a ``sample`` dimension.

Layout (``docs/archive-format.md``): every sampled input and every output as a
variable with ``units`` and ``long_name``; ``status`` (CF flags pending / ok /
failed / invalid), ``error``, ``wall_time`` and ``worker`` per sample; the
design's unit-cube coordinates and Saltelli blocks; ``chunk_hash`` per chunk;
the analysis (the sensitivity results over ``output`` and ``factor``
dimensions); provenance in the global attributes (study text and hash, seeds,
preset and fixed parameters, versions, platform, times). :data:`RESERVED_NAMES`
lists every name the layout uses: a study's inputs, outputs and groups may not
take one.

Crash safety, at every instant:

* the template is written as ``NAME.zarr.partial`` (an exact name: no other
  study's file can be it) and renamed into place when complete;
* afterwards only chunk-aligned region writes happen, all from one writer (the
  ``run`` process), one zarr chunk per sample chunk; zarr writes each chunk file
  and each metadata document atomically (a temporary file, then a rename). A
  chunk is committed by writing its status last: a crash before that leaves the
  chunk pending, and it is evaluated again on resume;
* the global attributes are only ever replaced whole, by one put that holds the
  whole state (:meth:`Archive.put_attrs`): never absent, never partial;
* the analysis is written beside the archive's variables, moved in by renames,
  and committed by one attribute put (:meth:`Archive.replace_analysis`);
* growth (``--extend``) sets a marker first, resizes, and clears the marker in
  the same put that records the new size, so a cut-off growth is completed by
  the next run, to the size that was asked for.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import inspect
import json
import os
import platform
import re
import shutil
import sys
import warnings
from collections.abc import Hashable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import checkpoints
from .chunkfiles import read_direct
from .errors import ArchiveCorrupt, ArchiveError
from .models import Model
from .sampling import Design, bootstrap_seed, design_seed
from .schema import Study
from .sensitivity import ANALYSIS_COORDS, ANALYSIS_DIMS, ANALYSIS_VARIABLES
from .status import FLAG_MEANINGS, FLAG_VALUES, Status

if TYPE_CHECKING:
    import xarray as xr
    import zarr

__all__ = ["Archive", "open_archive", "archive_path", "versions", "chunk_digest", "FORMAT_VERSION",
           "HASHED_PER_SAMPLE", "RESERVED", "RESERVED_NAMES", "RECORDS", "DESIGN_VARIABLES", "TEXT_VARIABLES",
           "layout_order", "STUDY_NAME_RE", "study_attributes", "final_samples"]

FORMAT_VERSION = 2
STATE_KEY = "gearuq_state"
HASHED_PER_SAMPLE = ("status", "error")
#: The per-sample records of every archive, in layout order.
RECORDS = ("status", "error", "wall_time", "worker")
#: The design as stored, per sample.
DESIGN_VARIABLES = ("design_unit", "design_block", "design_role")
#: The coordinates every archive has.
CORE_COORDS = ("sample", "chunk", "input", "hashed")
#: Text data variables: stored as zarr variable-length bytes holding UTF-8 (attribute ``_Encoding``), which plain
#: xarray loads as Python strings of any length (object dtype), so that whole-dataset operations work on them.
TEXT_VARIABLES = ("design_role", "error", "worker", "chunk_hash")
#: Folders inside an archive that only the writer uses, while it replaces the analysis.
STAGING, TRASH = ".gearuq-staging", ".gearuq-trash"
#: zarr's temporary file of a metadata or chunk put (``zarr.<uuid4 hex>.partial``), left by a kill mid-put.
_ZARR_PARTIAL = re.compile(r".+\.[0-9a-f]{32}\.partial")
#: A study name as [study] name allows it (the same rule as the schema's; re-checked when an archive is read,
#: because export and report name files after it).
STUDY_NAME_RE = re.compile(r"(?!.*\.\.)[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")

#: Global attributes of the analysis commit (also the marker of an interrupted one).
ANALYSIS_STATE = "analysis_state"
ANALYSIS_STORED = "analysis_variables"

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

#: Every name the archive's layout uses for a variable, coordinate or dimension (and the writer's own folders),
#: with its use there: the one list that a study's input, output and group names are checked against
#: (``schema.checks``), case-insensitively (the variables are folders, and file systems may ignore case).
RESERVED: dict[str, str] = {
    **{name: "a coordinate of every archive" for name in CORE_COORDS},
    **{name: "a variable of the archive's design" for name in DESIGN_VARIABLES},
    **{name: "a per-sample record of every archive" for name in RECORDS},
    "chunk_hash": "the per-chunk hashes of every archive",
    **{name: "a dimension of the gear chain's outputs" for name in COORD_ATTRS if name not in CORE_COORDS},
    **{name: "a variable of the archive's analysis" for name in ANALYSIS_VARIABLES},
    **{name: "a dimension of the archive's analysis" for name in ANALYSIS_DIMS},
    **{name: "a coordinate of the archive's analysis" for name in ANALYSIS_COORDS},
    STAGING: "a folder the archive's writer uses", TRASH: "a folder the archive's writer uses",
}
RESERVED_NAMES: tuple[str, ...] = tuple(RESERVED)


def open_archive(path: str | Path) -> xr.Dataset:
    """The archive at ``path`` (``OUT/NAME.zarr``) as a lazy, read-only xarray Dataset.

    The same as ``xarray.open_zarr(path, consolidated=False)`` (in the documented order of the variables), after
    checking that ``path`` is a gearuq archive (:class:`~gearuq.study.errors.ArchiveError` otherwise).
    ``docs/archive-format.md`` describes what it holds.
    """
    return Archive.open(path).dataset()


def archive_path(study: Study, out_dir: str | Path) -> Path:
    """``OUT_DIR/NAME.zarr``; the name is validated (no separators, no '..') and must stay inside OUT_DIR."""
    if not STUDY_NAME_RE.fullmatch(study.name):
        raise ArchiveError(f"study name {study.name!r} cannot be used as an archive name")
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


def final_samples(status: NDArray[Any]) -> NDArray[np.bool_]:
    """The samples of a chunk whose status is final (ok or invalid): what its hashes cover."""
    codes = np.asarray(status)
    return (codes == Status.OK) | (codes == Status.INVALID)


def chunk_digest(values: NDArray[Any], keep: NDArray[np.bool_] | None = None) -> str:
    """sha256 of one variable's values in a chunk: of the samples ``keep`` (their positions in the chunk, then
    their values), or of all; numbers as little-endian bytes, strings joined by U+001F; NaN-stable."""
    a = np.asarray(values)
    if keep is not None:
        keep = np.asarray(keep, dtype=bool)
        a = a[keep]
    h = hashlib.sha256(f"{a.shape}".encode())
    if keep is not None:
        h.update(np.flatnonzero(keep).astype("<i8").tobytes())
    if a.dtype.kind in "fiub":
        h.update(np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<")).tobytes())
    else:
        h.update("\x1f".join(str(x) for x in a.ravel()).encode())
    return h.hexdigest()


def layout_order(names: Iterable[str], attrs: Mapping[str, Any]) -> list[str]:
    """``names`` (data variables) in the documented order: the inputs (study order), the design, the outputs
    (storage order), the per-sample records, ``chunk_hash``, the analysis variables, then any other by name."""
    names = list(names)
    rank: dict[str, int] = {}
    groups: list[Iterable[Any]] = [_list(attrs.get("inputs")), DESIGN_VARIABLES, _list(attrs.get("outputs")), RECORDS,
                                   ("chunk_hash",), ANALYSIS_VARIABLES]
    for group in groups:
        for name in group:
            rank.setdefault(str(name), len(rank))
    return sorted(names, key=lambda n: (rank.get(n, len(rank)), n))


def _coord_order(names: Iterable[str]) -> list[str]:
    rank = {n: i for i, n in enumerate(tuple(COORD_ATTRS) + ANALYSIS_DIMS + ANALYSIS_COORDS)}
    return sorted(names, key=lambda n: (rank.get(n, len(rank)), n))


def _list(value: Any) -> list[Any]:
    return value if isinstance(value, list) else []


@contextmanager
def _quiet_dtypes() -> Iterator[None]:
    """zarr warns that variable-length bytes have no Zarr v3 specification yet each time such an array's metadata
    is written; the layout chooses them knowingly (docs/archive-format.md), so the writer silences that warning."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"The data type .* does not have a Zarr V3 specification")
        yield


def _encode_text(values: Any) -> NDArray[np.object_]:
    a = np.asarray(values, dtype=object)
    return np.array([x if isinstance(x, bytes) else str(x).encode("utf-8") for x in a.ravel()],
                    dtype=object).reshape(a.shape)


def _decode_text(values: NDArray[Any]) -> NDArray[np.object_]:
    a = np.asarray(values, dtype=object)
    return np.array([x.decode("utf-8", errors="replace") if isinstance(x, bytes) else str(x) for x in a.ravel()],
                    dtype=object).reshape(a.shape)


def _plain_index(var: Any) -> bool:
    """Whether an index coordinate's stored values are its values (integers that no CF attribute decodes)."""
    cf = {"_FillValue", "missing_value", "scale_factor", "add_offset", "calendar"}
    return (np.dtype(var.dtype).kind in "iu" and np.dtype(var.encoding.get("dtype", var.dtype)) == var.dtype
            and not (cf & (set(var.encoding) | set(var.attrs))) and "since" not in str(var.attrs.get("units", "")))


def _read_root(path: Path) -> dict[str, Any]:
    """The global attributes in ``path/zarr.json``; :class:`ArchiveCorrupt` when the document is damaged."""
    meta = path / "zarr.json"
    try:
        doc = json.loads(meta.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ArchiveCorrupt(f"{meta}: the root metadata is damaged ({type(err).__name__}: {err}); "
                             f"`python -m gearuq verify {path}` lists what else is") from None
    if not isinstance(doc, dict) or doc.get("node_type") != "group" or doc.get("zarr_format") != 3:
        raise ArchiveError(f"{path} is not a gearuq archive ({meta} is not the metadata of a Zarr v3 group)")
    attrs = doc.get("attributes", {})
    if not isinstance(attrs, dict):
        raise ArchiveCorrupt(f"{meta}: the global attributes are a {type(attrs).__name__}, not a mapping")
    return attrs


@dataclass
class Archive:
    """A study archive on disk. Open with :meth:`open` (read-only by default) or :meth:`create`."""

    path: Path
    read_only: bool = True
    # the opened group and arrays (metadata read once: the run process is the archive's only writer)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    # -- creation ----------------------------------------------------------------------------------------------
    @classmethod
    def create(cls, path: Path, study: Study, design: Design, model: Model, *, command: str = "",
               attrs: Mapping[str, Any] | None = None) -> Archive:
        """Write the template (design, pending statuses, provenance, ``attrs``) atomically at ``path``.

        The caller holds the writer lock, so a template left by a writer that died is removed by its exact name.
        """
        import dask.array as da
        import xarray as xr
        import zarr

        path = Path(path)
        tmp = path.with_name(path.name + ".partial")
        if tmp.exists():
            shutil.rmtree(tmp)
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
            attrs_in = {"units": described[spec.name].units, "long_name": described[spec.name].long_name,
                        "distribution": spec.distribution_text, "group": spec.group or "",
                        "dependence": spec.dependence}
            data[spec.name] = (("sample",), design.values[spec.name], attrs_in)
        data["design_unit"] = (("sample", "input"), design.unit,
                               {"long_name": "unit-cube coordinates of the design (before the inverse CDFs)",
                                "units": "1"})
        data["design_block"] = (("sample",), design.block.astype(np.int64),
                                {"long_name": "Saltelli block (sobol) or trajectory (morris) of the sample"})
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
        data["wall_time"] = (("sample",), da.full(n, np.nan, chunks=chunk),
                             {"long_name": "evaluation wall time per sample (chunk time / samples)", "units": "s"})
        hashed = sorted(set([i.name for i in study.inputs] + list(outputs) + list(HASHED_PER_SAMPLE)))
        coords["hashed"] = np.array(hashed, dtype=object)
        ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords=coords)
        for dim, (units, long_name) in COORD_ATTRS.items():
            if dim in ds.coords:
                ds[dim].attrs.update({"units": units, "long_name": long_name} if units else {"long_name": long_name})
        for var in ds.variables.values():
            if "sample" in var.dims and not hasattr(var.data, "chunks"):
                var.encoding["chunks"] = tuple(chunk if d == "sample" else var.sizes[d] for d in var.dims)
        ds.attrs.update(_provenance(study, model, n, command))
        ds.attrs.update(dict(attrs or {}))
        ds.attrs[STATE_KEY] = "template"
        ds.to_zarr(tmp, mode="w-", compute=False, consolidated=False, zarr_format=3)
        # the text variables, written with zarr: xarray would store them as zarr strings, which plain xarray
        # loads as numpy's StringDType (no missing value: `ds.where` then fails)
        g = zarr.open_group(zarr.storage.LocalStore(tmp), mode="r+", zarr_format=3, use_consolidated=False)
        text = {"design_role": ((n,), (chunk,), ("sample",), "role of the sample in its Saltelli block (A, B, "
                                                             "AB<k>, BA<k>)"),
                "error": ((n,), (chunk,), ("sample",), "why the sample failed or is invalid ('' when ok)"),
                "worker": ((n,), (chunk,), ("sample",), "host:pid of the process that evaluated the sample"),
                "chunk_hash": ((n_chunks, len(hashed)), (1, len(hashed)), ("chunk", "hashed"),
                               "sha256 of each variable's values in the chunk, written with the chunk ('' while the "
                               "chunk is pending)")}
        with _quiet_dtypes():
            for name, (shape, chunks, dims, long_name) in text.items():
                g.create_array(name, shape=shape, chunks=chunks, dtype="variable_length_bytes", fill_value=b"",
                               dimension_names=dims, attributes={"long_name": long_name, "_Encoding": "utf-8"})
        role = g["design_role"]
        assert isinstance(role, zarr.Array)
        role[...] = _encode_text(design.role)
        arch = cls(tmp, read_only=False)
        arch.put_attrs({STATE_KEY: "ready"})
        checkpoints.reached("template", path)
        os.replace(tmp, path)
        return cls(path, read_only=False)

    @classmethod
    def open(cls, path: str | Path, *, read_only: bool = True) -> Archive:
        """Open the archive at ``path``: :class:`ArchiveError` when it is not one, :class:`ArchiveCorrupt` when its
        root metadata is damaged. A writer removes what a killed writer left behind (zarr's temporary files)."""
        path = Path(path)
        if not (path / "zarr.json").is_file():
            what = "a file" if path.is_file() else ("a folder without zarr.json" if path.is_dir() else "missing")
            raise ArchiveError(f"{path} is not a gearuq archive ({what})")
        attrs = _read_root(path)
        if attrs.get(STATE_KEY) is None:
            raise ArchiveError(f"{path} is not a gearuq archive (no {STATE_KEY} attribute)")
        arch = cls(path, read_only=read_only)
        if not read_only:
            arch._remove_partials()
        return arch

    def _remove_partials(self) -> None:
        for folder, _dirs, files in os.walk(self.path):
            for name in files:
                if _ZARR_PARTIAL.fullmatch(name):
                    os.unlink(os.path.join(folder, name))

    # -- access -------------------------------------------------------------------------------------------------
    def _group(self) -> zarr.Group:
        if "group" not in self._cache:
            self._cache["group"] = self._open_group()
        return self._cache["group"]

    def _open_group(self) -> zarr.Group:
        import zarr

        store = zarr.storage.LocalStore(self.path, read_only=self.read_only)
        return zarr.open_group(store, mode="r" if self.read_only else "r+", zarr_format=3, use_consolidated=False)

    def _array(self, name: str) -> zarr.Array:
        arrays = self._cache.setdefault("arrays", {})
        if name not in arrays:
            import zarr

            try:
                arr = self._group()[name]
            except KeyError:
                raise ArchiveCorrupt(f"{self.path}: the variable {name!r} is missing; `python -m gearuq verify "
                                     f"{self.path}` lists what else is") from None
            if not isinstance(arr, zarr.Array):
                raise ArchiveCorrupt(f"{self.path}: {name!r} is a group, not an array")
            arrays[name] = arr
        return arrays[name]

    def _forget(self) -> None:
        """Drop the opened handles (after variables were added, removed or resized)."""
        self._cache.clear()

    def _writable(self) -> None:
        if self.read_only:
            raise ArchiveError(f"{self.path} is open read-only")

    @property
    def attrs(self) -> dict[str, Any]:
        """The global attributes, as on disk now."""
        return _read_root(self.path)

    def put_attrs(self, changes: Mapping[str, Any], remove: Iterable[str] = ()) -> None:
        """Change global attributes atomically: the attributes on disk are read, changed and written back whole,
        as one replacement of the root ``zarr.json`` (never a partial or empty state on disk)."""
        self._writable()
        g = self._open_group()
        new = {**g.attrs.asdict(), **dict(changes)}
        for key in remove:
            new.pop(key, None)
        g.attrs.put(new)
        self._forget()

    def set_attrs(self, values: Mapping[str, Any]) -> None:
        """Set global attributes (atomically: :meth:`put_attrs`)."""
        self.put_attrs(values)

    def dataset(self) -> xr.Dataset:
        """The archive as a lazy xarray Dataset (read-only store), variables in the documented order."""
        import xarray as xr
        import zarr

        store = zarr.storage.LocalStore(self.path, read_only=True)
        with warnings.catch_warnings():  # what a killed writer left (zarr's temporary files, the writer's private
            # folders): not part of the dataset, and the next writer removes it
            warnings.filterwarnings("ignore", message=r"Object at (.*\.partial|\.gearuq-staging|\.gearuq-trash) is "
                                                      r"not recognized")
            # xarray reads the index coordinates through zarr, chunk by chunk (2 s for 4096 chunks of `sample`):
            # where it can open without them (xarray >= 2025.7), the numeric ones come from their chunk files
            lazy: dict[str, Any] = ({"create_default_indexes": False}
                                    if "create_default_indexes" in inspect.signature(xr.open_zarr).parameters else {})
            ds = xr.open_zarr(store, consolidated=False, zarr_format=3, **lazy)
        index: dict[Hashable, Any] = {}
        for dim in ds.dims:
            if dim in ds.coords and ds[dim].dims == (dim,) and dim not in ds.xindexes:
                var = ds[dim].variable
                values = read_direct(self._array(str(dim))) if _plain_index(var) else None
                if values is None or values.shape != (ds.sizes[dim],) or values.dtype != var.dtype:
                    index[dim] = var.load()  # xarray's own decoding (or an archive that grew since it was opened)
                else:
                    index[dim] = xr.Variable(dim, values, var.attrs, var.encoding)
        ds = ds.assign_coords(index)
        out = xr.Dataset({k: ds[k].variable for k in layout_order(ds.data_vars, ds.attrs)},
                         coords={k: ds.coords[k].variable for k in _coord_order(ds.coords)}, attrs=ds.attrs)
        out.encoding = dict(ds.encoding)
        return out

    def read(self, name: str, sl: slice | None = None) -> NDArray[Any]:
        """The values of variable ``name`` (of samples or chunks ``sl``); text as Python strings."""
        arr = self._array(name)
        direct = read_direct(arr, samples=sl)  # the numeric variables (whole chunks), straight from their chunk files
        values = np.asarray(direct if direct is not None else (arr[sl] if sl is not None else arr[...]))
        if values.dtype.kind in "OST":
            return _decode_text(values)
        return values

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
        return [str(x) for x in _list(self.attrs.get(key))]

    def shape(self, name: str) -> tuple[int, ...]:
        return tuple(self._array(name).shape)

    def dims(self, name: str) -> tuple[str, ...]:
        """The dimension names of a stored variable (``('sample', ...)`` for a per-sample one)."""
        return _dims(self._array(name))

    def layout_names(self) -> set[str]:
        """The variables and coordinates of the sample layout (everything but the analysis)."""
        attrs = self.attrs
        names = set(CORE_COORDS + DESIGN_VARIABLES + RECORDS) | {"chunk_hash"}
        names |= {str(x) for x in _list(attrs.get("inputs")) + _list(attrs.get("outputs"))}
        for name in list(names):
            if name in self._group():
                names |= set(self.dims(name))
        return names

    # -- writing ------------------------------------------------------------------------------------------------
    def write_chunk(self, chunk: int, values: Mapping[str, NDArray[Any]]) -> None:
        """Write one chunk's outputs and per-sample records, then its hashes, then its statuses (the commit).

        The hashes cover the samples whose new status is final (ok or invalid): a failed or pending sample is not
        evidence (it is evaluated again). At every instant the samples final by their stored status match the
        stored hashes, except between the hash write and the status write, when the hashes cover the samples that
        are about to become final (``verify`` recognises that state)."""
        self._writable()
        size = self.chunk_size
        sl = slice(chunk * size, min((chunk + 1) * size, self.n_samples))
        names = [k for k in values if k != "status"]
        if "hashed" not in self._cache:
            self._cache["hashed"] = [str(x) for x in self.read("hashed")]
        keep = final_samples(values["status"])
        digests = [chunk_digest(values[name] if name in values else self.read(name, sl), keep)
                   for name in self._cache["hashed"]]
        checkpoints.reached("chunk_write", self.path)
        writes = [(name, sl, _encode_text(values[name]) if name in TEXT_VARIABLES else values[name]) for name in names]
        half = len(names) // 2 + 1  # the first half, then a checkpoint, then the rest
        self._write_together(writes[:half])
        if names:
            checkpoints.reached("mid_write", self.path)
        self._write_together(writes[half:])
        self._array("chunk_hash")[chunk:chunk + 1] = _encode_text([digests])
        checkpoints.reached("before_status", self.path)
        self._array("status")[sl] = values["status"]
        checkpoints.reached("after_chunk", self.path)

    def _write_together(self, writes: list[tuple[str, slice, Any]]) -> None:
        """Write each (variable, slice, values) at once, in one pass of zarr's event loop (a chunk's dozen writes
        one by one cost 1.5-1.8 times as long): every write finishes, or fails, before this returns; the first
        failure is then raised."""
        import asyncio

        from zarr.core.sync import sync

        arrays = [self._array(name).async_array for name, _, _ in writes]  # opened here: not in zarr's loop

        async def together() -> list[Any]:
            return await asyncio.gather(*(arr.setitem(sl, value)
                                          for arr, (_, sl, value) in zip(arrays, writes, strict=True)),
                                        return_exceptions=True)

        if writes:
            for outcome in sync(together()):
                if isinstance(outcome, BaseException):
                    raise outcome

    def replace_analysis(self, analysis: xr.Dataset, attrs: Mapping[str, Any]) -> None:
        """Replace the whole analysis by ``analysis`` and set the global attributes ``attrs``, in one commit.

        Every variable and coordinate outside the sample layout is the analysis: the previous analysis is
        removed, ``analysis`` written (its coordinates that belong to the layout, such as ``input``, must equal the
        archive's and are kept). The new variables are written beside the archive's (``NAME.zarr/.gearuq-staging``),
        moved in by renames, and committed by one attribute put that records them (``analysis_state`` becomes
        ``complete``); until that put the attributes say ``writing``, and the next run writes the analysis again.
        """
        self._commit(analysis, remove=None, attrs=attrs)

    def write_dataset(self, ds: xr.Dataset, *, drop: tuple[str, ...] = ()) -> None:
        """Add or replace analysis variables (and remove ``drop``), atomically as :meth:`replace_analysis`."""
        self._commit(ds, remove=tuple(drop), attrs={})

    def delete_variables(self, names: list[str]) -> None:
        """Remove analysis variables, atomically as :meth:`replace_analysis`."""
        self._commit(None, remove=tuple(names), attrs={})

    def _commit(self, new: xr.Dataset | None, remove: tuple[str, ...] | None, attrs: Mapping[str, Any]) -> None:
        """Stage ``new``, move out ``remove`` (None: the whole current analysis) and whatever ``new`` replaces, move
        in the staged variables, and commit with one attribute put."""
        import zarr

        self._writable()
        root = self.path
        self.clean_staging()
        layout = self.layout_names()
        present = set(self.names())
        current = present - layout  # everything outside the sample layout is the analysis
        if remove is None:
            leaving = current
        else:
            leaving = set(remove) & present
            if leaving & layout:
                raise ValueError(f"{root}: {sorted(leaving & layout)} belong to the sample layout, not the analysis")
        staged: list[str] = []
        self.put_attrs({ANALYSIS_STATE: "writing"})
        if new is not None and new.variables:
            ds = self._storable(new, layout)
            with _quiet_dtypes():
                ds.to_zarr(root / STAGING, mode="w", consolidated=False, zarr_format=3)
            staged = sorted(p.name for p in (root / STAGING).iterdir() if (p / "zarr.json").is_file())
        checkpoints.reached("analysis_staged", root)
        zarr.open_group(zarr.storage.LocalStore(root / TRASH), mode="w", zarr_format=3)
        for name in sorted(leaving | (set(staged) & present)):
            os.rename(root / name, root / TRASH / name)
            checkpoints.reached("analysis_swap", root)
        for name in staged:
            os.rename(root / STAGING / name, root / name)
            checkpoints.reached("analysis_swap", root)
        kept = (current - leaving - set(staged)) if remove is not None else set()
        self.put_attrs({**dict(attrs), ANALYSIS_STATE: "complete", ANALYSIS_STORED: sorted(kept | set(staged))})
        checkpoints.reached("analysis_committed", root)
        self.clean_staging()
        self._forget()

    def _storable(self, new: xr.Dataset, layout: set[str]) -> xr.Dataset:
        """``new`` as the archive stores it: no attributes at the root (the commit sets them), layout coordinates
        dropped after checking that they equal the archive's, text data variables as UTF-8 variable-length bytes."""
        ds = new.copy()
        ds.attrs = {}
        for name in [str(v) for v in ds.variables if str(v) in layout]:
            if name in ds.data_vars:
                raise ValueError(f"analysis variable {name!r} would replace a variable of the sample layout")
            mine = self.read(name) if name in self.names() else None
            theirs = np.asarray(ds[name].values)
            if mine is None or mine.shape != theirs.shape or [str(x) for x in mine] != [str(x) for x in theirs]:
                raise ValueError(f"analysis coordinate {name!r} differs from the archive's")
            ds = ds.drop_vars(name)
        for name in [str(v) for v in ds.data_vars]:
            if ds[name].dtype.kind in "OUT":
                ds[name] = ds[name].copy(data=_encode_text(ds[name].values))
                ds[name].attrs["_Encoding"] = "utf-8"
        return ds

    def clean_staging(self) -> None:
        """Remove what an interrupted analysis commit left inside the archive (its fixed, private folders)."""
        self._writable()
        for folder in (STAGING, TRASH):
            if (self.path / folder).exists():
                shutil.rmtree(self.path / folder)

    # -- growth (run --extend) ----------------------------------------------------------------------------------
    def extend(self, study: Study, design: Design) -> None:
        """Grow every per-sample variable to ``len(design)`` samples (base N ``study.samples``), writing the new
        inputs (idempotent: it completes a growth that was cut off).

        The marker ``extending_to`` (the N asked for) is set first; the arrays are resized (``status`` last) and the
        new samples' design written; one attribute put then records the new size and clears the marker.
        """
        self._writable()
        attrs = self.attrs
        n_old, n_new = int(attrs.get("n_samples", self.n_samples)), len(design)
        target = int(study.samples or 0)
        if int(attrs.get("extending_to") or 0) != target:
            self.put_attrs({"extending_to": target})
        self._forget()
        g = self._group()
        size = self.chunk_size
        with _quiet_dtypes():
            per_sample = [(name, arr) for name, arr in g.arrays() if arr.ndim and _dims(arr)[:1] == ("sample",)]
            for _name, arr in sorted(per_sample, key=lambda item: item[0] == "status"):
                if arr.shape[0] != n_new:
                    arr.resize((n_new,) + arr.shape[1:])
                    checkpoints.reached("extend_step", self.path)
            n_chunks = -(-n_new // size)
            self._forget()  # the handles opened before the resize know the old shapes
            for name in ("chunk_hash", "chunk"):
                arr = self._array(name)
                if arr.shape[0] != n_chunks:
                    arr.resize((n_chunks,) + arr.shape[1:])
                    checkpoints.reached("extend_step", self.path)
        self._forget()
        self._array("chunk")[:] = np.arange(n_chunks)
        self._array("sample")[:] = np.arange(n_new)
        new = slice(n_old, n_new) if n_old < n_new else slice(0, 0)
        for name, values in design.values.items():
            self._array(name)[new] = values[new]
        self._array("design_unit")[new] = design.unit[new]
        self._array("design_block")[new] = design.block[new]
        self._array("design_role")[new] = _encode_text(design.role[new])
        # the chunk that held the old last samples also holds new ones: give those their pending values explicitly
        edge = slice(n_old, min(n_new, -(-n_old // size) * size))
        if edge.stop > edge.start:
            fills = {"status": 0, "error": b"", "worker": b"", "wall_time": np.nan}
            for name in self.output_names():
                fills[name] = np.nan
            for name, fill in fills.items():
                arr = self._array(name)
                arr[edge] = np.full((edge.stop - edge.start,) + arr.shape[1:], fill,
                                    dtype=object if isinstance(fill, bytes) else arr.dtype)
        checkpoints.reached("extend_step", self.path)
        history = list(_list(attrs.get("extensions")))
        if not history or history[-1].get("to") != n_new:
            history.append({"from": n_old, "to": n_new, "at": now()})
        self.put_attrs({"n_samples": n_new, "samples": target, "extensions": history, "n_evaluations": n_new,
                        "extending_to": 0})
        self._forget()


def _dims(arr: zarr.Array) -> tuple[str, ...]:
    meta = arr.metadata
    names = getattr(meta, "dimension_names", None)
    return tuple(names or ())


def study_attributes(study: Study, model: Model, n: int) -> dict[str, Any]:
    """The global attributes that follow from the study alone (``verify`` compares them with the stored ones)."""
    about = model.provenance()
    return {
        "title": f"gearuq study {study.name!r}",
        "Conventions": "CF-1.11",
        "gearuq_format": FORMAT_VERSION,
        "study_name": study.name,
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
    }


def _provenance(study: Study, model: Model, n: int, command: str) -> dict[str, Any]:
    return {
        **study_attributes(study, model, n),
        "gearuq_version": _gearuq_version(),
        "study_toml": study.text,
        "study_sha256": study.sha256,
        "study_path": str(study.path) if study.path else "",
        "versions": versions(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "created": now(),
        "history": f"{now()} created by: {command}" if command else f"{now()} created",
        "runs": [],
    }
