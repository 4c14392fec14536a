"""Recordings in and out of files, the format chosen by the suffix.

========================  =====================================================  ===========
suffix                    format                                                 needs
========================  =====================================================  ===========
``.csv``                  a time column or an ``# fs:`` header, named channels   --
``.npz``                  numpy archive: ``data``, ``fs``, ``channels``, units   --
``.mat``                  MATLAB (scipy.io); v7.3 files are read through h5py    h5py (v7.3)
``.h5``, ``.hdf5``        HDF5 dataset ``data`` with ``fs``/``channels`` attrs   h5py
``.rsp .drv .tim .rpc``   RPC III time histories, int16 with scale or float32    --
``.tdms``                 NI TDMS, one group of channels                         npTDMS
========================  =====================================================  ===========

``h5py`` comes with the ``hdf5`` extra (``pip install torchrr[hdf5]``) and npTDMS (LGPL)
with the ``tdms`` extra. Every reader returns
a :class:`torchrr.recording.Recording` (float64) and refuses bad files with a ``ValueError``
that names the file and the problem: missing or duplicated channels, non-numeric cells, NaN,
unequal lengths, inconsistent rates. Writers never overwrite an existing file unless
``overwrite=True``, and write atomically (a temporary file renamed into place).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from torchrr.io import csv_format, hdf5_format, mat_format, npz_format, rpc3_format, tdms_format
from torchrr.io.common import FileFormatError
from torchrr.recording import Recording

__all__ = ["FORMATS", "FileFormatError", "load", "save"]

#: Readers and writers by file suffix.
FORMATS = {
    ".csv": csv_format,
    ".npz": npz_format,
    ".mat": mat_format,
    ".h5": hdf5_format,
    ".hdf5": hdf5_format,
    **dict.fromkeys((".rsp", ".drv", ".tim", ".rpc"), rpc3_format),
    ".tdms": tdms_format,
}


def _format(path: Path) -> Any:
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise ValueError(
            f"{path}: unknown file suffix {path.suffix!r}; known: {', '.join(FORMATS)}."
        )
    return fmt


def load(path: str | Path, **options: Any) -> Recording:
    """Read a recording; the format follows the suffix (see the module docstring).

    Args:
        path: the file.
        **options: format options, e.g. ``fs=`` for a CSV file without a time column.

    Raises:
        FileNotFoundError: when ``path`` does not exist.
        FileFormatError: (a ``ValueError``) for a file that is not a valid recording.
    """
    path = Path(path)
    fmt = _format(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file.")
    return fmt.read(path, **options)


def save(
    path: str | Path, recording: Recording, *, overwrite: bool = False, **options: Any
) -> Path:
    """Write a recording atomically; the format follows the suffix.

    Args:
        path: the file to write.
        recording: what to write.
        overwrite: replace an existing file.
        **options: format options, e.g. ``datatype="float"`` for RPC III.

    Returns:
        The path written.
    """
    path = Path(path)
    fmt = _format(path)
    if not isinstance(recording, Recording):
        raise TypeError(f"save() writes a Recording, got {type(recording).__name__}.")
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True to replace it.")
    fmt.write(path, recording, **options)
    return path
