"""Errors of the study layer and the CLI's exit statuses."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

#: Exit statuses of ``python -m gearuq``.
EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_BAD_INPUT = 2
EXIT_INCOMPLETE = 3  # completed, with failed or invalid samples recorded
EXIT_VERIFY = 4  # `verify` found a mismatch

REFERENCE = "docs/study-file.md"


def display_key(key: str) -> str:
    """Text from a study file as shown in messages: control characters escaped, one line per problem."""
    return key if key.isprintable() else key.encode("unicode_escape").decode("ascii")


@dataclass(frozen=True)
class Problem:
    """One problem in a study file: the dotted TOML key, what is wrong, what is allowed."""

    key: str
    message: str
    allowed: str = ""

    def __str__(self) -> str:
        text = f"[{display_key(self.key)}] {self.message}" if self.key else self.message
        guess, rest = "", self.allowed
        if rest.startswith("did you mean"):  # a suggestion reads as one, then what is allowed (if more is said)
            head, sep, tail = rest.partition("?")
            guess, rest = head + sep, tail.strip()
        if guess:
            text += f"; {guess}" + (f" (allowed: {rest})" if rest else "")
        elif rest:
            text += f"; allowed: {rest}"
        return display_key(text)  # names from the file may carry control characters


class StudyError(ValueError):
    """A study file (or a request about one) is invalid; lists every problem found."""

    def __init__(self, path: Path | str | None, problems: Sequence[Problem]) -> None:
        self.path = None if path is None else Path(path)
        self.problems = tuple(problems)
        where = str(self.path) if self.path is not None else "study"
        lines = [f"{where}: {len(self.problems)} problem{'s' if len(self.problems) != 1 else ''}"]
        lines += [f"  {p}" for p in self.problems]
        from .schema.keys import SECTIONS

        known = {s.name for s in SECTIONS}
        anchors = sorted({p.key.split(".")[0].split("[")[0] for p in self.problems if p.key} & known)
        if anchors:
            lines.append(f"  see {REFERENCE} (sections: {', '.join('[' + a + ']' for a in anchors)})")
        super().__init__("\n".join(lines))


class ArchiveError(RuntimeError):
    """An archive cannot be created, resumed or read as asked (exit status 2: a usage problem)."""


class ArchiveCorrupt(ArchiveError):
    """An archive is damaged: unreadable metadata or chunks, or values that do not match their hashes (exit status
    4, as a mismatch found by ``verify``)."""


class UsageError(RuntimeError):
    """A command-line argument, or the environment it names (a folder, a scheduler), cannot be used as asked (exit
    status 2). The message is one line naming the argument or path and the cause."""
