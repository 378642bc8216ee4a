"""One writer per archive: the ``NAME.zarr.lock`` file beside it, held with ``flock`` for the whole run.

The kernel releases a ``flock`` when its holder dies, so the lock of a killed run is stale at once and the next
run takes it over (the pid written in the file only names the holder in messages). The file is removed when the
run ends, while it is still locked; a run that opened the file just before that removal would lock a file that no
longer has a name, so after locking, the holder checks that the path still names the file it locked, and tries
again when it does not: two runs can never both hold the lock.
"""

from __future__ import annotations

import contextlib
import os
import platform
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from .archive import now
from .errors import ArchiveError, UsageError

__all__ = ["writer_lock", "lock_path"]


def lock_path(archive: Path) -> Path:
    """``NAME.zarr.lock`` beside the archive ``NAME.zarr``."""
    return archive.with_name(archive.name + ".lock")


def _same_file(path: Path, handle: IO[str]) -> bool:
    try:
        return os.stat(path).st_ino == os.fstat(handle.fileno()).st_ino
    except FileNotFoundError:
        return False


@contextlib.contextmanager
def writer_lock(path: Path) -> Iterator[str]:
    """Hold ``NAME.zarr.lock`` beside the archive ``path`` for the whole run: one writer per archive.

    Yields a note ('' or what was taken over: the holder recorded by a run that was killed). Raises
    :class:`ArchiveError` when another run holds the lock, :class:`UsageError` when the lock cannot be created.
    """
    try:
        import fcntl
    except ImportError:  # no flock on this platform: run without the guard
        yield ""
        return
    lock = lock_path(path)
    for _attempt in range(100):
        try:
            handle = open(lock, "a+")  # noqa: SIM115 - held for the whole run, closed below
        except OSError as err:
            raise UsageError(f"cannot create the lock file {lock}: {err.strerror or err}") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise ArchiveError(f"{path} is being written by another gearuq run ({holder}); wait for it to finish, "
                               "or choose another --out folder") from None
        if _same_file(lock, handle):
            break
        handle.close()  # locked a file its holder had just removed: lock the one the path names now
    else:  # pragma: no cover - a hundred removals in a row
        raise ArchiveError(f"{lock}: could not hold the lock (it was removed 100 times while taking it)")
    try:
        handle.seek(0)
        stale = handle.read().strip()
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()} on {platform.node()}, since {now()}\n")
        handle.flush()
        yield f"took over the lock of a run that is gone ({stale})" if stale else ""
    finally:
        with contextlib.suppress(OSError):
            if _same_file(lock, handle):
                os.unlink(lock)  # still locked: no other run can hold this file now
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
