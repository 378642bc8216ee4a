"""A family of corruptions of one archive (bit flips in chunks and headers, truncated or missing metadata, deleted
or added variables, edited shapes and types, NaN in an ok sample, edited values, provenance edits), each against
the commands that read an archive: verify says what and where (exit 4; exit 2 when the folder is no longer an
archive), and show, export and --resume never crash, never write outside their destination, and never launder
the corruption (a --resume that exits 0 leaves either the uninterrupted archive or one verify still refuses).

``GEARUQ_FAULTS=exhaustive`` adds ``report`` to every case (slow: it draws every figure).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import zarr

from gearuq.cli import main
from gearuq.study.archive import chunk_digest, final_samples
from gearuq.study.run import execute_study

from .._harness import EXHAUSTIVE, Figures, copy_archive, differences, snapshot
from .conftest import user_study_text

MEASURED = ("worker", "wall_time")


def _flip(path: Path, byte: int, bit: int) -> None:
    data = bytearray(path.read_bytes())
    data[byte % len(data)] ^= 1 << bit
    path.write_bytes(bytes(data))


def _truncate(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def _edit_meta(archive: Path, name: str, change: Callable[[dict], None]) -> None:
    meta = archive / name / "zarr.json" if name else archive / "zarr.json"
    doc = json.loads(meta.read_text())
    change(doc)
    meta.write_text(json.dumps(doc))


def _attr(key: str, value: object) -> Callable[[Path], None]:
    def edit(archive: Path) -> None:
        _edit_meta(archive, "", lambda d: d["attributes"].__setitem__(key, value))
    return edit


def _values(name: str, edit: Callable[[np.ndarray], None], rehash: bool) -> Callable[[Path], None]:
    """Edit variable ``name`` (a per-sample one) in chunk 1; with ``rehash`` also write the hash it now has, as a
    careful forger would."""
    def change(archive: Path) -> None:
        g = zarr.open_group(archive, mode="r+")
        values = np.array(g[name][...])
        edit(values)
        g[name][...] = values
        if rehash:
            hashed = [str(x) for x in g["hashed"][...]]
            size = g["status"].chunks[0]
            table = g["chunk_hash"]
            for c in range(table.shape[0]):
                sl = slice(c * size, (c + 1) * size)
                keep = final_samples(g["status"][sl])
                row = []
                for var in hashed:
                    v = np.asarray(g[var][sl])
                    if v.dtype.kind == "O":
                        v = np.array([x.decode() if isinstance(x, bytes) else x for x in v], dtype=object)
                    row.append(chunk_digest(v, keep).encode())
                table[c:c + 1] = np.array([row], dtype=object)
    return change


def _set(index: int, value: float) -> Callable[[np.ndarray], None]:
    def edit(values: np.ndarray) -> None:
        values[index] = value
    return edit


def _delete(archive: Path, rel: str) -> None:
    target = archive / rel
    shutil.rmtree(target) if target.is_dir() else target.unlink()


def _add_variable(archive: Path, name: str, dims: tuple[str, ...]) -> None:
    g = zarr.open_group(archive, mode="r+")
    shape = tuple(g[d].shape[0] for d in dims)
    g.create_array(name, shape=shape, dtype="float64", dimension_names=dims)[...] = 1.0


#: (name, corruption, verify's exit status, a text verify's messages must contain)
CASES: list[tuple[str, Callable[[Path], None], int, str]] = [
    ("zstd magic of a y chunk flipped", lambda a: _flip(a / "y/c/1", 0, 0), 4, "y chunk 1"),
    ("zstd frame header of a status chunk flipped", lambda a: _flip(a / "status/c/0", 4, 7), 4, "status chunk 0"),
    ("a y chunk truncated", lambda a: _truncate(a / "y/c/2"), 4, "y chunk 2"),
    ("a bit of a y chunk's payload flipped", lambda a: _flip(a / "y/c/1", -3, 3), 4, "y"),
    ("a status chunk deleted", lambda a: _delete(a, "status/c/3"), 4, "status"),
    ("a y chunk deleted", lambda a: _delete(a, "y/c/0"), 4, "y"),
    ("a worker chunk flipped (not hashed)", lambda a: _flip(a / "worker/c/2", 0, 0), 4, "worker chunk 2"),
    ("a worker chunk truncated", lambda a: _truncate(a / "worker/c/1", 0.3), 4, "worker chunk 1"),
    ("an x1 chunk flipped", lambda a: _flip(a / "x1/c/3", 0, 1), 4, "x1 chunk 3"),
    ("a chunk_hash chunk flipped", lambda a: _flip(a / "chunk_hash/c/1/0", 0, 0), 4, "chunk_hash"),
    ("the root zarr.json truncated", lambda a: _truncate(a / "zarr.json"), 4, "zarr.json"),
    ("the root zarr.json deleted", lambda a: _delete(a, "zarr.json"), 2, "not a gearuq archive"),
    ("y/zarr.json truncated", lambda a: _truncate(a / "y/zarr.json"), 4, "y (metadata)"),
    ("status/zarr.json deleted", lambda a: _delete(a, "status/zarr.json"), 4, "status"),
    ("the status variable deleted", lambda a: _delete(a, "status"), 4, "status"),
    ("the chunk_hash variable deleted", lambda a: _delete(a, "chunk_hash"), 4, "chunk_hash"),
    ("the ST variable deleted", lambda a: _delete(a, "ST"), 4, "ST"),
    ("a per-sample variable added", lambda a: _add_variable(a, "extra", ("sample",)), 4, "extra"),
    ("an analysis-like variable added", lambda a: _add_variable(a, "S9", ("output",)), 4, "S9"),
    ("y's chunk shape edited", lambda a: _edit_meta(a, "y", lambda d: d["chunk_grid"]["configuration"]
                                                    .__setitem__("chunk_shape", [8])), 4, "y"),
    ("y's data type edited", lambda a: _edit_meta(a, "y", lambda d: d.__setitem__("data_type", "float32")), 4, "y"),
    ("y's shape edited", lambda a: _edit_meta(a, "y", lambda d: d.__setitem__("shape", [60])), 4, "y"),
    ("y's dimension names removed", lambda a: _edit_meta(a, "y", lambda d: d.pop("dimension_names")), 4, "y"),
    ("the global attributes replaced by a list", lambda a: _edit_meta(a, "", lambda d: d.__setitem__(
        "attributes", [1, 2])), 4, "zarr.json"),
    ("NaN in an ok sample", _values("y", _set(19, np.nan), False), 4, "y"),
    ("NaN in an ok sample, hash forged", _values("y", _set(19, np.nan), True), 4, "y sample 19"),
    ("a y value edited, hash forged", _values("y", _set(21, 0.5), True), 4, "ST"),
    ("an x1 value edited, hash forged", _values("x1", _set(22, 0.25), True), 4, "x1 sample 22"),
    ("a status code 7, hash forged", _values("status", _set(23, 7), True), 4, "status sample 23"),
    ("an ok sample marked failed, hash forged", _values("status", _set(24, 2), True), 4, "status_counts"),
    ("the ST value of x1 edited", _values("ST", lambda v: v.__setitem__((0, 0), 0.9), False), 4, "ST [output=y"),
    ("attribute seed edited", _attr("seed", 4), 4, "attribute seed"),
    ("attribute study_name edited to a path", _attr("study_name", "../../x"), 4, "attribute study_name"),
    ("attribute analysis_notes edited", _attr("analysis_notes", "all fine"), 4, "analysis_notes"),
    ("attribute inputs edited", _attr("inputs", ["x1"]), 4, "attribute inputs"),
    ("attribute outputs edited", _attr("outputs", ["y"]), 4, "attribute outputs"),
    ("attribute status_counts edited", _attr("status_counts", {"ok": 1}), 4, "status_counts"),
    ("attribute model_options edited", _attr("model_options", {"a": 1}), 4, "model_options"),
    ("attribute samples edited", _attr("samples", 32), 4, "attribute samples"),
    ("attribute study_toml edited", lambda a: _edit_meta(a, "", lambda d: d["attributes"].__setitem__(
        "study_toml", d["attributes"]["study_toml"].replace("seed = 3", "seed = 4"))), 4, "study_sha256"),
    ("units of x1 edited", lambda a: _edit_meta(a, "x1", lambda d: d["attributes"].__setitem__("units", "m")), 4,
     "x1 (attribute units)"),
    ("a chunk's hash row cleared", lambda a: zarr.open_group(a, mode="r+")["chunk_hash"].__setitem__(
        slice(2, 3), np.array([[b""] * 6], dtype=object)), 4, "statuses written without the chunk's hashes"),
]


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tamper")
    study = tmp / "k.toml"
    study.write_text(user_study_text(name="k", samples=16, chunk=16, seed=3, resamples=50))
    execute_study(study, out=tmp / "res", quiet=True)
    return study, tmp / "res" / "k.zarr"


def _files_outside(root: Path, inside: Path) -> set[Path]:
    return {p for p in root.rglob("*") if inside not in p.parents and p != inside}


@pytest.mark.slow
def test_every_corruption_is_named_by_verify_and_crashes_no_command(pristine, tmp_path, capsys):
    study, archive = pristine
    assert len(CASES) >= 35
    fig = Figures("tampering x commands")
    reference = {k: v for k, v in snapshot(archive).items() if k.split("/")[0] not in MEASURED}
    commands = ["verify", "show", "export", "resume"] + (["report"] if EXHAUSTIVE else [])
    for name, corrupt, verify_exit, where in CASES:
        for command in commands:
            fig.attempts += 1
            case = tmp_path / "case"
            if case.exists():
                shutil.rmtree(case)
            work = copy_archive(archive, case / "res" / "k.zarr")
            corrupt(work)
            fig.faults_landed += snapshot(work) != snapshot(archive)
            before = _files_outside(tmp_path, case)
            capsys.readouterr()
            if command == "verify":
                code = main(["verify", str(work)])
            elif command == "show":
                code = main(["show", str(work)])
            elif command == "export":
                code = main(["export", str(work), "--format", "csv", "--out", str(case / "exported")])
            elif command == "report":
                code = main(["report", str(work), "--quiet"])
            else:
                code = main(["run", str(study), "--out", str(work.parent), "--quiet", "--resume"])
            out, err = capsys.readouterr()
            assert "Traceback" not in err and "internal error" not in err, (name, command, err)
            assert _files_outside(tmp_path, case) == before, (name, command, "wrote outside its destination")
            if command == "verify":
                assert code == verify_exit, (name, code, err)
                assert where in err + out, (name, where, err)
                fig.count("verify named it")
            else:
                assert code in (0, 2, 3, 4), (name, command, code, err)
                if command == "show" and code == 0:
                    assert "not verified" in out
            if command == "resume" and code == 0:  # resumed: what it left is sound, or verify still refuses it
                diff = differences({k: v for k, v in snapshot(work).items() if k.split("/")[0] not in MEASURED},
                                   reference)
                capsys.readouterr()
                verified = main(["verify", str(work)]) == 0
                capsys.readouterr()
                if not diff:
                    fig.identical += 1
                elif verified:
                    fig.silent_wrong += 1
                    pytest.fail(f"{name}: --resume exited 0 and verify passes, but the archive differs: {diff[:5]}")
                else:
                    fig.count("resume kept, verify still refuses")
            fig.count(f"{command} exit {code}")
    print(fig.report())
    assert fig.silent_wrong == 0 and fig.faults_landed == fig.attempts


def test_export_and_report_never_write_outside_their_destination(pristine, tmp_path, capsys):
    """A tampered study_name ('../../x') or output name: export refuses (exit 4), report refuses the figure name;
    nothing appears outside the destination."""
    study, archive = pristine
    work = copy_archive(archive, tmp_path / "a" / "b" / "res" / "k.zarr")
    _attr("study_name", "../../x")(work)
    before = _files_outside(tmp_path, tmp_path / "a" / "b" / "out")
    assert main(["export", str(work), "--format", "netcdf", "--out", str(tmp_path / "a" / "b" / "out")]) == 4
    assert "study_name '../../x' is not a study name" in capsys.readouterr().err
    assert _files_outside(tmp_path, tmp_path / "a" / "b" / "out") == before
    import matplotlib.pyplot as plt

    from gearuq.study.report.figures.style import FigureSet

    figs = FigureSet(tmp_path / "fig")
    fig, ax = plt.subplots()
    ax.set(xlabel="x", ylabel="y", title="t")
    from gearuq.study.errors import ArchiveCorrupt

    with pytest.raises(ArchiveCorrupt, match="not a file name"):
        figs.save(fig, "sobol_../../../evil", "caption")
    plt.close(fig)
    assert not list(tmp_path.rglob("evil*"))
