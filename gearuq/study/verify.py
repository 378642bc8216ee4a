"""``gearuq verify``: recompute an archive's per-chunk hashes and its indices, report every mismatch.

The archive is opened read-only. A chunk's hashes were written with the chunk
(before its status, the commit); the indices are recomputed from the stored
outputs with the same seeded bootstrap, so they must agree exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .archive import Archive, chunk_digest
from .sensitivity import ANALYSIS_VARIABLES, analyse, archive_study
from .status import Status

__all__ = ["Mismatch", "verify_archive", "VerifyReport"]


@dataclass(frozen=True)
class Mismatch:
    variable: str
    where: str
    detail: str

    def __str__(self) -> str:
        return f"{self.variable} {self.where}: {self.detail}"


@dataclass
class VerifyReport:
    chunks_checked: int
    chunks_pending: int
    indices_checked: int
    mismatches: list[Mismatch]

    @property
    def ok(self) -> bool:
        return not self.mismatches


def verify_archive(path: str | Path) -> VerifyReport:
    """Check every committed chunk's hashes and every stored index of the archive at ``path``."""
    arch = Archive.open(path)
    attrs = arch.attrs
    mismatches: list[Mismatch] = []
    n = arch.n_samples
    size = arch.chunk_size
    hashed = [str(x) for x in arch.read("hashed")]
    table = arch.read("chunk_hash")
    status = arch.read("status")
    names = arch.names()
    for name in names:
        dims, shape = arch.dims(name), arch.shape(name)
        if dims and dims[0] == "sample" and shape[0] != n:
            mismatches.append(Mismatch(name, "(metadata)", f"has {shape[0]} samples, the archive {n}"))
    checked = pending = 0
    for c in range(table.shape[0]):
        sl = slice(c * size, min((c + 1) * size, n))
        row = [str(x) for x in table[c]]
        if not any(row):
            pending += 1
            if np.any(status[sl] != Status.PENDING):
                mismatches.append(Mismatch("status", f"chunk {c}", "statuses written without the chunk's hashes"))
            continue
        checked += 1
        for name, digest in zip(hashed, row, strict=True):
            if chunk_digest(arch.read(name, sl)) != digest:
                mismatches.append(Mismatch(name, f"chunk {c} (samples {sl.start}-{sl.stop - 1})",
                                           "values do not match the hash written with the chunk"))
    indices = 0
    analysed = [v for v in ANALYSIS_VARIABLES if v in names]
    if analysed:
        study = archive_study(attrs)  # the study at its current N, with the analysis settings stored
        outputs = {name: arch.read(name) for name in study.outputs}
        inputs = {name: arch.read(name) for name in arch.input_names()}
        fresh = analyse(study, unit=arch.read("design_unit"), block=arch.read("design_block"), status=status,
                        outputs=outputs, inputs=inputs).dataset
        ds = arch.dataset()
        for name in analysed:
            stored = np.asarray(ds[name].values)
            if name not in fresh:
                mismatches.append(Mismatch(name, "", "stored, but the analysis of the stored outputs has none"))
                continue
            new = np.asarray(fresh[name].values)
            indices += stored.size
            if stored.shape != new.shape:
                mismatches.append(Mismatch(name, "", f"shape {stored.shape}, recomputed {new.shape}"))
                continue
            same = (stored == new) | (np.isnan(stored) & np.isnan(new)) | np.isclose(stored, new, rtol=1e-12,
                                                                                     atol=0.0)
            for flat in np.nonzero(~same.ravel())[0][:5]:
                pos = np.unravel_index(flat, stored.shape)
                label = ", ".join(f"{d}={ds[name][d].values[i]}" for d, i in zip(ds[name].dims, pos, strict=True))
                mismatches.append(Mismatch(name, f"[{label}]", f"stored {float(stored[pos]):.17g}, recomputed "
                                                               f"{float(new[pos]):.17g}"))
    return VerifyReport(checked, pending, indices, mismatches)
