"""Test-suite order: the longest files first, so that with ``pytest -n 2 --dist loadfile`` (the README's test
command) the two workers finish together instead of one of them running the tutorial alone at the end."""

from __future__ import annotations

import pytest

#: files whose tests take a minute or more (tests/test_tutorial.py alone about two), longest first
LONGEST_FIRST = (
    "test_tutorial.py",
    "test_faults.py",
    "test_tamper.py",
    "test_reliability.py",
    "test_dask_faults.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    def rank(item: pytest.Item) -> int:
        name = item.path.name
        return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)

    items.sort(key=rank)  # stable: the order within a file, and of the other files, is kept
