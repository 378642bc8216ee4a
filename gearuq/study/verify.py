"""``gearuq verify``: check everything an archive holds against its hashes and against the study it stores.

The archive is opened read-only, at the zarr level (no xarray until the structure has passed), and every check
runs on its own: whatever is damaged becomes a :class:`Mismatch` saying what and where, never an exception. Only
a folder that is not an archive at all raises :class:`~gearuq.study.errors.ArchiveError` (exit status 2).

The checks: the root metadata and the global attributes; every variable of the layout present, readable chunk by
chunk, with its dimensions, type and length; the design (inputs, unit-cube coordinates, blocks, roles) equal to
the design the stored study file generates; every chunk's hashes (they cover the samples whose status is ok or
invalid; failed and pending samples are evaluated again and are not evidence); the status codes; no non-finite
output in an ok sample; every provenance attribute and variable attribute the stored study implies; and the
analysis recomputed from the stored outputs with the same seeded bootstrap (it must agree exactly).

A crash-consistent archive raises no alarm: a chunk cut off between its hash write and its status write, an
extension cut off midway, an analysis commit cut off, or a run cut off (its analysis and counts then predate
it) are reported as notes that say what the next ``run --resume`` completes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .archive import (
    ANALYSIS_STATE,
    CORE_COORDS,
    DESIGN_VARIABLES,
    RECORDS,
    STAGING,
    STATE_KEY,
    TEXT_VARIABLES,
    TRASH,
    Archive,
    _read_root,
    chunk_digest,
    final_samples,
    study_attributes,
)
from .chunkfiles import read_direct
from .errors import ArchiveCorrupt, ArchiveError, StudyError
from .status import FLAG_MEANINGS, FLAG_VALUES, Status, status_counts

if TYPE_CHECKING:
    import zarr

    from .schema import Study

__all__ = ["Mismatch", "verify_archive", "verify_kept", "VerifyReport", "damage", "iter_lines"]


@dataclass(frozen=True)
class Mismatch:
    variable: str
    where: str
    detail: str

    def __str__(self) -> str:
        return " ".join(p for p in (self.variable, self.where) if p) + f": {self.detail}"


@dataclass
class VerifyReport:
    chunks_checked: int
    chunks_pending: int
    indices_checked: int
    mismatches: list[Mismatch]
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.mismatches


def _why(err: BaseException) -> str:
    text = str(err).splitlines()[0] if str(err) else ""
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def _samples(sl: slice) -> str:
    return f"(samples {sl.start}-{sl.stop - 1})"


@dataclass
class _Checker:
    """The checks of one archive; collects mismatches and notes."""

    path: Path
    attrs: dict[str, Any]
    mismatches: list[Mismatch] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    arrays: dict[str, zarr.Array] = field(default_factory=dict)
    values: dict[str, NDArray[Any]] = field(default_factory=dict)  # whole arrays that could be read
    study: Study | None = None
    checked: int = 0
    pending: int = 0
    indices: int = 0

    def bad(self, variable: str, where: str, detail: str) -> None:
        self.mismatches.append(Mismatch(variable, where, detail))

    def guarded(self, what: str, check: Callable[[], None]) -> None:
        """Run one check; an exception becomes a mismatch (a damaged archive can raise anything)."""
        try:
            check()
        except Exception as err:  # noqa: BLE001 - the point of verify: report, never crash
            self.bad(what, "", f"cannot be checked: {_why(err)}")

    # -- structure ---------------------------------------------------------------------------------------------
    def open_arrays(self) -> None:
        import zarr

        store = zarr.storage.LocalStore(self.path, read_only=True)
        for entry in sorted(self.path.iterdir()):
            if not entry.is_dir():
                if entry.name != "zarr.json":
                    self.notes.append(f"{entry.name}: a file inside the archive that zarr does not use (left by an "
                                      "interrupted write?); the next run removes zarr's temporary files")
                continue
            if entry.name in (STAGING, TRASH):
                self.notes.append(f"{entry.name}: left by an analysis commit that was cut off; the next run removes "
                                  "it")
                continue
            if not (entry / "zarr.json").is_file():
                self.bad(entry.name, "", "a folder without zarr.json (metadata missing)")
                continue
            try:
                node = zarr.open(store=store, path=entry.name, mode="r", zarr_format=3)
            except Exception as err:  # noqa: BLE001
                self.bad(entry.name, "(metadata)", f"unreadable: {_why(err)}")
                continue
            if not isinstance(node, zarr.Array):
                self.bad(entry.name, "", "a group, not an array")
                continue
            self.arrays[entry.name] = node

    def dims(self, name: str) -> tuple[str, ...]:
        return tuple(getattr(self.arrays[name].metadata, "dimension_names", None) or ())

    def study_from_attrs(self) -> None:
        from .schema import parse_study

        text = self.attrs.get("study_toml")
        if not isinstance(text, str):
            self.bad("attribute study_toml", "", "missing or not text: nothing to check the archive against")
            return
        try:
            study = parse_study(text)
        except StudyError as err:
            self.bad("attribute study_toml", "", f"does not validate: {str(err).splitlines()[-1].strip()}")
            return
        if self.attrs.get("study_sha256") != study.sha256:
            self.bad("attribute study_sha256", "", f"stored {self.attrs.get('study_sha256')!r}, the stored study "
                                                   f"file hashes to {study.sha256!r}")
        samples = study.samples
        extensions = self.attrs.get("extensions", [])
        if study.design == "sobol" and isinstance(extensions, list) and samples:
            samples *= 2 ** len(extensions)
        self.study = study.with_samples(samples) if samples is not None and samples != study.samples else study
        if study.design == "sobol" and self.attrs.get("samples") != self.study.samples:
            self.bad("attribute samples", "", f"stored {self.attrs.get('samples')!r}; the study file with "
                                              f"{len(extensions) if isinstance(extensions, list) else '?'} "
                                              f"extension(s) gives {self.study.samples}")

    def n(self) -> int:
        n = self.attrs.get("n_samples")
        if isinstance(n, int) and not isinstance(n, bool) and n >= 0:
            return n
        return int(self.arrays["status"].shape[0]) if "status" in self.arrays else 0

    def structure(self) -> None:
        n = self.n()
        growing = int(self.attrs.get("extending_to") or 0)
        if growing:
            self.notes.append(f"an extension to N = {growing} was cut off; `run --resume` completes it (the samples "
                              f"beyond the first {n} are not checked)")
        inputs = [i.name for i in self.study.inputs] if self.study else _names(self.attrs, "inputs")
        outputs = _names(self.attrs, "outputs")
        if self.study is not None:
            from .models import model_for

            outputs = list(model_for(self.study).outputs())
        required = list(CORE_COORDS + DESIGN_VARIABLES + RECORDS) + ["chunk_hash"] + inputs + outputs
        for name in required:
            if name not in self.arrays:
                self.bad(name, "", "missing (the layout has it)")
        size = self.chunk_size()
        for name, arr in self.arrays.items():
            dims = self.dims(name)
            if len(dims) != arr.ndim:
                self.bad(name, "(metadata)", f"{arr.ndim} dimensions but {len(dims)} dimension names")
                continue
            if dims[:1] == ("sample",):
                if arr.shape[0] != n and not (growing and arr.shape[0] > n):
                    self.bad(name, "(metadata)", f"has {arr.shape[0]} samples, the archive {n}")
                if arr.chunks[0] != size:
                    self.bad(name, "(metadata)", f"chunks of {arr.chunks[0]} samples, the archive's are {size}")
        kinds = {"status": "i", "design_block": "i", "wall_time": "f", "design_unit": "f"}
        kinds.update({name: "f" for name in inputs + outputs})
        kinds.update({name: "O" for name in TEXT_VARIABLES})
        for name, kind in kinds.items():
            if name in self.arrays:
                got = np.dtype(self.arrays[name].dtype).kind if hasattr(self.arrays[name].dtype, "kind") else "?"
                if got != kind and not (kind == "O" and got in "OT"):
                    self.bad(name, "(metadata)", f"data type {self.arrays[name].dtype}, the layout has kind {kind!r}")
        if "status" in self.arrays and self.arrays["status"].dtype != np.int8:
            self.bad("status", "(metadata)", f"data type {self.arrays['status'].dtype}, the layout has int8")
        if "chunk_hash" in self.arrays and self.dims("chunk_hash") != ("chunk", "hashed"):
            self.bad("chunk_hash", "(metadata)",
                     f"dimensions {self.dims('chunk_hash')}, the layout has (chunk, hashed)")

    def chunk_size(self) -> int:
        arr = self.arrays.get("status")
        return int(arr.chunks[0]) if arr is not None and arr.chunks and arr.chunks[0] > 0 else 1

    def read_all(self) -> None:
        """Read every array, per-sample ones chunk by chunk (so a damaged chunk is named)."""
        n, size = self.n(), self.chunk_size()
        for name, arr in self.arrays.items():
            if self.dims(name)[:1] == ("sample",) and arr.shape[0] >= n:
                unreadable: dict[int, str] = {}
                whole = read_direct(arr, errors=unreadable)
                if whole is not None:  # the numeric variables: straight from their chunk files
                    own = int(arr.chunks[0])  # the variable's own chunks (a mismatch is flagged by the metadata check)
                    for c, why in sorted(unreadable.items()):
                        if c * own < n:
                            self.bad(name, f"chunk {c} {_samples(slice(c * own, min((c + 1) * own, n)))}",
                                     f"unreadable: {why.splitlines()[0]}")
                    if not any(c * own < n for c in unreadable):
                        self.values[name] = whole[:n]
                    continue
                parts, broken = [], False
                for c in range(-(-n // size)):
                    sl = slice(c * size, min((c + 1) * size, n))
                    try:
                        parts.append(np.asarray(arr[sl]))
                    except Exception as err:  # noqa: BLE001
                        self.bad(name, f"chunk {c} {_samples(sl)}", f"unreadable: {_why(err)}")
                        broken = True
                if not broken:
                    self.values[name] = _text(np.concatenate(parts) if parts else np.asarray(arr[:0]))
            else:
                try:
                    self.values[name] = _text(np.asarray(arr[...]))
                except Exception as err:  # noqa: BLE001
                    self.bad(name, "", f"unreadable: {_why(err)}")

    # -- contents ----------------------------------------------------------------------------------------------
    def design(self) -> None:
        if self.study is None:
            return
        from .sampling import build_design

        design = build_design(self.study)
        n = min(self.n(), len(design))
        expected: dict[str, NDArray[Any]] = {**design.values, "design_unit": design.unit, "design_block": design.block,
                                             "design_role": design.role}
        for name, want in expected.items():
            got = self.values.get(name)
            if got is None:
                continue
            if got.shape[1:] != np.asarray(want).shape[1:] or got.shape[0] < n:
                self.bad(name, "(metadata)", f"shape {got.shape}, the design has {np.asarray(want).shape}")
                continue
            a, b = got[:n], np.asarray(want)[:n]
            same = (a == b) if a.dtype.kind in "OUT" else ((a == b) | (np.isnan(a) & np.isnan(b)))
            rows = np.flatnonzero(~np.asarray(same).reshape(n, -1).all(axis=1))
            if rows.size:
                i = int(rows[0])
                self.bad(name, f"sample {i}" + (f" (and {rows.size - 1} more)" if rows.size > 1 else ""),
                         f"stored {_show(a[i])}, the stored study's design gives {_show(b[i])}")
        if "input" in self.values and [str(x) for x in self.values["input"]] != [i.name for i in self.study.varying]:
            self.bad("input", "", f"stored {list(map(str, self.values['input']))}, the study's varying inputs are "
                                  f"{[i.name for i in self.study.varying]}")

    def statuses(self) -> None:
        status = self.values.get("status")
        if status is None:
            return
        bad = np.flatnonzero(~np.isin(status, FLAG_VALUES))
        if bad.size:
            self.bad("status", f"sample {int(bad[0])}" + (f" (and {bad.size - 1} more)" if bad.size > 1 else ""),
                     f"code {int(status[bad[0]])} is not a status ({FLAG_MEANINGS}: {FLAG_VALUES})")
        ok = status == Status.OK
        for name in _names(self.attrs, "outputs"):
            values = self.values.get(name)
            if values is None or values.dtype.kind != "f" or values.shape[0] != status.shape[0]:
                continue
            wrong = np.flatnonzero(ok & ~np.isfinite(values.reshape(values.shape[0], -1)).all(axis=1))
            if wrong.size:
                self.bad(name, f"sample {int(wrong[0])}" + (f" (and {wrong.size - 1} more)" if wrong.size > 1 else ""),
                         "a non-finite value in a sample whose status is ok")

    def hashes(self) -> None:
        table, status = self.values.get("chunk_hash"), self.values.get("status")
        hashed = [str(x) for x in self.values.get("hashed", [])]
        if table is None or status is None or not hashed:
            return
        n, size = min(self.n(), status.shape[0]), self.chunk_size()
        n_chunks = -(-n // size)
        if table.ndim != 2 or table.shape[1] != len(hashed) or table.shape[0] < n_chunks:
            self.bad("chunk_hash", "(metadata)", f"shape {table.shape}, the archive has {n_chunks} chunks of "
                                                 f"{len(hashed)} hashed variables")
            return
        outputs = [o for o in _names(self.attrs, "outputs") if o in self.values]
        for c in range(n_chunks):
            sl = slice(c * size, min((c + 1) * size, n))
            row = [str(x) for x in table[c]]
            st = status[sl]
            if not any(row):
                self.pending += 1
                if np.any(st != Status.PENDING):
                    self.bad("status", f"chunk {c} {_samples(sl)}", "statuses written without the chunk's hashes")
                continue
            if any(len(d) != 64 or any(ch not in "0123456789abcdef" for ch in d) for d in row):
                self.bad("chunk_hash", f"chunk {c}", "not a sha256 digest (64 hexadecimal digits)")
                continue
            final = final_samples(st)
            wrong = self.digests(c, sl, row, hashed, final, st)
            if not wrong:
                self.checked += 1
                continue
            cut = self.cut_off_commit(sl, st, outputs)
            if cut is not None and not self.digests(c, sl, row, hashed, *cut):
                self.pending += 1
                self.notes.append(f"chunk {c} {_samples(sl)}: its commit was cut off between its hashes and its "
                                  "statuses; `run --resume` evaluates those samples again")
                continue
            self.checked += 1
            for name in wrong:
                self.bad(name, f"chunk {c} {_samples(sl)}", "values do not match the hash written with the chunk")

    def digests(self, c: int, sl: slice, row: list[str], hashed: list[str], final: NDArray[np.bool_],
                status: NDArray[Any]) -> list[str]:
        """The hashed variables of chunk ``c`` whose digest over ``final`` differs from ``row``."""
        wrong = []
        for name, digest in zip(hashed, row, strict=True):
            if name == "status":
                values: NDArray[Any] | None = status
            else:
                values = self.values.get(name)
                values = None if values is None else values[sl]
            if values is None:
                continue  # missing or unreadable: already a mismatch
            if chunk_digest(values, final) != digest:
                wrong.append(name)
        return wrong

    def cut_off_commit(self, sl: slice, status: NDArray[Any], outputs: list[str]
                       ) -> tuple[NDArray[np.bool_], NDArray[Any]] | None:
        """The final samples and statuses a chunk would have if its commit had been cut off after its hash write:
        the samples not final by their stored status whose outputs are all finite (just evaluated) become ok
        (error '') or invalid (an error text), as the evaluation decides."""
        if not outputs:
            return None
        finite = np.ones(sl.stop - sl.start, dtype=bool)
        for name in outputs:
            v = self.values[name][sl]
            finite &= np.isfinite(v.reshape(v.shape[0], -1)).all(axis=1)
        error = self.values.get("error")
        if error is None:
            return None
        error = error[sl]
        new = ~final_samples(status) & finite
        if not new.any():
            return None
        derived = np.array(status, copy=True)
        derived[new] = np.where(np.array([str(e) == "" for e in error])[new], Status.OK, Status.INVALID)
        return final_samples(derived), derived

    # -- provenance --------------------------------------------------------------------------------------------
    def run_cut_off(self) -> bool:
        return bool(self.attrs.get("run_in_progress"))

    def provenance(self) -> None:
        if self.study is None:
            return
        from .models import model_for

        model = model_for(self.study)
        expected = study_attributes(self.study, model, self.n())
        for key, want in expected.items():
            if key not in self.attrs:
                self.bad(f"attribute {key}", "", f"missing; the stored study implies {_show(want)}")
            elif not _equal(self.attrs[key], want):
                self.bad(f"attribute {key}", "", f"stored {_show(self.attrs[key])}, the stored study implies "
                                                 f"{_show(want)}")
        if "status" in self.values and "status" in self.arrays and self.values["status"].shape[0] != self.n():
            self.bad("attribute n_samples", "", f"{self.n()}, but status has {self.values['status'].shape[0]}")
        counts = self.attrs.get("status_counts")
        if counts is not None and not self.run_cut_off() and "status" in self.values:
            actual = status_counts(self.values["status"])
            if not _equal(counts, actual):
                self.bad("attribute status_counts", "", f"stored {_show(counts)}, the statuses count {actual}")
        described = model.parameters(tuple(i.name for i in self.study.inputs))
        for spec in self.study.inputs:
            want = {"units": described[spec.name].units, "long_name": described[spec.name].long_name,
                    "distribution": spec.distribution_text, "group": spec.group or "",
                    "dependence": spec.dependence}
            self.variable_attrs(spec.name, want)
        for name, out in model.outputs().items():
            self.variable_attrs(name, {"units": out.units, "long_name": out.long_name})
        self.variable_attrs("status", {"flag_values": FLAG_VALUES, "flag_meanings": FLAG_MEANINGS})
        for name in TEXT_VARIABLES:
            self.variable_attrs(name, {"_Encoding": "utf-8"})
        if self.run_cut_off():
            started = self.attrs["run_in_progress"]
            when = started.get("start", "?") if isinstance(started, dict) else started
            self.notes.append(f"a run that started {when} was cut off: the analysis and status_counts may predate "
                              "it; `run --resume` completes it")

    def variable_attrs(self, name: str, want: dict[str, Any]) -> None:
        if name not in self.arrays:
            return
        have = self.arrays[name].attrs.asdict()
        for key, value in want.items():
            if not _equal(have.get(key), value):
                self.bad(name, f"(attribute {key})", f"stored {_show(have.get(key))}, the stored study implies "
                                                     f"{_show(value)}")

    # -- analysis ----------------------------------------------------------------------------------------------
    def analysis(self) -> None:
        if self.study is None:
            return
        from .sensitivity import analyse, with_stored_settings

        state = self.attrs.get(ANALYSIS_STATE, "complete")
        if state == "writing":
            self.notes.append("the analysis commit was cut off: `run --resume` writes the analysis again (the "
                              "stored indices are not checked)")
            return
        if self.run_cut_off():
            return
        needed = ("design_unit", "design_block", "status")
        if any(name not in self.values for name in needed):
            return
        outputs = {name: self.values[name] for name in self.study.outputs if name in self.values}
        inputs = {name: self.values[name] for name in _names(self.attrs, "inputs") if name in self.values}
        result = analyse(with_stored_settings(self.study, self.attrs), unit=self.values["design_unit"],
                         block=self.values["design_block"], status=self.values["status"], outputs=outputs,
                         inputs=inputs)
        fresh = result.dataset
        layout = self.layout()
        stored_vars = [name for name in self.arrays if name not in layout and name not in fresh.coords]
        notes = "\n".join(result.notes)
        if self.attrs.get("analysis_notes", "") != notes:
            self.bad("attribute analysis_notes", "", f"stored {_show(self.attrs.get('analysis_notes'))}, the "
                                                     f"analysis of the stored outputs notes {_show(notes)}")
        expected = self.study.design if fresh.data_vars else ""
        if self.attrs.get("analysis", "") != expected:
            self.bad("attribute analysis", "", f"stored {_show(self.attrs.get('analysis'))}, the analysis of the "
                                               f"stored outputs is {expected!r}")
        listed = self.attrs.get("analysis_variables")
        if isinstance(listed, list) and sorted(map(str, listed)) != sorted(n for n in self.arrays if n not in layout):
            self.bad("attribute analysis_variables", "", f"lists {_show(listed)}, the archive's analysis holds "
                                                         f"{sorted(n for n in self.arrays if n not in layout)}")
        for name in fresh.data_vars:
            if str(name) not in self.arrays:
                self.bad(str(name), "", "missing: the analysis of the stored outputs has it")
        for name in fresh.coords:
            name = str(name)
            if name in self.values and name not in layout:
                mine, theirs = self.values[name], np.asarray(fresh[name].values)
                if mine.shape != theirs.shape or [str(x) for x in mine.ravel()] != [str(x) for x in theirs.ravel()]:
                    self.bad(name, "", f"stored {_show(list(mine.ravel()))}, recomputed "
                                       f"{_show(list(theirs.ravel()))}")
        for name in stored_vars:
            if name not in fresh:
                self.bad(name, "", "stored, but the analysis of the stored outputs has none")
                continue
            if name not in self.values:
                continue
            stored = self.values[name]
            new = np.asarray(fresh[name].values)
            self.indices += stored.size
            if stored.shape != new.shape:
                self.bad(name, "", f"shape {stored.shape}, recomputed {new.shape}")
                continue
            if stored.dtype.kind not in "fiu" or new.dtype.kind not in "fiu":
                continue
            s, r = stored.astype(float), new.astype(float)
            same = (s == r) | (np.isnan(s) & np.isnan(r)) | np.isclose(s, r, rtol=1e-12, atol=0.0)
            dims = [str(d) for d in fresh[name].dims]
            for flat in np.flatnonzero(~same.ravel())[:5]:
                pos = np.unravel_index(flat, s.shape)
                label = ", ".join(f"{d}={self.label(d, i, fresh)}" for d, i in zip(dims, pos, strict=True))
                self.bad(name, f"[{label}]", f"stored {float(s[pos]):.17g}, recomputed {float(r[pos]):.17g}")

    def label(self, dim: str, i: Any, fresh: Any) -> str:
        if dim in fresh.coords:
            return str(fresh[dim].values[i])
        return str(int(i))

    def layout(self) -> set[str]:
        names = set(CORE_COORDS + DESIGN_VARIABLES + RECORDS) | {"chunk_hash"}
        names |= set(_names(self.attrs, "inputs")) | set(_names(self.attrs, "outputs"))
        for name in list(names):
            if name in self.arrays:
                names |= set(self.dims(name))
        return names

    def run(self, *, full: bool) -> None:
        from .archive import FORMAT_VERSION

        if self.attrs.get("gearuq_format") != FORMAT_VERSION:
            self.bad("attribute gearuq_format", "", f"archive format {self.attrs.get('gearuq_format')!r}; this gearuq "
                                                    f"reads and checks format {FORMAT_VERSION} (run the study again "
                                                    "with --force)")
            return
        self.guarded("(variables)", self.open_arrays)
        self.guarded("attribute study_toml", self.study_from_attrs)
        self.guarded("(layout)", self.structure)
        self.guarded("(values)", self.read_all)
        self.guarded("status", self.statuses)
        self.guarded("chunk_hash", self.hashes)
        self.guarded("(design)", self.design)
        if full:
            self.guarded("(provenance)", self.provenance)
            self.guarded("(analysis)", self.analysis)


def _text(values: NDArray[Any]) -> NDArray[Any]:
    if values.dtype.kind in "OST":
        return np.array([x.decode("utf-8", errors="replace") if isinstance(x, bytes) else str(x)
                         for x in values.ravel()], dtype=object).reshape(values.shape)
    return values


def _names(attrs: dict[str, Any], key: str) -> list[str]:
    value = attrs.get(key)
    return [str(x) for x in value] if isinstance(value, list) else []


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str))


def _show(v: Any) -> str:
    text = repr(v.item() if isinstance(v, np.generic) else v)
    return text if len(text) <= 80 else text[:77] + "..."


def _checker(path: Path) -> _Checker | VerifyReport:
    if not (path / "zarr.json").is_file():
        raise ArchiveError(f"{path} is not a gearuq archive (no zarr.json)")
    try:
        attrs = _read_root(path)
    except ArchiveCorrupt as err:
        return VerifyReport(0, 0, 0, [Mismatch("zarr.json", "(root metadata)", str(err).split(": ", 1)[-1])])
    if attrs.get(STATE_KEY) is None:
        raise ArchiveError(f"{path} is not a gearuq archive (no {STATE_KEY} attribute)")
    return _Checker(path, attrs)


def verify_archive(path: str | Path) -> VerifyReport:
    """Every check of the module docstring on the archive at ``path``; never raises for a damaged archive
    (:class:`ArchiveError` only when ``path`` is not an archive)."""
    checker = _checker(Path(path))
    if isinstance(checker, VerifyReport):
        return checker
    checker.run(full=True)
    return VerifyReport(checker.checked, checker.pending, checker.indices, checker.mismatches, checker.notes)


def verify_kept(arch: Archive) -> list[Mismatch]:
    """What ``run --resume`` and ``--extend`` check before they use an archive: its structure, every chunk's hashes,
    the design, the status codes, and, when the last run completed, the stored analysis against the analysis of the
    stored outputs by the stored study (so that a value edited together with its hash is not analysed again as if
    it were sound). Not the provenance: the run records its own."""
    checker = _checker(arch.path)
    if isinstance(checker, VerifyReport):
        return checker.mismatches
    checker.run(full=False)
    if not checker.mismatches:
        checker.guarded("(analysis)", checker.analysis)
    return checker.mismatches


def damage(path: str | Path, err: BaseException) -> ArchiveCorrupt | None:
    """Why reading the archive at ``path`` raised ``err``, when the archive is damaged (its first mismatches, as an
    :class:`ArchiveCorrupt` to raise); None when verify finds nothing wrong (``err`` is then a real error)."""
    try:
        report = verify_archive(path)
    except ArchiveError as not_an_archive:
        return ArchiveCorrupt(str(not_an_archive))
    except Exception:  # noqa: BLE001 - verify itself failed: report the original error
        return None
    if report.ok:
        return None
    shown = "; ".join(str(m) for m in report.mismatches[:3])
    more = f" ({len(report.mismatches)} mismatches in all: `python -m gearuq verify {path}`)" \
        if len(report.mismatches) > 3 else ""
    return ArchiveCorrupt(f"{path} is damaged ({type(err).__name__} while reading it): {shown}{more}")


def iter_lines(report: VerifyReport) -> Iterator[str]:
    """The lines ``verify`` prints on stderr: one per mismatch, then the notes."""
    for m in report.mismatches:
        yield f"MISMATCH {m}"
    for note in report.notes:
        yield f"note: {note}"
