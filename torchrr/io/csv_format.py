"""CSV: one column per channel, a time column or an ``# fs:`` header line.

Written as::

    # fs: 100.0
    # units: s, m/s^2, m
    time,sprung_acc,spring_defl
    0.0,0.12,0.001
    ...

Read: ``#`` lines before the header may give ``fs`` and ``units``; a first column named
``time``, ``t`` or ``time [s]`` gives the sampling instants, which must be uniformly spaced
(the rate is their reciprocal step, and must agree with an ``fs`` line). Without either,
pass ``fs=``. A CSV file holds one recording.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from torchrr.io.common import FileFormatError, make_recording, numpy_data, write_with
from torchrr.recording import Recording

_TIME = ("time", "t", "time [s]", "time_s")


def _meta(lines: list[str], path: Path) -> tuple[dict[str, str], list[str]]:
    meta: dict[str, str] = {}
    while lines and lines[0].startswith("#"):
        key, sep, value = lines.pop(0)[1:].partition(":")
        if sep:
            meta[key.strip().lower()] = value.strip()
    if not lines:
        raise FileFormatError(f"{path}: no header row of channel names.")
    return meta, lines


def _numbers(rows: list[list[str]], width: int, path: Path) -> np.ndarray:
    out = np.empty((len(rows), width))
    for r, row in enumerate(rows, start=2):
        if len(row) != width:
            raise FileFormatError(
                f"{path}: row {r} has {len(row)} cells but the header names {width} columns."
            )
        for c, cell in enumerate(row):
            try:
                out[r - 2, c] = float(cell)
            except ValueError:
                raise FileFormatError(
                    f"{path}: row {r}, column {c + 1} is not a number: {cell!r}."
                ) from None
    if len(rows) == 0:
        raise FileFormatError(f"{path}: no data rows.")
    return out


def _rate_from_time(t: np.ndarray, path: Path) -> float:
    if t.size < 2:
        raise FileFormatError(f"{path}: a time column needs at least two samples.")
    steps = np.diff(t)
    step = float(np.median(steps))
    if step <= 0 or np.max(np.abs(steps - step)) > 1e-6 * step + 1e-12:
        raise FileFormatError(
            f"{path}: the time column is not uniformly increasing (steps from "
            f"{steps.min():g} to {steps.max():g} s); resample the recording first."
        )
    return 1.0 / step


def read(path: Path, *, fs: float | None = None) -> Recording:
    """Read one recording; ``fs`` is needed when the file has neither a time column nor an
    ``# fs:`` line, and must agree with them otherwise."""
    meta, lines = _meta(path.read_text().splitlines(), path)
    table = list(csv.reader(io.StringIO("\n".join(lines))))
    header = [h.strip() for h in table[0]]
    values = _numbers([row for row in table[1:] if row], len(header), path)
    rates = {} if fs is None else {"fs=": float(fs)}
    if "fs" in meta:
        rates["# fs"] = float(meta["fs"])
    if header and header[0].lower() in _TIME:
        rates["the time column"] = _rate_from_time(values[:, 0], path)
        header, values = header[1:], values[:, 1:]
    if not rates:
        raise FileFormatError(
            f"{path}: no sampling rate; add a time column or an '# fs: ...' line, or pass fs=."
        )
    first = next(iter(rates.values()))
    if any(abs(r - first) > 1e-6 * first for r in rates.values()):
        said = ", ".join(f"{k} {v:g} Hz" for k, v in rates.items())
        raise FileFormatError(f"{path}: inconsistent sampling rates: {said}.")
    units = [u.strip() for u in meta["units"].split(",")] if "units" in meta else None
    if units is not None and len(units) == len(header) + 1:
        units = units[1:]  # the time column's unit
    return make_recording(path, values.T, first, header, units)


def write(path: Path, recording: Recording) -> None:
    """Write one recording with a time column, the rate and the units."""
    data = numpy_data(recording)
    if data.shape[0] != 1:
        raise ValueError(
            f"A CSV file holds one recording, got {data.shape[0]}; write each with "
            "recording.with_data(recording.data[i:i + 1])."
        )
    t = np.arange(data.shape[-1]) / recording.fs
    buf = io.StringIO()
    buf.write(f"# fs: {recording.fs!r}\n# units: s, {', '.join(recording.units)}\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["time", *recording.channels])
    writer.writerows(np.column_stack([t, data[0].T]).tolist())
    text = buf.getvalue()
    write_with(path, lambda tmp: tmp.write_text(text))
