"""Deterministic test signals: the linear sweep of eq. 2.7 and a (ramped) step."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torchrr._checks import (
    check_choice,
    check_duration,
    check_fs,
    check_int,
    check_positive,
    check_real,
)

from ._common import check_dtype, finish, time_grid

SWEEP_METHODS = ("dissertation", "linear")


def sweep(
    duration: float,
    fs: float,
    *,
    f0: float = 0.1,
    f1: float = 6.0,
    amplitude: float = 0.04,
    method: str = "dissertation",
    batch: int = 1,
    dtype: torch.dtype = torch.float64,
    device: torch.device | str | None = None,
) -> Tensor:
    r"""Sinusoidal linear frequency sweep (eq. 2.7).

    With ``method="dissertation"`` this is eq. 2.7 as written,
    :math:`u(t) = A \sin(2\pi (f_0 + \frac{f_1 - f_0}{T} t) t)` with ``T = duration``.
    Its instantaneous frequency, the phase rate over :math:`2\pi`, is
    :math:`f_0 + 2 (f_1 - f_0) t / T`, so it reaches :math:`2 f_1 - f_0` at ``t = T``.
    ``method="linear"`` uses the phase :math:`2\pi (f_0 t + \frac{f_1 - f_0}{2T} t^2)`
    instead, whose frequency runs from ``f0`` to exactly ``f1`` (``scipy.signal.chirp``
    with ``method="linear"``, as a sine). ``f1 < f0`` sweeps downwards.

    The defaults (0.1 to 6 Hz, 0.04 m) are those of section 2.1.1, which uses a 50 s
    sweep. Being deterministic, the sweep takes no random generator; ``batch`` copies it.

    Args:
        duration: sweep time ``T`` in seconds; ``m = round(duration * fs) >= 2`` samples at
            ``t_k = k / fs``.
        fs: sampling rate in Hz, ``> 0``.
        f0: start frequency in Hz, ``>= 0``.
        f1: end frequency parameter in Hz, ``>= 0`` (see ``method``).
        amplitude: :math:`A`, in the drive's unit (m).
        method: ``"dissertation"`` (eq. 2.7) or ``"linear"``.
        batch: number of identical copies.
        dtype: real floating output dtype.
        device: output device.

    Returns:
        The sweep.

    Raises:
        ValueError: when the highest instantaneous frequency reaches ``fs / 2`` (it would
            alias).

    Shape:
        - Output: :math:`(B, 1, m)` with ``B = batch``.
    """
    fs = check_fs(fs)
    m = check_duration(duration, fs)
    f0 = check_positive(f0, "f0", allow_zero=True)
    f1 = check_positive(f1, "f1", allow_zero=True)
    amplitude = check_real(amplitude, "amplitude")
    method = check_choice(method, "sweep method", SWEEP_METHODS)
    batch = check_int(batch, "batch", minimum=1)
    dtype = check_dtype(dtype)
    t = time_grid(m, fs)
    big_t = float(duration)
    if method == "dissertation":
        peak = max(f0, abs(2 * f1 - f0))
        phase = 2 * math.pi * (f0 + (f1 - f0) / big_t * t) * t
    else:
        peak = max(f0, f1)
        phase = 2 * math.pi * (f0 * t + (f1 - f0) / (2 * big_t) * t**2)
    if peak >= fs / 2:
        raise ValueError(
            f"The {method!r} sweep reaches {peak:g} Hz, at or above the Nyquist rate "
            f"{fs / 2:g} Hz; raise fs or lower f1."
        )
    u = (amplitude * torch.sin(phase)).expand(batch, m)
    return finish(u, dtype, device)


def step(
    duration: float,
    fs: float,
    *,
    amplitude: float = 0.05,
    onset: float = 0.1,
    max_rate: float | None = None,
    batch: int = 1,
    dtype: torch.dtype = torch.float64,
    device: torch.device | str | None = None,
) -> Tensor:
    r"""Step of ``amplitude`` at time ``onset``, optionally ramped at ``max_rate``.

    ``u(t) = 0`` for ``t < onset`` and ``amplitude`` from ``onset`` on. A step test finds
    the largest time constant, which sets the APRBS hold time (section 4.1.1). Since an
    actuator cannot jump, ``max_rate`` (units/s) turns the step into a ramp that starts at
    ``onset`` and reaches ``amplitude`` after ``|amplitude| / max_rate`` seconds, as the
    APRBS steps do. The default onset leaves the drive at rest for the first 0.1 s.

    Args:
        duration: record length in seconds; ``m = round(duration * fs) >= 2`` samples at
            ``t_k = k / fs``.
        fs: sampling rate in Hz, ``> 0``.
        amplitude: final value (m).
        onset: step time in seconds, ``0 <= onset < duration``.
        max_rate: ramp slope limit, ``> 0``, or ``None`` for an ideal step.
        batch: number of identical copies.
        dtype: real floating output dtype.
        device: output device.

    Returns:
        The step.

    Shape:
        - Output: :math:`(B, 1, m)` with ``B = batch``.
    """
    fs = check_fs(fs)
    m = check_duration(duration, fs)
    amplitude = check_real(amplitude, "amplitude")
    onset = check_positive(onset, "onset", allow_zero=True)
    batch = check_int(batch, "batch", minimum=1)
    dtype = check_dtype(dtype)
    if onset >= duration:
        raise ValueError(f"onset must be < duration={duration} s, got onset={onset} s.")
    t = time_grid(m, fs)
    if max_rate is None:
        shape = (t >= onset).to(torch.float64)
    else:
        max_rate = check_positive(max_rate, "max_rate")
        rise = abs(amplitude) / max_rate
        shape = ((t - onset) / rise).clamp(0.0, 1.0) if rise > 0 else (t >= onset).double()
    u = (amplitude * shape).expand(batch, m)
    return finish(u, dtype, device)
