"""MATLAB files: variables ``data (B, C, m)`` (or ``(C, m)``), ``fs``, ``channels`` and
``units``. Written as version 5 by scipy.io; version 7.3 files (HDF5 inside) are read
through h5py, which MATLAB writes column-major, so their arrays arrive transposed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from torchrr.io.common import FileFormatError, make_recording, numpy_data, text, write_with
from torchrr.io.hdf5_format import h5py
from torchrr.recording import Recording

_KEYS = ("data", "fs", "channels")


def _strings(value: Any) -> list[str]:
    """Names from a char matrix, a cell array or a list of strings."""
    array = np.asarray(value, dtype=object).ravel()
    return [text(v) for v in array]


def _read_v73(path: Path) -> dict[str, Any]:
    with h5py().File(path, "r") as f:
        out: dict[str, Any] = {}
        for key in f:
            if key.startswith("#"):
                continue
            item = f[key]
            if item.dtype == object:  # cell array of strings: references
                out[key] = ["".join(map(chr, f[ref][()].ravel())) for ref in item[()].ravel()]
            elif item.attrs.get("MATLAB_class", b"") == b"char":
                out[key] = "".join(map(chr, item[()].ravel()))
            else:
                out[key] = np.asarray(item[()]).T  # column-major on disk
        return out


def read(path: Path) -> Recording:
    """Read a version 5 or 7.3 file."""
    try:
        variables: dict[str, Any] = scipy.io.loadmat(path, squeeze_me=True)
    except NotImplementedError:  # scipy's answer to v7.3
        variables = _read_v73(path)
    except (ValueError, OSError) as err:
        raise FileFormatError(f"{path}: not a readable MATLAB file ({err}).") from None
    missing = [k for k in _KEYS if k not in variables]
    if missing:
        raise FileFormatError(
            f"{path}: missing variable(s) {', '.join(missing)}; a recording holds data, fs, "
            "channels and optionally units."
        )
    channels = _strings(variables["channels"])
    units = _strings(variables["units"]) if "units" in variables else None
    data = np.asarray(variables["data"], dtype=np.float64)
    if data.ndim == 1:  # squeeze_me dropped a single channel's axis
        data = data[None]
    elif data.ndim == 2 and len(channels) == 1 and data.shape[0] != 1:
        data = data[:, None]  # (B, m) of one channel
    return make_recording(path, data, np.asarray(variables["fs"]).item(), channels, units)


def write(path: Path, recording: Recording) -> None:
    """Write a version 5 file (names and units as cell arrays of strings)."""

    def save(tmp: Path) -> None:
        scipy.io.savemat(
            tmp,
            {
                "data": numpy_data(recording),
                "fs": recording.fs,
                "channels": np.array(recording.channels, dtype=object),
                "units": np.array(recording.units, dtype=object),
            },
        )

    write_with(path, save)
