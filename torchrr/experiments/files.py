"""Atomic result files: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["atomic_write", "jsonable", "slug", "write_json", "write_text"]


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Write through ``write(tmp)`` into a temporary file beside ``path``, then rename it.

    A reader never sees a half-written file: ``os.replace`` is atomic on one file system.
    The temporary file keeps ``path``'s suffix so that writers that infer a format from it
    (matplotlib) work.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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
