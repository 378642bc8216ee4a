"""The fault-injection harness of the reliability tests: archives to compare, faults to count.

Every fault test runs a study (a toy model of ``tests/study/models.py``, so that a run takes a second), breaks the
run or the archive (a kill or Ctrl-C at a named checkpoint or a write step, a random kill, a full disk, a
tampered file), lets gearuq recover (``run --resume``), and compares the result with the archive of the same run
done without a fault. Each attempt is counted in :class:`Figures`:

* ``identical``: after recovery, the archive is the uninterrupted one (every file byte for byte, the global
  attributes but the run records);
* ``lost``: samples that were committed (ok) before the fault and are not after recovery;
* ``silent_wrong``: ``verify`` passes (or a command exits 0) while the archive differs from the uninterrupted
  one, or holds values that are not the model's.

``GEARUQ_FAULTS=exhaustive`` makes the sweeps exhaustive (every write step, every size, every corruption with
every command); ``GEARUQ_FAULTS_REPORT=FILE`` appends each test's figures to FILE as JSON lines.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

EXHAUSTIVE = os.environ.get("GEARUQ_FAULTS", "") == "exhaustive"
#: Global attributes a run rewrites with its own times and commands: not part of the comparison.
VOLATILE = ("runs", "finished", "versions_last_run", "history", "created", "run_in_progress")


@dataclass
class Figures:
    """What a fault test did and found."""

    test: str
    attempts: int = 0
    identical: int = 0
    lost: int = 0
    silent_wrong: int = 0
    faults_landed: int = 0
    details: dict[str, int] = field(default_factory=dict)

    def count(self, key: str, n: int = 1) -> None:
        self.details[key] = self.details.get(key, 0) + n

    def report(self) -> str:
        line = (f"{self.test}: attempts {self.attempts}, faults landed {self.faults_landed}, identical "
                f"{self.identical}, lost {self.lost}, silent-wrong {self.silent_wrong}"
                + (f"; {self.details}" if self.details else ""))
        target = os.environ.get("GEARUQ_FAULTS_REPORT")
        if target:
            with open(target, "a") as f:
                f.write(json.dumps(asdict(self)) + "\n")
        return line


def root_attrs(archive: Path) -> dict[str, object]:
    return json.loads((archive / "zarr.json").read_text())["attributes"]


def snapshot(archive: Path) -> dict[str, str]:
    """Every file of the archive by its path -> sha256; the root metadata with the run records left out."""
    out = {}
    for f in sorted(p for p in archive.rglob("*") if p.is_file()):
        rel = str(f.relative_to(archive))
        if rel == "zarr.json":
            try:
                doc = json.loads(f.read_text())
                assert isinstance(doc.get("attributes"), dict)
            except (ValueError, AssertionError):  # damaged: compared as bytes
                out[rel] = hashlib.sha256(f.read_bytes()).hexdigest()
                continue
            doc["attributes"] = {k: v for k, v in doc["attributes"].items() if k not in VOLATILE}
            if isinstance(doc["attributes"].get("extensions"), list):  # when each extension was made
                doc["attributes"]["extensions"] = [{k: v for k, v in e.items() if k != "at"}
                                                   for e in doc["attributes"]["extensions"]]
            if isinstance(doc["attributes"].get("convergence_rounds"), list):  # when each round ended, its seconds
                timed = ("at", "run_seconds")
                doc["attributes"]["convergence_rounds"] = [{k: v for k, v in r.items() if k not in timed}
                                                           for r in doc["attributes"]["convergence_rounds"]]
            if isinstance(doc["attributes"].get("convergence_stop"), dict):  # when the rounds stopped
                doc["attributes"]["convergence_stop"] = {k: v for k, v in doc["attributes"]["convergence_stop"].items()
                                                         if k != "at"}
            out[rel] = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
        else:
            out[rel] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def differences(a: dict[str, str], b: dict[str, str]) -> list[str]:
    """The files in which two snapshots differ (missing on either side included)."""
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def ok_samples(archive: Path) -> set[int]:
    """Indices of the samples whose status is ok (nothing when the archive cannot be opened)."""
    from gearuq.study.archive import Archive
    from gearuq.study.status import Status

    try:
        status = Archive.open(archive).read("status")
    except Exception:  # noqa: BLE001 - a broken archive commits nothing
        return set()
    return {int(i) for i in (status == Status.OK).nonzero()[0]}


def copy_archive(src: Path, dst: Path) -> Path:
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(src, dst)
    return dst


def spread(items: list[int], n: int) -> list[int]:
    """About ``n`` items spread over ``items``, first and last included (the middle one when ``n`` is 1)."""
    if len(items) <= n:
        return list(items)
    if n == 1:
        return [items[len(items) // 2]]
    step = (len(items) - 1) / (n - 1)
    return sorted({items[round(i * step)] for i in range(n)})
