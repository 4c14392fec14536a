"""RPC III time histories (``.rsp``, ``.drv``, ``.tim``, ``.rpc``), the files durability
controllers play and record.

Layout (MTS RPC III, binary):

- a header of ``NUM_HEADER_BLOCKS`` 512-byte blocks, each holding four 128-byte parameters:
  a 32-byte key and a 96-byte value, Latin-1 text padded with NUL bytes. The first three
  parameters are ``FORMAT``, ``NUM_HEADER_BLOCKS`` and ``NUM_PARAMS``; others used here are
  ``CHANNELS``, ``DELTA_T``, ``PTS_PER_FRAME``, ``PTS_PER_GROUP``, ``FRAMES``, ``DATA_TYPE``
  (``SHORT_INTEGER`` or ``FLOATING_POINT``), ``SCALE.CHAN_i``, ``DESC.CHAN_i``,
  ``UNITS.CHAN_i`` and, when present, ``SAMPLES``;
- the data in groups of ``PTS_PER_GROUP`` points: within a group, each channel's points in
  turn. Integer data are int16 counts times ``SCALE.CHAN_i``; floating data are float32
  (times the scale, usually 1). ``FORMAT`` ``BINARY_IEEE_BIG_END`` means big-endian, any
  other binary format little-endian.

Written files use one frame per group, the last group padded with the channel's last value
and ``SAMPLES`` giving the true length (as the ``rpc3-file`` package writes them). int16
files quantise each channel to ``max|x| / 32752`` (the full scale of 2^15 - 16 counts used
by that package), so they round-trip to half a count.
"""

from __future__ import annotations

import datetime
import math
from pathlib import Path

import numpy as np

from torchrr.io.common import FileFormatError, make_recording, numpy_data, write_with
from torchrr.recording import Recording

__all__ = ["INT_FULL_SCALE", "read", "read_header", "write"]

#: Largest int16 count written (2^15 - 16): headroom below the int16 limit.
INT_FULL_SCALE = 2**15 - 16
_BLOCK, _ENTRY = 512, 128
_REQUIRED = ("CHANNELS", "DELTA_T", "PTS_PER_GROUP", "FRAMES", "PTS_PER_FRAME")


def read_header(raw: bytes, path: Path) -> dict[str, str]:
    """The header parameters as text, checked against the counts it declares."""

    def entry(i: int) -> tuple[str, str]:
        chunk = raw[i * _ENTRY : (i + 1) * _ENTRY]
        if len(chunk) < _ENTRY:
            raise FileFormatError(f"{path}: the header ends inside parameter {i + 1}.")
        key = chunk[:32].decode("latin-1").strip("\0 ")
        return key, chunk[32:].decode("latin-1").strip("\0 ")

    first = [entry(i) for i in range(3)]
    if [k for k, _ in first] != ["FORMAT", "NUM_HEADER_BLOCKS", "NUM_PARAMS"]:
        raise FileFormatError(
            f"{path}: not an RPC III file (the first parameters are {[k for k, _ in first]}, "
            "expected FORMAT, NUM_HEADER_BLOCKS, NUM_PARAMS)."
        )
    n_blocks, n_params = (
        _int(first[1][1], "NUM_HEADER_BLOCKS", path),
        _int(first[2][1], "NUM_PARAMS", path),
    )
    if n_params > 4 * n_blocks or n_params < 3:
        raise FileFormatError(
            f"{path}: NUM_PARAMS={n_params} does not fit NUM_HEADER_BLOCKS={n_blocks}."
        )
    params = dict(entry(i) for i in range(n_params))
    params.pop("", None)
    missing = [k for k in _REQUIRED if k not in params]
    if missing:
        raise FileFormatError(f"{path}: header lacks {', '.join(missing)}.")
    if not params["FORMAT"].startswith("BINARY"):
        raise FileFormatError(f"{path}: FORMAT {params['FORMAT']!r} is not supported (binary).")
    return params


def _int(value: str, key: str, path: Path) -> int:
    try:
        out = int(float(value))
    except ValueError:
        raise FileFormatError(f"{path}: {key} is not a number: {value!r}.") from None
    if out < 0:
        raise FileFormatError(f"{path}: {key} must be >= 0, got {out}.")
    return out


def _samples(raw: bytes, offset: int, params: dict[str, str], dtype: np.dtype, path: Path):
    """Channel-major samples ``(C, points)`` from the grouped data section."""
    c = _int(params["CHANNELS"], "CHANNELS", path)
    ppg = _int(params["PTS_PER_GROUP"], "PTS_PER_GROUP", path)
    points = _int(params["FRAMES"], "FRAMES", path) * _int(
        params["PTS_PER_FRAME"], "PTS_PER_FRAME", path
    )
    if c < 1 or ppg < 1:
        raise FileFormatError(f"{path}: CHANNELS and PTS_PER_GROUP must be >= 1.")
    flat = np.frombuffer(raw, dtype=dtype, offset=offset)
    groups, last = divmod(points, ppg)
    full = groups * c * ppg
    if flat.size < full + c * last:
        raise FileFormatError(
            f"{path}: the data section holds {flat.size} values, fewer than the header's "
            f"{c} channel(s) x {points} points."
        )
    out = flat[:full].reshape(groups, c, ppg).transpose(1, 0, 2).reshape(c, groups * ppg)
    if last:
        tail_len = ppg if flat.size >= full + c * ppg else last
        tail = flat[full : full + c * tail_len].reshape(c, tail_len)[:, :last]
        out = np.concatenate([out, tail], axis=1)
    return out


def read(path: Path) -> Recording:
    """Read an RPC III time history as a float64 recording (scales applied)."""
    raw = path.read_bytes()
    params = read_header(raw, path)
    offset = _int(params["NUM_HEADER_BLOCKS"], "NUM_HEADER_BLOCKS", path) * _BLOCK
    order = ">" if params["FORMAT"] == "BINARY_IEEE_BIG_END" else "<"
    floating = params.get("DATA_TYPE", "SHORT_INTEGER") == "FLOATING_POINT"
    dtype = np.dtype(f"{order}f4" if floating else f"{order}i2")
    counts = _samples(raw, offset, params, dtype, path)
    c = counts.shape[0]
    try:
        scale = np.array([float(params.get(f"SCALE.CHAN_{i}", 1.0)) for i in range(1, c + 1)])
        dt = float(params["DELTA_T"])
    except ValueError as err:
        raise FileFormatError(f"{path}: a scale or DELTA_T is not a number ({err}).") from None
    if not dt > 0:
        raise FileFormatError(f"{path}: DELTA_T must be > 0, got {dt}.")
    data = counts.astype(np.float64) * scale[:, None]
    if "SAMPLES" in params:
        data = data[:, : _int(params["SAMPLES"], "SAMPLES", path)]
    names = [params.get(f"DESC.CHAN_{i}", f"chan_{i}") for i in range(1, c + 1)]
    units = [params.get(f"UNITS.CHAN_{i}", "") for i in range(1, c + 1)]
    return make_recording(path, data, 1.0 / dt, names, units)


def _header(recording: Recording, data: np.ndarray, floating: bool, ppg: int) -> list:
    c, m = data.shape
    params: list[tuple[str, object]] = [
        ("DATA_TYPE", "FLOATING_POINT" if floating else "SHORT_INTEGER"),
        ("FILE_TYPE", "TIME_HISTORY"),
        ("DATE", datetime.datetime.now(tz=datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S")),
        ("OPERATION", "torchrr"),
        ("CHANNELS", c),
        ("TIME_TYPE", "DRIVE"),
        ("DELTA_T", repr(1.0 / recording.fs)),
        ("PTS_PER_FRAME", ppg),
        ("PTS_PER_GROUP", ppg),
        ("FRAMES", math.ceil(m / ppg)),
        ("SAMPLES", m),
        ("INT_FULL_SCALE", INT_FULL_SCALE),
        ("REPEATS", 1),
        ("PARTITIONS", 1),
        ("PART.CHAN_1", 1),
        ("PART.NCHAN_1", c),
    ]
    for i in range(c):
        peak = float(np.abs(data[i]).max())
        scale = 1.0 if floating or peak == 0 else peak / INT_FULL_SCALE
        params += [
            (f"DESC.CHAN_{i + 1}", recording.channels[i]),
            (f"UNITS.CHAN_{i + 1}", recording.units[i]),
            (f"SCALE.CHAN_{i + 1}", repr(scale)),
            (f"LOWER_LIMIT.CHAN_{i + 1}", repr(float(data[i].min()))),
            (f"UPPER_LIMIT.CHAN_{i + 1}", repr(float(data[i].max()))),
            (f"MAP.CHAN_{i + 1}", i + 1),
        ]
    n = len(params) + 3
    blocks = math.ceil(n / 4)
    return [("FORMAT", "BINARY"), ("NUM_HEADER_BLOCKS", blocks), ("NUM_PARAMS", n), *params]


def _encode(params: list) -> bytes:
    out = bytearray()
    for key, value in params:
        k, v = str(key).encode("latin-1"), str(value).encode("latin-1")
        if len(k) > 32 or len(v) > 96:
            raise ValueError(
                f"RPC III keys hold 32 and values 96 characters; {key!r} = {value!r} is longer."
            )
        out += k.ljust(32, b"\0") + v.ljust(96, b"\0")
    return bytes(out.ljust(math.ceil(len(out) / _BLOCK) * _BLOCK, b"\0"))


def write(
    path: Path, recording: Recording, *, datatype: str = "int", pts_per_group: int = 1024
) -> None:
    """Write one recording as an RPC III time history.

    Args:
        path: the file.
        recording: one recording ``(1, C, m)``.
        datatype: ``"int"`` (int16 counts with a per-channel scale, what controllers play)
            or ``"float"`` (float32).
        pts_per_group: points per group (and frame), a power of two.
    """
    if datatype not in ("int", "float"):
        raise ValueError(f"datatype must be 'int' or 'float', got {datatype!r}.")
    if pts_per_group < 1 or pts_per_group & (pts_per_group - 1):
        raise ValueError(f"pts_per_group must be a power of two, got {pts_per_group}.")
    data = numpy_data(recording)
    if data.shape[0] != 1:
        raise ValueError(f"An RPC III file holds one recording, got {data.shape[0]}.")
    data = data[0]
    floating = datatype == "float"
    params = _header(recording, data, floating, pts_per_group)
    c, m = data.shape
    padded = np.concatenate([data, np.repeat(data[:, -1:], (-m) % pts_per_group, axis=1)], axis=1)
    if floating:
        body = padded.astype("<f4")
    else:
        scales = np.array([float(v) for k, v in params if str(k).startswith("SCALE.CHAN_")])
        body = np.clip(np.round(padded / scales[:, None]), -INT_FULL_SCALE, INT_FULL_SCALE)
        body = body.astype("<i2")
    grouped = body.reshape(c, -1, pts_per_group).transpose(1, 0, 2)
    payload = _encode(params) + grouped.tobytes()
    write_with(path, lambda tmp: tmp.write_bytes(payload))
