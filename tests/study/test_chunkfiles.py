"""Whole-array reads straight from the chunk files (gearuq.study.chunkfiles) against zarr's own reads: the same
values on every variable of a real archive (failed samples, a chunk without a file, edge chunks), each damaged
chunk named by its index, and every form it does not read handed back to zarr."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import xarray as xr
import zarr

from gearuq.study.archive import Archive
from gearuq.study.chunkfiles import ChunkUnreadable, read_direct
from gearuq.study.run import execute_study

from .conftest import user_study_text


@pytest.fixture(scope="module")
def archive(tmp_path_factory):
    """A Sobol' study of 16 base samples (64 evaluations) in chunks of 10 (the last one short), with a model that
    fails whole chunks and returns NaN for some samples."""
    tmp = tmp_path_factory.mktemp("chunkfiles")
    study = tmp / "f.toml"
    study.write_text(user_study_text(name="f", samples=16, chunk=10, model="flaky", outputs='["y"]', resamples=20))
    execute_study(study, out=tmp / "res", quiet=True)
    return tmp / "res" / "f.zarr"


def _group(path):
    return zarr.open_group(zarr.storage.LocalStore(path, read_only=True), mode="r")


def _same(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def test_every_numeric_variable_reads_as_zarr_reads_it_and_text_goes_to_zarr(archive):
    g = _group(archive)
    status = g["status"][...]
    assert (status == 2).any() and (status == 1).any(), "the archive has failed and ok samples"
    assert g["status"].shape[0] % g["status"].chunks[0] != 0, "the last chunk is short"
    direct = set()
    for name, arr in g.arrays():
        values = read_direct(arr)
        if arr.dtype.kind == "O" or str(arr.dtype).startswith("<U") or "String" in type(arr.dtype).__name__:
            assert values is None, name
            continue
        if values is None:
            continue
        direct.add(name)
        assert _same(values, np.asarray(arr[...])), name
    assert {"status", "y", "x1", "x2", "design_unit", "design_block", "wall_time", "sample", "chunk"} <= direct


def test_a_slice_of_whole_chunks_reads_as_zarr_reads_it_and_any_other_slice_goes_to_zarr(archive):
    """What a run reads per chunk (a task's inputs, the hashes' values): chunk-aligned slices, the short last chunk
    included, read from their files alone; a slice that cuts a chunk is zarr's."""
    g = _group(archive)
    n, size = g["status"].shape[0], g["status"].chunks[0]
    for name in ("status", "y", "x1", "design_unit", "wall_time"):
        arr = g[name]
        for sl in (slice(0, size), slice(size, 3 * size), slice(n - n % size, n), slice(0, n), slice(2 * size, None)):
            values = read_direct(arr, samples=sl)
            assert values is not None and _same(values, np.asarray(arr[sl])), (name, sl)
        for sl in (slice(1, size), slice(0, size - 1), slice(0, n, 2), slice(size, size)):
            assert read_direct(arr, samples=sl) is None, (name, sl)


def test_a_chunk_without_a_file_reads_as_the_fill_value(archive, tmp_path):
    work = tmp_path / "f.zarr"
    shutil.copytree(archive, work)
    (work / "y" / "c" / "1").unlink()
    (work / "status" / "c" / "2").unlink()
    (work / "design_unit" / "c" / "0" / "0").unlink()
    g = _group(work)
    for name in ("y", "status", "design_unit"):
        values = read_direct(g[name])
        assert _same(values, np.asarray(g[name][...])), name
    assert np.isnan(read_direct(g["y"])[10:20]).all()
    assert (read_direct(g["status"])[20:30] == 0).all()


@pytest.mark.parametrize("damage", ["magic", "truncated", "garbage"])
def test_a_damaged_chunk_is_named_by_its_index_and_the_rest_still_reads(archive, tmp_path, damage):
    work = tmp_path / "f.zarr"
    shutil.copytree(archive, work)
    target = work / "y" / "c" / "2"
    data = bytearray(target.read_bytes())
    if damage == "magic":
        data[0] ^= 1
    elif damage == "truncated":
        data = data[: len(data) // 2]
    else:
        data = bytearray(b"\x28\xb5\x2f\xfd" + bytes(40))
    target.write_bytes(bytes(data))
    g = _group(work)
    with pytest.raises(Exception):  # noqa: B017 - zarr itself fails on the chunk (the error type is zarr's)
        np.asarray(g["y"][...])
    with pytest.raises(ChunkUnreadable) as info:
        read_direct(g["y"])
    assert info.value.chunk == 2 and info.value.name == "y" and "(samples 20-29)" in str(info.value)
    with pytest.raises(ChunkUnreadable) as info:
        read_direct(g["y"], samples=slice(20, 30))
    assert info.value.chunk == 2 and "(samples 20-29)" in str(info.value)
    assert _same(read_direct(g["y"], samples=slice(10, 20)), np.asarray(g["y"][10:20]))  # the others still read
    errors: dict[int, str] = {}
    values = read_direct(g["y"], errors=errors)
    assert list(errors) == [2]
    reference = np.asarray(_group(archive)["y"][...])
    assert np.isnan(values[20:30]).all()
    assert _same(np.delete(values, np.s_[20:30]), np.delete(reference, np.s_[20:30]))


def test_verify_names_a_damaged_numeric_chunk(archive, tmp_path, capsys):
    from gearuq.cli import main

    work = tmp_path / "res" / "f.zarr"
    shutil.copytree(archive, work)
    assert main(["verify", str(work)]) == 0
    target = work / "x2" / "c" / "3"
    data = bytearray(target.read_bytes())
    data[1] ^= 4
    target.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(["verify", str(work)]) == 4
    out = capsys.readouterr()
    text = out.out + out.err
    assert "x2" in text and "chunk 3 (samples 30-39)" in text and "unreadable" in text


def test_forms_it_does_not_read_are_handed_to_zarr(tmp_path):
    g = zarr.open_group(zarr.storage.LocalStore(tmp_path / "z.zarr"), mode="w", zarr_format=3)
    values = np.arange(40.0).reshape(20, 2)
    plain = g.create_array("plain", shape=(20, 2), chunks=(8, 2), dtype="float64")
    plain[...] = values
    assert _same(read_direct(plain), values)
    others = {
        "sharded": g.create_array("sharded", shape=(20, 2), chunks=(4, 2), shards=(8, 2), dtype="float64"),
        "split_second_axis": g.create_array("split_second_axis", shape=(20, 2), chunks=(8, 1), dtype="float64"),
        "uncompressed": g.create_array("uncompressed", shape=(20, 2), chunks=(8, 2), dtype="float64",
                                       compressors=None),
        "gzip": g.create_array("gzip", shape=(20, 2), chunks=(8, 2), dtype="float64",
                               compressors=zarr.codecs.GzipCodec()),
        "big_endian": g.create_array("big_endian", shape=(20, 2), chunks=(8, 2), dtype=">f8",
                                     serializer=zarr.codecs.BytesCodec(endian="big")),
    }
    for name, arr in others.items():
        arr[...] = values
        assert read_direct(arr) is None, name


def test_the_archive_dataset_is_what_xarray_opens(archive):
    ds = Archive.open(archive).dataset()
    ref = xr.open_zarr(zarr.storage.LocalStore(archive, read_only=True), consolidated=False, zarr_format=3)
    assert set(ds.xindexes) == set(ref.xindexes) >= {"sample", "chunk", "input", "output", "factor"}
    for name in list(ds.coords) + list(ds.data_vars):
        assert ds[name].identical(ref[name]), name
        assert ds[name].dtype == ref[name].dtype, name
        assert repr(sorted(ds[name].encoding.items())) == repr(sorted(ref[name].encoding.items())), name  # NaN fills


def test_empty_arrays_read_as_zarr_reads_them(tmp_path):
    g = zarr.open_group(zarr.storage.LocalStore(tmp_path / "z.zarr"), mode="w", zarr_format=3)
    for shape, chunks in (((0,), (8,)), ((0, 3), (8, 3)), ((10, 0), (8, 0))):
        arr = g.create_array(f"a{len(shape)}{shape[-1]}", shape=shape, chunks=chunks, dtype="float64")
        values = read_direct(arr)
        assert values is not None and _same(values, np.asarray(arr[...])), shape


def test_a_folder_in_place_of_a_chunk_file_is_damage_not_a_fill_value(archive, tmp_path):
    work = tmp_path / "f.zarr"
    shutil.copytree(archive, work)
    target = work / "y" / "c" / "1"
    target.unlink()
    target.mkdir()
    errors: dict[int, str] = {}
    values = read_direct(_group(work)["y"], errors=errors)
    assert list(errors) == [1] and "IsADirectoryError" in errors[1]
    assert np.isnan(values[10:20]).all()


@pytest.mark.parametrize("command", ["show", "analyse"])
def test_a_damaged_status_chunk_is_named_and_exits_4(archive, tmp_path, capsys, command):
    from gearuq.cli import main

    work = tmp_path / "res" / "f.zarr"
    shutil.copytree(archive, work)
    target = work / "status" / "c" / "1"
    target.write_bytes(b"\x28\xb5\x2f\xfd" + bytes(12))
    capsys.readouterr()
    assert main([command, str(work)]) == 4
    out = capsys.readouterr()
    assert "internal error" not in out.err and "Traceback" not in out.err
    assert "status" in out.err and "chunk 1" in out.err, out.err
    if command == "analyse":  # raised by the reader itself, with the samples of the chunk
        assert "chunk 1 (samples 10-19)" in out.err, out.err


def test_verify_maps_damage_to_the_samples_of_the_variables_own_chunks(archive, tmp_path, capsys):
    """A variable rewritten in chunks of 5 (the archive's are 10): damage in its chunk 7 is samples 35-39."""
    from gearuq.cli import main

    work = tmp_path / "res" / "f.zarr"
    shutil.copytree(archive, work)
    g = zarr.open_group(zarr.storage.LocalStore(work), mode="r+", zarr_format=3)
    old = g["x2"]
    values, attrs, dims = np.asarray(old[...]), old.attrs.asdict(), old.metadata.dimension_names
    del g["x2"]
    new = g.create_array("x2", shape=values.shape, chunks=(5,), dtype="float64", dimension_names=dims,
                         attributes=attrs, fill_value=np.nan)
    new[...] = values
    target = work / "x2" / "c" / "7"
    target.write_bytes(b"\x28\xb5\x2f\xfd" + bytes(12))
    capsys.readouterr()
    assert main(["verify", str(work)]) == 4
    out = capsys.readouterr()
    assert "chunk 7 (samples 35-39)" in out.out + out.err


def test_a_damaged_last_chunk_names_the_samples_it_holds(archive, tmp_path):
    work = tmp_path / "f.zarr"
    shutil.copytree(archive, work)
    g = _group(archive)
    last = -(-g["y"].shape[0] // g["y"].chunks[0]) - 1
    (work / "y" / "c" / str(last)).write_bytes(b"\x28\xb5\x2f\xfd" + bytes(12))
    with pytest.raises(ChunkUnreadable) as info:
        read_direct(_group(work)["y"])
    n = g["y"].shape[0]
    assert f"chunk {last} (samples {last * 10}-{n - 1})" in str(info.value) and n - 1 < last * 10 + 9
