"""Recordings with their metadata: data, sampling rate, channel names and units.

A lab arrives with files, and a file carries more than numbers: the rate it was sampled at
and what each channel is. :class:`Recording` keeps them together, so that a drive recorded
at 512 Hz is never fed to a rig running at 500 Hz without a word, and a response channel is
selected by its name rather than by its position. The estimators keep accepting plain
tensors; a :class:`Recording` passes wherever a signal tensor does through ``.data``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import torch
from torch import Tensor

from torchrr._checks import check_fs, check_signal

__all__ = ["Recording", "signal_data"]


def _names(values: Iterable[Any], what: str) -> tuple[str, ...]:
    out = tuple(values)
    bad = [v for v in out if not isinstance(v, str)]
    if bad:
        raise TypeError(f"{what} must be strings, got {bad[0]!r} ({type(bad[0]).__name__}).")
    return out


@dataclass(frozen=True)
class Recording:
    """Signals ``(B, C, m)`` sampled at ``fs`` Hz, with a name and a unit per channel.

    Args:
        data: the signals, batch-first: recordings, channels, samples; real float32 or
            float64, finite.
        fs: sampling rate in Hz.
        channels: one unique, non-empty name per channel.
        units: one unit per channel (``""`` when unknown); default all ``""``.

    Shape:
        - data: ``(B, C, m)``.

    Example:
        >>> rec = Recording(torch.zeros(1, 2, 100, dtype=torch.float64), 50.0, ("a", "b"))
        >>> rec.select("b").data.shape
        torch.Size([1, 1, 100])
    """

    data: Tensor
    fs: float
    channels: tuple[str, ...]
    units: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        check_signal(self.data, "data")
        if self.data.is_complex() or self.data.dtype not in (torch.float32, torch.float64):
            raise TypeError(
                f"Recording data must be float32 or float64, got {self.data.dtype}; convert "
                "with .to(torch.float64)."
            )
        object.__setattr__(self, "fs", check_fs(self.fs))
        channels = _names(self.channels, "channel names")
        n = self.data.shape[1]
        if len(channels) != n:
            raise ValueError(f"data has {n} channel(s) but {len(channels)} name(s) were given.")
        if any(not c for c in channels):
            raise ValueError("Channel names must not be empty.")
        dupes = sorted({c for c in channels if channels.count(c) > 1})
        if dupes:
            raise ValueError(f"Channel names must be unique; repeated: {', '.join(dupes)}.")
        units = _names(self.units, "units") or ("",) * n
        if len(units) != n:
            raise ValueError(f"data has {n} channel(s) but {len(units)} unit(s) were given.")
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "units", units)

    @property
    def n_samples(self) -> int:
        """Samples per recording, ``m``."""
        return self.data.shape[-1]

    @property
    def duration(self) -> float:
        """Seconds covered: ``m / fs``."""
        return self.n_samples / self.fs

    def select(self, names: str | Sequence[str]) -> Recording:
        """The channels ``names``, in that order.

        Raises:
            ValueError: for a name that is not a channel (the message lists the channels).
        """
        names = (names,) if isinstance(names, str) else tuple(names)
        missing = [n for n in names if n not in self.channels]
        if missing:
            raise ValueError(
                f"No channel {', '.join(map(repr, missing))}; channels: {', '.join(self.channels)}."
            )
        idx = [self.channels.index(n) for n in names]
        return replace(
            self,
            data=self.data[:, idx],
            channels=names,
            units=tuple(self.units[i] for i in idx),
        )

    def to(self, *args: Any, **kwargs: Any) -> Recording:
        """The recording with its data moved or converted as ``Tensor.to`` does."""
        return replace(self, data=self.data.to(*args, **kwargs))

    def with_data(self, data: Tensor) -> Recording:
        """The same rate and channels around new data (e.g. a reconstructed drive)."""
        return replace(self, data=data)

    def check_rate(self, fs: float, what: str = "the rig") -> Recording:
        """Refuse a recording at another rate than ``fs``: it is never resampled silently."""
        if not math.isclose(self.fs, float(fs), rel_tol=1e-9):
            raise ValueError(
                f"The recording is sampled at {self.fs:g} Hz but {what} runs at {float(fs):g} "
                "Hz; resample it explicitly (torchrr.signals.resample) if that is intended."
            )
        return self

    def check_responses(self, rig: Any) -> Recording:
        """Check a response recording against a rig: its rate and its sensors, in order."""
        self.check_rate(rig.fs)
        if self.channels != tuple(rig.sensors):
            raise ValueError(
                f"The recording's channels {self.channels} are not the rig's sensors "
                f"{tuple(rig.sensors)}; select them in the rig's order with "
                ".select(rig.sensors)."
            )
        return self

    def check_drives(self, rig: Any) -> Recording:
        """Check a drive recording against a rig: its rate and its actuator count."""
        self.check_rate(rig.fs)
        if len(self.channels) != int(rig.n_inputs):
            raise ValueError(
                f"The drive recording has {len(self.channels)} channel(s) but the rig takes "
                f"{rig.n_inputs} drive channel(s)."
            )
        return self


def signal_data(x: Any) -> Any:
    """The signal tensor of ``x``: a :class:`Recording`'s data, anything else unchanged."""
    return x.data if isinstance(x, Recording) else x
