"""Whole-array (and whole-chunk) reads of an archive's per-sample variables straight from their chunk files.

zarr-python reads an array chunk by chunk through its asynchronous codec pipeline, at about 0.4-0.5 ms per chunk
on this machine. A study of 1,048,576 evaluations in chunks of 256 has 4,096 chunks per variable and 18
per-sample variables: reading what the analysis needs took 31 s, of 47 s for the analysis in a run and 57 s for
``gearuq analyse`` alone (``benchmarks/scale.py --full --chunk 256``). The archive's numeric variables have one
simple form, which this module reads directly: the file of chunk ``i`` is ``NAME/c/i[/0...]``, holding the
C-order little-endian bytes of the whole chunk compressed by zstd (zarr v3's ``bytes`` and ``zstd`` codecs), and
a chunk without a file holds the fill value (zarr does not write chunks that equal it). That is about 80
microseconds per chunk. A run reads a chunk's inputs twice (the task's, then the hashes'): through zarr those reads
took 10 ms per 256-sample chunk of the main study, from the files about 1.5 ms (``samples``, a slice of whole chunks).

Anything else (text, sharding, other codecs or stores, chunks over more than the sample axis) returns None and the
caller reads through zarr. The values are those zarr returns (``tests/study/test_chunkfiles.py`` compares them on
every variable of an archive, with pending and damaged chunks); a chunk that does not decode to its size is
reported by its index (:class:`ChunkUnreadable`, an :class:`ArchiveCorrupt`: exit status 4), as zarr would fail
on it. Other OS errors (a chunk file that cannot be opened) are raised as they are. One difference, on the safe
side: a folder where a chunk file should be, or a file where a chunk's folder should be, is damage here; zarr's
local store reads it as the fill value.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ArchiveCorrupt

__all__ = ["read_direct", "ChunkUnreadable"]


class ChunkUnreadable(ArchiveCorrupt):
    """A chunk file that does not decode to its chunk (exit status 4): ``chunk`` is its index along the sample
    axis."""

    def __init__(self, root: Path, name: str, chunk: int, samples: range, why: str) -> None:
        super().__init__(f"{root}: variable {name!r}, chunk {chunk} (samples {samples.start}-{samples.stop - 1}) "
                         f"is unreadable: {why}; `python -m gearuq verify {root}` lists what else is damaged")
        self.name, self.chunk, self.why = name, chunk, why


def _layout(arr: Any) -> tuple[Path, np.dtype[Any], tuple[int, ...]] | None:
    """(folder of the array, its dtype, its chunk shape) when ``arr`` has the simple form, else None."""
    from zarr.codecs import BytesCodec, ZstdCodec
    from zarr.core.chunk_grids import RegularChunkGrid
    from zarr.storage import LocalStore

    meta = arr.metadata
    if getattr(meta, "zarr_format", None) != 3 or not isinstance(arr.store, LocalStore):
        return None
    if not isinstance(meta.chunk_grid, RegularChunkGrid) or arr.ndim < 1:
        return None
    chunks = tuple(int(c) for c in meta.chunk_grid.chunk_shape)
    if chunks[1:] != tuple(arr.shape[1:]) or getattr(arr, "shards", None) is not None:
        return None
    codecs = tuple(meta.codecs)
    if len(codecs) != 2 or not isinstance(codecs[0], BytesCodec) or not isinstance(codecs[1], ZstdCodec):
        return None
    try:
        dtype = np.dtype(arr.dtype)
    except TypeError:
        return None
    if dtype.kind not in "biuf":
        return None
    endian = codecs[0].endian
    if dtype.itemsize > 1 and (endian is None or endian.value != "little"):
        return None
    return Path(arr.store.root) / arr.path, dtype.newbyteorder("<"), chunks


def read_direct(arr: Any, *, errors: dict[int, str] | None = None, samples: slice | None = None
                ) -> NDArray[Any] | None:
    """The whole of the zarr array ``arr`` (or its ``samples``, a slice of whole chunks: the last may end at the
    array's end) read from its chunk files, or None when it is not of the simple form or the slice is not.

    A chunk that does not decode raises :class:`ChunkUnreadable`; with ``errors`` given, its reason is put there by
    chunk index instead, its samples are left at the fill value, and the reading goes on."""
    form = _layout(arr)
    if form is None:
        return None
    from numcodecs import Zstd

    folder, dtype, chunks = form
    n = int(arr.shape[0])
    if n == 0 or 0 in chunks:
        return None if samples is not None else np.zeros(arr.shape, dtype=np.dtype(arr.dtype))
    size = chunks[0]
    first, last = 0, -(-n // size)
    if samples is not None:
        start, stop, step = samples.indices(n)
        if step != 1 or start % size or stop <= start or (stop % size and stop != n):
            return None
        first, last = start // size, -(-stop // size)
    n = min(n, last * size) - first * size
    n_chunks = last - first
    expected = int(np.prod(chunks)) * dtype.itemsize
    out = np.full((n_chunks * size,) + tuple(arr.shape[1:]), arr.fill_value, dtype=dtype)
    flat = out.reshape(n_chunks, -1)
    codec = Zstd()
    tail = (0,) * (arr.ndim - 1)
    encode = arr.metadata.encode_chunk_key
    for k, c in enumerate(range(first, last)):
        why = ""
        try:
            data = (folder / encode((c,) + tail)).read_bytes()
        except FileNotFoundError:
            continue
        except (IsADirectoryError, NotADirectoryError) as err:  # zarr would read a fill value here: it is damage
            why = f"{type(err).__name__}: {err.strerror}"
        if not why:
            try:
                raw = codec.decode(data)
                if len(raw) != expected:
                    raise ValueError(f"decoded {len(raw)} bytes, a chunk has {expected}")
            except Exception as err:  # noqa: BLE001 - any failure to decode is this chunk's damage
                why = f"{type(err).__name__}: {err}"
        if why:
            if errors is None:
                raise ChunkUnreadable(Path(arr.store.root), str(arr.path), c,
                                      range(c * size, min((c + 1) * size, int(arr.shape[0]))), why)
            errors[c] = why
            continue
        flat[k] = np.frombuffer(raw, dtype=dtype)
    return out[:n].astype(np.dtype(arr.dtype), copy=False)
