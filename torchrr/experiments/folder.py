"""A study's output folder: checked before anything runs, one record per finished case.

The runner owns a fixed set of file names in its folder (:data:`OWNED`, and ``cases/*.json``).
:func:`prepare` refuses a folder that is not empty unless the run overwrites it (the owned
files of the earlier run are removed first, other files are left alone) or resumes it (the
finished cases' records are kept). Each case is recorded in ``cases/<slug>.json`` as soon as
it finishes (:func:`write_case`), so that a run that fails or is killed keeps what it
finished and a rerun with ``resume`` loads those records (:func:`read_case`) instead of
running the cases again.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import torch

from torchrr.experiments.files import slug, write_text

__all__ = [
    "CASES",
    "OWNED",
    "check",
    "owned_files",
    "prepare",
    "read_case",
    "record_path",
    "remove_stale",
    "write_case",
]

#: The sub-folder of the per-case records.
CASES = "cases"

#: The files the runner writes at the top of its folder (glob patterns).
OWNED: tuple[str, ...] = (
    "results.md",
    "results.csv",
    "results.json",
    "hyperparameters.json",
    "grid_*.csv",
    "test_reconstruction*.png",
    "mffe_map.png",
    "latent_curves.png",
)

#: Version of the case records; a record of another version is not resumed.
FORMAT = 1


def _temporaries(pattern: str) -> str:
    # atomic_write's temporary files: ".<stem>.<random><suffix>" beside the target.
    path = Path(pattern)
    return f".{path.stem}.*{path.suffix}"


def owned_files(out_dir: Path, *, records: bool = True) -> list[Path]:
    """The runner's files in ``out_dir`` (with leftover temporary files of its writes)."""
    patterns = [*OWNED, *map(_temporaries, OWNED)]
    if records:
        patterns += [f"{CASES}/*.json", f"{CASES}/.*.json"]
    found = {p for pattern in patterns for p in out_dir.glob(pattern) if p.is_file()}
    return sorted(found)


def check(out_dir: Path, *, overwrite: bool = False, resume: bool = False) -> None:
    """The checks of :func:`prepare` that touch nothing: options, file, non-empty folder.

    Raises:
        ValueError: when both options are given, ``out_dir`` is a file, or it is a
            non-empty folder and neither option is given.
    """
    if overwrite and resume:
        raise ValueError(
            "overwrite and resume exclude each other: overwrite starts the study again, resume "
            "keeps its finished cases. Give one of them."
        )
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(
            f"The output folder {str(out_dir)!r} is a file, not a folder; choose another --out."
        )
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (overwrite or resume):
        raise ValueError(
            f"The output folder {str(out_dir)!r} is not empty. Pass --overwrite "
            "(overwrite=True) to replace the results in it, --resume (resume=True) to keep its "
            "finished cases and run the rest, or choose another --out."
        )


def prepare(out_dir: Path, *, overwrite: bool = False, resume: bool = False) -> None:
    """Check that ``out_dir`` can take a run's results, before anything is computed.

    Args:
        out_dir: the output folder; created with its parents when missing.
        overwrite: an existing non-empty folder is reused; the runner's files of the earlier
            run are removed now, so that none remains beside the new ones. Other files are
            left alone.
        resume: an existing non-empty folder is reused and its case records are kept.

    Raises:
        ValueError: as :func:`check` does, and when the folder cannot be written.
    """
    check(out_dir, overwrite=overwrite, resume=resume)
    try:
        (out_dir / CASES).mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-check.", dir=out_dir / CASES)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise ValueError(
            f"The output folder {str(out_dir)!r} cannot be written ({err.strerror or err}); "
            "choose another --out or change its permissions."
        ) from None
    if overwrite:
        for path in owned_files(out_dir):
            path.unlink()


def remove_stale(out_dir: Path, written: Iterable[Path]) -> None:
    """Remove the runner's top-level files that this run did not write (e.g. a figure that
    the config no longer asks for, or the grid table of a renamed case)."""
    keep = {Path(p).resolve() for p in written}
    for path in owned_files(out_dir, records=False):
        if path.resolve() not in keep:
            path.unlink()


def _encode(value: Any) -> Any:
    if isinstance(value, torch.Tensor):
        t = value.detach().cpu()
        return {
            "__tensor__": str(t.dtype).removeprefix("torch."),
            "shape": list(t.shape),
            "data": t.flatten().tolist(),
        }
    if isinstance(value, Mapping):
        return {str(k): _encode(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        return value.item()
    return value


def _decode(value: Any) -> Any:
    if isinstance(value, dict) and "__tensor__" in value:
        dtype = getattr(torch, value["__tensor__"])
        return torch.tensor(value["data"], dtype=dtype).reshape(value["shape"])
    if isinstance(value, dict):
        return {k: _decode(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decode(v) for v in value]
    return value


def _normal(settings: Mapping[str, Any]) -> Any:
    """``settings`` as they read back from a record (lists for tuples, string keys)."""
    return json.loads(json.dumps(_encode(settings)))


def record_path(out_dir: Path, name: str) -> Path:
    """Where case ``name``'s record is kept."""
    return out_dir / CASES / f"{slug(name)}.json"


def write_case(
    out_dir: Path, name: str, runs: list[dict[str, Any]], settings: Mapping[str, Any]
) -> Path:
    """Record a finished case atomically: its settings and every repeat's full result.

    Floats are written as ``repr`` (``Infinity`` and ``NaN`` as Python's ``json`` writes
    them), so a record reads back bit for bit, tensors included.
    """
    record = {"format": FORMAT, "name": name, "settings": _encode(settings), "runs": runs}
    return write_text(record_path(out_dir, name), json.dumps(_encode(record)) + "\n")


def read_case(out_dir: Path, name: str, settings: Mapping[str, Any]) -> list[dict[str, Any]] | None:
    """The repeats of case ``name`` recorded by an earlier run, or ``None`` if it has none.

    Raises:
        ValueError: when the record cannot be read, or was made for another case or with
            other settings (resuming it would mix two studies in one table).
    """
    path = record_path(out_dir, name)
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ValueError(
            f"Cannot resume case {name!r}: {str(path)!r} is not a readable case record "
            f"({err}); remove it to run the case again."
        ) from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise ValueError(
            f"Cannot resume case {name!r}: {str(path)!r} is not a case record of format "
            f"{FORMAT}; remove it to run the case again, or rerun with --overwrite."
        )
    if record.get("name") != name or record.get("settings") != _normal(settings):
        old = record.get("settings") if isinstance(record.get("settings"), dict) else {}
        new = _normal(settings)
        keys = sorted(k for k in {*old, *new} if old.get(k) != new.get(k)) or ["name"]
        raise ValueError(
            f"Cannot resume case {name!r}: {str(path)!r} was recorded for case "
            f"{record.get('name')!r} with other settings (differs in: {', '.join(keys)}). "
            "Rerun with --overwrite to start again, or remove the file to rerun this case."
        )
    return [_decode(run) for run in record["runs"]]
