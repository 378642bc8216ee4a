"""One writer per archive: the ``NAME.zarr.lock`` file beside it, held with ``flock`` for the whole run."""

from __future__ import annotations

import contextlib
import os
import platform
from collections.abc import Iterator
from pathlib import Path

from .archive import now
from .errors import ArchiveError

__all__ = ["writer_lock"]


@contextlib.contextmanager
def writer_lock(path: Path) -> Iterator[None]:
    """Hold ``NAME.zarr.lock`` beside the archive for the whole run: one writer per archive.

    flock is released by the kernel when the holder dies, so a killed run never leaves a stale lock.
    """
    try:
        import fcntl
    except ImportError:  # no flock on this platform: run without the guard
        yield
        return
    lock = path.with_name(path.name + ".lock")
    with open(lock, "a+") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise ArchiveError(f"{path} is being written by another gearuq run ({holder}); wait for it to finish, "
                               "or choose another --out folder") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()} on {platform.node()}, since {now()}\n")
        handle.flush()
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
