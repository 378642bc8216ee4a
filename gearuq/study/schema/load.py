"""Reading a study file: bytes -> text -> TOML -> the structural pass -> the domain pass -> a :class:`Study`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import Problem, StudyError
from .checks import build_study
from .model import Study
from .parse import decode, structure

__all__ = ["load_study", "parse_study", "parse_content"]


def load_study(path: str | Path) -> Study:
    """Read and validate a study file; raise :class:`StudyError` listing every problem."""
    path = Path(path)
    try:
        if path.exists() and not path.is_dir() and not path.is_file():  # a FIFO or a device would block or
            raise StudyError(path, [Problem("", "is not a regular file; a study file is TOML text")])  # never end
        raw = path.read_bytes()
    except FileNotFoundError:
        raise StudyError(path, [Problem("", "file not found")]) from None
    except IsADirectoryError:
        raise StudyError(path, [Problem("", "is a directory, not a study file")]) from None
    except OSError as err:
        raise StudyError(path, [Problem("", f"cannot be read: {err.strerror or err}")]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise StudyError(path, [Problem("", f"is not UTF-8 text (byte {err.start}); a study file is TOML")]) from None
    return parse_study(text, path)


def parse_study(text: str, path: str | Path | None = None) -> Study:
    """Validate study-file text; raise :class:`StudyError` listing every problem."""
    where = None if path is None else Path(path)
    content = decode(text, where)
    problems: list[Problem] = []
    checked = structure(content, lambda key, message, allowed: problems.append(Problem(key, message, allowed)))
    return build_study(checked, text, where, problems)


def parse_content(content: dict[str, Any], text: str, path: str | Path | None = None) -> Study:
    """Validate parsed TOML content (``text``: the file it stands for); raise :class:`StudyError` as
    :func:`parse_study` does."""
    where = None if path is None else Path(path)
    problems: list[Problem] = []
    checked = structure(content, lambda key, message, allowed: problems.append(Problem(key, message, allowed)))
    return build_study(checked, text, where, problems)
