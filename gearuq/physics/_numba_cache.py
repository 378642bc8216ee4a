"""numba's on-disk cache of the compiled kernels: kept fresh, and asked whether it holds a kernel.

numba keys a kernel's cache on its own source file (a hash of its content in numba 0.68; its modification time in
older versions) and the kernel function's bytecode, not on what the kernel takes from other modules: the functions
it inlines and the constants it reads. :func:`bind` records a hash of those modules' sources beside numba's index
and empties the index when they changed since, so that numba compiles the kernel again instead of loading a stale
one.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from types import ModuleType
from typing import Any


def sources_digest(modules: Iterable[ModuleType]) -> str:
    """sha256 over the source files of ``modules``, in their order."""
    h = hashlib.sha256()
    for m in modules:
        with open(str(m.__file__), "rb") as source:
            h.update(source.read())
    return h.hexdigest()


def bind(kernel: Any, modules: Iterable[ModuleType]) -> None:
    """Tie the cache of ``kernel`` (a ``numba.njit(cache=True)`` dispatcher) to the sources of ``modules``: when
    they differ from those the cache was last bound to, the cache's index is emptied (numba compiles the kernel at
    its first call and writes the index again). Call it when the kernel is defined, before its first call."""
    try:
        digest = sources_digest(modules)
        record = str(kernel._cache._cache_file._index_path) + ".sources"
        bound = ""
        if os.path.isfile(record):
            with open(record) as f:
                bound = f.read()
        if bound != digest:
            kernel._cache.flush()
            with open(record, "w") as f:
                f.write(digest)
    except (OSError, AttributeError):  # a cache that cannot be written, or numba's internals changed: as before
        pass


def holds(kernel: Any) -> bool:
    """Whether the cache holds ``kernel`` compiled from its current source: its first call in a process then loads
    it instead of compiling it. False when it cannot tell."""
    try:
        return bool(kernel._cache._cache_file._load_index())  # {}: missing or stale
    except Exception:  # noqa: BLE001 - numba's cache internals: when they change, say "not cached" (the safe side)
        return False
