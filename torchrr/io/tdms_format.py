"""NI TDMS files (LabVIEW, NI DAQ): one group of channels sampled together. Needs the
``tdms`` extra (npTDMS, LGPL, so not a core dependency).

Read: the channels of ``group`` (default: the first group that has channels), each with a
``wf_increment`` (the sample step, in seconds, as NI writes it) or the group's or file's
``fs`` property; names from the channel names and units from ``unit_string``. Channels of
unequal lengths or rates are refused. Write: one group ``recording`` with ``wf_increment``
and ``unit_string`` per channel. A TDMS file holds one recording.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from torchrr.io.common import FileFormatError, make_recording, numpy_data, write_with
from torchrr.recording import Recording


def nptdms() -> Any:
    """The npTDMS module, or an ImportError that names the extra to install."""
    try:
        import nptdms as module
    except ImportError:
        raise ImportError("TDMS files need npTDMS: pip install 'torchrr[tdms]'.") from None
    return module


def _rate(channel: Any, group: Any, path: Path) -> float:
    step = channel.properties.get("wf_increment")
    if step is not None:
        if not float(step) > 0:
            raise FileFormatError(f"{path}: channel {channel.name!r} has wf_increment {step}.")
        return 1.0 / float(step)
    if "fs" in group.properties:
        return float(group.properties["fs"])
    raise FileFormatError(f"{path}: channel {channel.name!r} has no wf_increment and no fs.")


def read(path: Path, *, group: str | None = None) -> Recording:
    """Read the channels of one group."""
    try:
        f = nptdms().TdmsFile.read(path)
    except (OSError, ValueError, KeyError) as err:
        raise FileFormatError(f"{path}: not a readable TDMS file ({err}).") from None
    groups = [g for g in f.groups() if g.channels()]
    if not groups:
        raise FileFormatError(f"{path}: no group with channels.")
    names = [g.name for g in groups]
    if group is not None and group not in names:
        raise FileFormatError(f"{path}: no group {group!r}; groups: {', '.join(names)}.")
    g = groups[names.index(group)] if group is not None else groups[0]
    channels = g.channels()
    rates = {round(_rate(c, g, path), 9) for c in channels}
    lengths = {len(c) for c in channels}
    if len(rates) > 1 or len(lengths) > 1:
        raise FileFormatError(
            f"{path}: the channels of group {g.name!r} differ in rate {sorted(rates)} Hz or "
            f"length {sorted(lengths)}; a recording needs one of each."
        )
    data = np.stack([np.asarray(c[:], dtype=np.float64) for c in channels])
    units = [str(c.properties.get("unit_string", "")) for c in channels]
    return make_recording(path, data, rates.pop(), [c.name for c in channels], units)


def write(path: Path, recording: Recording) -> None:
    """Write one recording as group ``recording``."""
    module = nptdms()
    data = numpy_data(recording)
    if data.shape[0] != 1:
        raise ValueError(f"A TDMS file holds one recording here, got {data.shape[0]}.")
    objects = [
        module.ChannelObject(
            "recording",
            name,
            data[0, i],
            properties={"wf_increment": 1.0 / recording.fs, "unit_string": unit},
        )
        for i, (name, unit) in enumerate(zip(recording.channels, recording.units))
    ]

    def save(tmp: Path) -> None:
        with module.TdmsWriter(tmp) as writer:
            writer.write_segment([module.GroupObject("recording"), *objects])

    write_with(path, save)
