"""Named points of a run, each with the state the archive is in when it is reached.

``run`` calls :func:`reached` at each point of :data:`POINTS`; it does nothing
unless a hook is installed. The fault-injection tests install one
(``tests/_faults.py``) that kills the process at a chosen point, and that tags
every kill, at a point or at a random moment, with the archive's state there.
Nothing in gearuq installs a hook.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

__all__ = ["POINTS", "STATES", "Hook", "install", "reached"]

#: The archive's states, in the order a run goes through them.
STATES = ("no archive", "growing", "between chunks", "mid-chunk", "during analysis", "done")

#: Each point of a run -> the archive's state from that point on (None: 'no archive' while the archive does not
#: exist at its path yet, 'between chunks' when the run resumes or extends one).
POINTS: dict[str, str | None] = {
    "run_start": None,  # the writer lock is held; nothing written yet
    "template": "no archive",  # the template is complete under its temporary name, not yet renamed into place
    "extend_step": "growing",  # --extend: one resize, or the new samples' design, written (before the commit)
    "archive_ready": "between chunks",  # the archive exists at its path (created, opened or extended)
    "chunk_write": "mid-chunk",  # a chunk's values are about to be written
    "mid_write": "mid-chunk",  # half of the chunk's variables are written
    "before_status": "mid-chunk",  # the chunk's values and hashes are written, its statuses (the commit) not yet
    "after_chunk": "between chunks",  # the chunk is committed
    "analysis": "during analysis",  # every chunk is evaluated; the analysis is about to replace the old one
    "analysis_staged": "during analysis",  # the new analysis is written beside the archive's variables
    "analysis_swap": "during analysis",  # one variable of the old analysis moved out, or of the new one moved in
    "analysis_committed": "during analysis",  # the attribute put that commits the new analysis is done
    "analysis_written": "during analysis",  # the analysis is in place and cleaned up, the run's record not yet
    "run_end": "done",  # the run's record is written
}

Hook = Callable[[str, Path], None]
_hook: Hook | None = None


def install(hook: Hook | None) -> None:
    """Call ``hook(point, archive_path)`` at every point from now on (None removes the hook)."""
    global _hook
    _hook = hook


def reached(point: str, archive: Path) -> None:
    """Mark that the run writing ``archive`` has reached ``point`` (a key of :data:`POINTS`)."""
    if point not in POINTS:
        raise ValueError(f"unknown checkpoint {point!r}; known: {', '.join(POINTS)}")
    if _hook is not None:
        _hook(point, archive)
