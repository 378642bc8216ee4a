"""The sample status: one definition, which the archive's CF flags and every count follow."""

import pathlib
import re

import numpy as np

from gearuq.study.status import FLAG_MEANINGS, FLAG_VALUES, Status, status_counts

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_flags_follow_the_enum():
    assert FLAG_VALUES == [0, 1, 2, 3]
    assert FLAG_MEANINGS == "pending ok failed invalid"
    assert [Status(v).meaning for v in FLAG_VALUES] == FLAG_MEANINGS.split()
    assert Status.meaning_of(np.int8(3)) == "invalid" and Status.meaning_of(7) == "?"


def test_counts_cover_every_status_in_a_fixed_order():
    counts = status_counts(np.array([1, 1, 2, 3, 0, 0, 0], dtype=np.int8))
    assert counts == {"ok": 2, "failed": 1, "invalid": 1, "pending": 3}
    assert list(counts) == ["ok", "failed", "invalid", "pending"]


def test_no_other_module_spells_out_the_status_codes():
    # the codes (or their meanings as one list) written by hand anywhere else would be a second source; the
    # physics layer has no sample statuses (its reference solver compares scipy's own solve_ivp status)
    patterns = [r"pending ok failed invalid", r"\[0, 1, 2, 3\]", r"status\s*==\s*[0-3]\b", r"\{0: \"pending\""]
    offenders = []
    for path in [*(ROOT / "gearuq" / "study").rglob("*.py"), ROOT / "gearuq" / "cli.py"]:
        if path.name == "status.py":
            continue
        text = path.read_text()
        offenders += [f"{path.relative_to(ROOT)}: {p}" for p in patterns if re.search(p, text)]
    assert not offenders, offenders
