"""Durability measures of a reproduced response against its target, per channel.

A durability test is accepted on measures beyond the MFFE of eq. 4.2: the RMS of the error,
the peaks and ranges, the power spectral density in the band that damages the part, the
shape agreement of the time histories (TRAC), and the fatigue damage. The pseudo-damage is
``D = sum_i n_i S_i**b`` over the rainflow cycles (counts ``n_i``, ranges ``S_i``) of an
S-N curve of Basquin slope ``b``; a ratio ``D(achieved) / D(target)`` of one reproduces the
target's damage on any part whose S-N curve has that slope. The cycles are counted by the
``rainflow`` package (the ASTM E1049-85 four-point method, half cycles counted as 0.5).

RMS values are taken of the mean-centred signals (eqs. 4.4-4.5), peaks and TRAC of the
signals as given. With a ``mask``, only the samples where it is True count; give a
contiguous scored region, since the rainflow count of a masked signal joins its pieces.
"""

from __future__ import annotations

import math

import numpy as np
import rainflow
import scipy.signal
import torch
from torch import Tensor

from torchrr._checks import check_positive, check_signal, check_signal_pair

__all__ = [
    "damage_ratio",
    "peak_ratio",
    "psd",
    "psd_error_db",
    "pseudo_damage",
    "range_ratio",
    "rms_error",
    "rms_ratio",
    "trac",
]


def _select(x: Tensor, mask: Tensor | None) -> Tensor:
    if mask is None:
        return x
    if not isinstance(mask, Tensor) or mask.dtype != torch.bool or mask.shape != x.shape[-1:]:
        got = tuple(mask.shape) if isinstance(mask, Tensor) else type(mask).__name__
        raise ValueError(f"mask must be a bool tensor of shape (m,) = ({x.shape[-1]},), got {got}.")
    if int(mask.sum()) < 2:
        raise ValueError("mask selects fewer than 2 samples; nothing to compare.")
    return x[..., mask.to(x.device)]


def _pair(z: Tensor, z_hat: Tensor, mask: Tensor | None) -> tuple[Tensor, Tensor]:
    check_signal_pair(z, z_hat)
    return _select(z, mask), _select(z_hat, mask)


def _nonzero(den: Tensor, what: str) -> Tensor:
    if bool((den == 0).any()):
        bad = torch.nonzero(den == 0).tolist()
        raise ValueError(
            f"The target's {what} is zero at (recording, channel) {bad[:5]}, so the ratio is "
            "undefined; drop those channels or compare another region."
        )
    return den


def _rms(x: Tensor) -> Tensor:
    return (x - x.mean(-1, keepdim=True)).square().mean(-1).sqrt()


def rms_error(z: Tensor, z_hat: Tensor, mask: Tensor | None = None) -> Tensor:
    """RMS of the error over the RMS of the target, in percent (both mean-centred).

    Shape:
        - z, z_hat: ``(B, C, m)``; mask: ``(m,)``.
        - output: ``(B, C)``.
    """
    z, z_hat = _pair(z, z_hat, mask)
    return 100.0 * _rms(z_hat - z) / _nonzero(_rms(z), "RMS")


def rms_ratio(z: Tensor, z_hat: Tensor, mask: Tensor | None = None) -> Tensor:
    """RMS of the achieved signal over the RMS of the target (both mean-centred).

    Shape:
        - z, z_hat: ``(B, C, m)``; mask: ``(m,)``.
        - output: ``(B, C)``.
    """
    z, z_hat = _pair(z, z_hat, mask)
    return _rms(z_hat) / _nonzero(_rms(z), "RMS")


def peak_ratio(z: Tensor, z_hat: Tensor, mask: Tensor | None = None) -> Tensor:
    """Largest ``|z_hat|`` over largest ``|z|``.

    Shape:
        - z, z_hat: ``(B, C, m)``; mask: ``(m,)``.
        - output: ``(B, C)``.
    """
    z, z_hat = _pair(z, z_hat, mask)
    return z_hat.abs().amax(-1) / _nonzero(z.abs().amax(-1), "peak")


def range_ratio(z: Tensor, z_hat: Tensor, mask: Tensor | None = None) -> Tensor:
    """Range ``max - min`` of ``z_hat`` over the range of ``z``.

    Shape:
        - z, z_hat: ``(B, C, m)``; mask: ``(m,)``.
        - output: ``(B, C)``.
    """
    z, z_hat = _pair(z, z_hat, mask)

    def span(x: Tensor) -> Tensor:
        return x.amax(-1) - x.amin(-1)

    return span(z_hat) / _nonzero(span(z), "range")


def trac(z: Tensor, z_hat: Tensor, mask: Tensor | None = None) -> Tensor:
    """Time-response assurance criterion ``(z . z_hat)^2 / ((z . z)(z_hat . z_hat))``.

    One for time histories equal up to a positive or negative scale, zero for orthogonal
    ones; it measures shape, not level (pair it with :func:`rms_ratio`).

    Shape:
        - z, z_hat: ``(B, C, m)``; mask: ``(m,)``.
        - output: ``(B, C)`` in ``[0, 1]``.
    """
    z, z_hat = _pair(z, z_hat, mask)
    den = _nonzero((z * z).sum(-1), "energy") * (z_hat * z_hat).sum(-1)
    out = (z * z_hat).sum(-1).square() / den
    return torch.where(den > 0, out, torch.zeros_like(out))


def psd(x: Tensor, fs: float, *, nperseg: int | None = None) -> tuple[Tensor, Tensor]:
    """One-sided Welch PSD of every channel (``scipy.signal.welch``, Hann, 50 % overlap).

    Args:
        x: signals.
        fs: sampling rate in Hz.
        nperseg: segment length; default ``min(256, m)``.

    Returns:
        ``(freqs, P)``: frequencies in Hz and the PSD in units^2/Hz.

    Shape:
        - x: ``(B, C, m)``.
        - freqs: ``(F,)``; P: ``(B, C, F)``.
    """
    check_signal(x, "x")
    fs = check_positive(fs, "fs")
    m = x.shape[-1]
    n = min(256, m) if nperseg is None else int(nperseg)
    if not 2 <= n <= m:
        raise ValueError(f"nperseg must be in [2, m] = [2, {m}], got {nperseg}.")
    f, p = scipy.signal.welch(x.detach().cpu().numpy(), fs=fs, nperseg=n, axis=-1)
    return torch.from_numpy(f), torch.from_numpy(p).to(x.dtype)


def psd_error_db(
    z: Tensor,
    z_hat: Tensor,
    fs: float,
    *,
    band: tuple[float, float] | None = None,
    mask: Tensor | None = None,
    nperseg: int | None = None,
) -> Tensor:
    """Mean absolute PSD error ``|10 log10(P_hat / P)|`` in dB over the frequency band.

    Args:
        z: targets.
        z_hat: achieved signals.
        fs: sampling rate in Hz.
        band: ``(low, high)`` in Hz, inclusive; default every Welch frequency above 0 Hz.
        mask: bool ``(m,)``, the compared samples.
        nperseg: Welch segment length (see :func:`psd`).

    Shape:
        - z, z_hat: ``(B, C, m)``.
        - output: ``(B, C)``.
    """
    z, z_hat = _pair(z, z_hat, mask)
    f, p = psd(z, fs, nperseg=nperseg)
    _, p_hat = psd(z_hat, fs, nperseg=nperseg)
    low, high = (0.0, math.inf) if band is None else band
    if not 0 <= low < high:
        raise ValueError(f"band must be (low, high) with 0 <= low < high Hz, got {band}.")
    keep = (f >= low) & (f <= high) & (f > 0)
    if not bool(keep.any()):
        raise ValueError(
            f"band {band} Hz holds no Welch frequency (resolution {float(f[1]):.3g} Hz up to "
            f"{float(f[-1]):.3g} Hz); widen the band or lengthen nperseg."
        )
    p, p_hat = p[..., keep], p_hat[..., keep]
    _nonzero(p.amin(-1), "PSD in the band")
    return (10.0 * torch.log10(p_hat / p)).abs().mean(-1)


def pseudo_damage(x: Tensor, b: float, mask: Tensor | None = None) -> Tensor:
    """Relative pseudo-damage ``sum_i n_i S_i**b`` of the rainflow cycles of each channel.

    Args:
        x: signals.
        b: Basquin slope of the S-N curve (e.g. 3 for welds, 5 to 8 for machined steel).
        mask: bool ``(m,)``, the counted samples.

    Shape:
        - x: ``(B, C, m)``; mask: ``(m,)``.
        - output: ``(B, C)`` float64.
    """
    check_signal(x, "x")
    b = check_positive(b, "b")
    x = _select(x, mask)
    series = x.detach().cpu().to(torch.float64).numpy()
    out = np.zeros(series.shape[:2])
    for i, j in np.ndindex(*out.shape):
        cycles = rainflow.count_cycles(series[i, j])
        out[i, j] = sum(n * s**b for s, n in cycles)
    return torch.from_numpy(out)


def damage_ratio(z: Tensor, z_hat: Tensor, b: float, mask: Tensor | None = None) -> Tensor:
    """Pseudo-damage of ``z_hat`` over that of ``z`` (one: the target's damage reproduced).

    Shape:
        - z, z_hat: ``(B, C, m)``; mask: ``(m,)``.
        - output: ``(B, C)`` float64.
    """
    _pair(z, z_hat, mask)
    return pseudo_damage(z_hat, b, mask) / _nonzero(pseudo_damage(z, b, mask), "pseudo-damage")
