"""HDF5 (h5py): a dataset ``data (B, C, m)`` whose attributes give ``fs``, ``channels`` and
``units``. Needs the ``hdf5`` extra."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from torchrr.io.common import FileFormatError, make_recording, numpy_data, write_with
from torchrr.recording import Recording


def h5py() -> Any:
    """The h5py module, or an ImportError that names the extra to install."""
    try:
        import h5py as module
    except ImportError:
        raise ImportError(
            "HDF5 and MATLAB v7.3 files need h5py: pip install 'torchrr[hdf5]'."
        ) from None
    return module


def read(path: Path, *, dataset: str = "data") -> Recording:
    """Read the dataset ``dataset`` and its attributes."""
    h5 = h5py()
    try:
        f = h5.File(path, "r")
    except OSError as err:
        raise FileFormatError(f"{path}: not a readable HDF5 file ({err}).") from None
    with f:
        if dataset not in f:
            raise FileFormatError(
                f"{path}: no dataset {dataset!r}; datasets: {', '.join(f.keys()) or 'none'}."
            )
        d = f[dataset]
        missing = [k for k in ("fs", "channels") if k not in d.attrs]
        if missing:
            raise FileFormatError(
                f"{path}: dataset {dataset!r} lacks the attribute(s) {', '.join(missing)}."
            )
        units = list(d.attrs["units"]) if "units" in d.attrs else None
        return make_recording(path, d[()], d.attrs["fs"], list(d.attrs["channels"]), units)


def write(path: Path, recording: Recording, *, dataset: str = "data") -> None:
    """Write the data as float64 with the rate, names and units as attributes."""
    h5 = h5py()

    def save(tmp: Path) -> None:
        with h5.File(tmp, "w") as f:
            d = f.create_dataset(dataset, data=numpy_data(recording))
            d.attrs["fs"] = recording.fs
            d.attrs["channels"] = list(recording.channels)
            d.attrs["units"] = list(recording.units)

    write_with(path, save)
