"""The status of a sample: the only place where the archive's status codes are defined.

A sample is ``PENDING`` until its chunk is committed, then ``OK``, ``FAILED``
(the model raised, returned a non-finite value, or its worker was lost) or
``INVALID`` (finite outputs of a state the model itself flags, e.g. the paper's
linear mesh in tension). The archive stores the codes as an int8 CF flag
variable (:data:`FLAG_VALUES`, :data:`FLAG_MEANINGS`).
"""

from __future__ import annotations

import enum

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Status", "FLAG_VALUES", "FLAG_MEANINGS", "COUNT_ORDER", "status_counts"]


class Status(enum.IntEnum):
    """Per-sample status codes stored in the archive."""

    PENDING = 0
    OK = 1
    FAILED = 2
    INVALID = 3

    @property
    def meaning(self) -> str:
        """The CF flag meaning: ``'pending'``, ``'ok'``, ``'failed'`` or ``'invalid'``."""
        return self.name.lower()

    @classmethod
    def meaning_of(cls, code: int) -> str:
        """The meaning of a stored code, ``'?'`` for a code that is not a status."""
        try:
            return cls(int(code)).meaning
        except ValueError:
            return "?"


#: CF ``flag_values`` and ``flag_meanings`` of the archive's ``status`` variable.
FLAG_VALUES: list[int] = [int(s) for s in Status]
FLAG_MEANINGS: str = " ".join(s.meaning for s in Status)
#: Order of the counts in :func:`status_counts` (and of every printed or stored count).
COUNT_ORDER: tuple[Status, ...] = (Status.OK, Status.FAILED, Status.INVALID, Status.PENDING)


def status_counts(status: ArrayLike) -> dict[str, int]:
    """Samples per status: ``{'ok': ..., 'failed': ..., 'invalid': ..., 'pending': ...}``."""
    codes = np.asarray(status)
    return {s.meaning: int((codes == s).sum()) for s in COUNT_ORDER}
