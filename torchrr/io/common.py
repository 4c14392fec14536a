"""What the file formats share: the error type, validation and atomic writes."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from torchrr._files import atomic_write
from torchrr.recording import Recording

__all__ = ["FileFormatError", "atomic_write", "make_recording", "text"]


class FileFormatError(ValueError):
    """A file that is not a valid recording (the message names the file and the problem)."""


def make_recording(
    path: Path, data: Any, fs: Any, channels: Sequence[Any], units: Sequence[Any] | None
) -> Recording:
    """A float64 :class:`Recording` from what a file held, or a :class:`FileFormatError`.

    Shape:
        - data: ``(C, m)`` or ``(B, C, m)``.
    """
    try:
        array = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise FileFormatError(f"{path}: the data are not numeric ({err}).") from None
    if array.ndim == 2:
        array = array[None]
    if array.ndim != 3 or array.shape[-1] == 0:
        raise FileFormatError(
            f"{path}: expected data (channels, samples) or (recordings, channels, samples), "
            f"got shape {array.shape}."
        )
    if not np.isfinite(array).all():
        bad = np.argwhere(~np.isfinite(array))[0]
        raise FileFormatError(
            f"{path}: NaN or Inf at recording {bad[0]}, channel {bad[1]}, sample {bad[2]}."
        )
    try:
        return Recording(
            torch.from_numpy(np.ascontiguousarray(array)),
            float(fs),
            tuple(text(c) for c in channels),
            tuple(text(u) for u in units) if units is not None else (),
        )
    except (TypeError, ValueError) as err:
        raise FileFormatError(f"{path}: {err}") from None


def text(value: Any) -> str:
    """A plain string from a file's string-like value (bytes, numpy strings, 0-d arrays)."""
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray):
        return text(value.item()) if value.size == 1 else "".join(map(text, value.ravel()))
    return str(value).strip()


def write_with(path: Path, write: Callable[[Path], None]) -> Path:
    """Atomic write of ``path`` through ``write(tmp)`` (see ``atomic_write``)."""
    return atomic_write(path, write)


def numpy_data(recording: Recording) -> np.ndarray:
    """The recording's data as a float64 numpy array ``(B, C, m)`` on the CPU."""
    return recording.data.detach().cpu().to(torch.float64).numpy()
