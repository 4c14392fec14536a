"""NumPy archives: ``data (B, C, m)``, ``fs``, ``channels`` and ``units`` arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from torchrr.io.common import FileFormatError, make_recording, numpy_data, write_with
from torchrr.recording import Recording

_KEYS = ("data", "fs", "channels")


def read(path: Path) -> Recording:
    """Read an archive written by :func:`write` (or any with the same arrays)."""
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise FileFormatError(f"{path}: not a readable .npz archive ({err}).") from None
    with archive:
        missing = [k for k in _KEYS if k not in archive.files]
        if missing:
            raise FileFormatError(
                f"{path}: missing array(s) {', '.join(missing)}; an archive holds data, fs, "
                "channels and optionally units."
            )
        units = archive["units"] if "units" in archive.files else None
        return make_recording(
            path, archive["data"], archive["fs"], list(archive["channels"]), units
        )


def write(path: Path, recording: Recording) -> None:
    """Write the data as float64 with the rate, names and units."""

    def save(tmp: Path) -> None:
        with tmp.open("wb") as f:
            np.savez(
                f,
                data=numpy_data(recording),
                fs=np.float64(recording.fs),
                channels=np.array(recording.channels, dtype=str),
                units=np.array(recording.units, dtype=str),
            )

    write_with(path, save)
