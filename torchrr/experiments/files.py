"""Atomic result files: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from torchrr._files import atomic_write, file_mode

__all__ = [
    "atomic_write",
    "check_folder_name",
    "file_mode",
    "jsonable",
    "slug",
    "write_json",
    "write_text",
]


def write_text(path: Path, text: str) -> Path:
    """Atomically write ``text`` to ``path``."""
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def write_json(path: Path, doc: Any) -> Path:
    """Atomically write ``doc`` as indented JSON (non-finite floats as strings)."""
    return write_text(path, json.dumps(jsonable(doc), indent=2) + "\n")


def jsonable(value: Any) -> Any:
    """``value`` with string keys, lists for tuples and non-finite floats as strings."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def slug(name: str) -> str:
    """A file-name-safe form of a case name."""
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "case"


def check_folder_name(name: str, what: str) -> str:
    """``name`` if it is one plain folder name, else ``ValueError``.

    A study's name is its default output folder (``runs/<name>``), so it must not climb out
    of ``runs`` (``..``), name another place (an absolute path) or nest folders (``/``).
    """
    bad = (
        not name
        or name in (".", "..")
        or any(c in name for c in "/\\\0")
        or Path(name).is_absolute()
        or ":" in name[:2]
    )
    if bad:
        raise ValueError(
            f"{what} must be a plain folder name (no '/', '\\', '..' or absolute path), got "
            f"{name!r}; it names the default output folder runs/<name>. Rename it, e.g. "
            f"{slug(name)!r}, and give the output folder with --out."
        )
    return name
