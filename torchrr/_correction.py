"""What a drive correction needs, shared by :mod:`torchrr.iterate` and :mod:`torchrr.refine`:
the input checks, the correction window and the band limitation of an error."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor

import torchrr._checks as _checks
from torchrr.limits import DriveLimits
from torchrr.rig import check_rig

__all__ = ["band_limit", "check_band", "check_start", "correction_window"]


def correction_window(mask: Tensor | None, m: int, taper: int, *, dtype: Any = None) -> Tensor:
    """Weights of the correction: one on the scored samples, a raised cosine beyond them.

    Args:
        mask: bool ``(m,)``, the scored samples; ``None`` scores every sample (all ones).
        m: signal length.
        taper: samples over which the weight falls from one to zero outside the mask.
        dtype: the weights' dtype (default float64).

    Shape:
        ``(m,)``.
    """
    dtype = torch.float64 if dtype is None else dtype
    if mask is None:
        return torch.ones(m, dtype=dtype)
    keep = mask.detach().cpu().numpy().astype(bool)
    t = np.arange(m, dtype=np.float64)
    before = np.maximum.accumulate(np.where(keep, t, -np.inf))
    after = np.minimum.accumulate(np.where(keep, t, np.inf)[::-1])[::-1]
    dist = np.minimum(t - before, after - t)
    w = np.where(dist <= taper, 0.5 + 0.5 * np.cos(np.pi * dist / (taper + 1)), 0.0)
    return torch.from_numpy(np.where(dist == 0, 1.0, w)).to(dtype)


def band_limit(x: Tensor, fs: float, band: tuple[float, float]) -> Tensor:
    """Zero-phase band limitation by FFT, with raised-cosine edges a quarter of a band wide.

    Weights are one on ``[low, high]`` Hz, fall to zero over ``high / 4`` above ``high`` and
    over ``low / 4`` below ``low`` (no lower edge when ``low == 0``; the mean is kept then).

    Shape:
        ``(B, C, m) -> (B, C, m)``.
    """
    low, high = band
    f = torch.fft.rfftfreq(x.shape[-1], 1.0 / fs, dtype=torch.float64)

    def edge(d: Tensor, width: float) -> Tensor:
        return torch.where(d <= 0, 1.0, 0.5 + 0.5 * torch.cos(torch.pi * (d / width).clamp(max=1)))

    w = edge(f - high, high / 4)
    if low > 0:
        w = w * edge(low - f, low / 4)
    spec = torch.fft.rfft(x, dim=-1) * w.to(x.device)
    return torch.fft.irfft(spec, n=x.shape[-1], dim=-1).to(x.dtype)


def check_band(band: Any, fs: float) -> tuple[float, float] | None:
    """``band`` as ``(low, high)`` Hz with ``0 <= low < high``, or ``None``."""
    if band is None:
        return None
    if not isinstance(band, (tuple, list)) or len(band) != 2:
        raise ValueError(f"band must be (low, high) in Hz or None, got {band!r}.")
    low = _checks.check_positive(band[0], "band low", allow_zero=True)
    high = _checks.check_positive(band[1], "band high")
    if not low < high:
        raise ValueError(f"band must have low < high, got {band}.")
    return low, high


def check_start(
    rig: Any, z_target: Tensor, u0: Tensor | None, mask: Tensor | None, limits: Any
) -> None:
    """Check the inputs of a drive correction: the rig, the target, the start drive (if
    any), the scored-sample mask and the limits (shared with :mod:`torchrr.refine`)."""
    check_rig(rig)
    _checks.check_signal(z_target, "z_target", channels=len(rig.sensors))
    if u0 is not None:
        _checks.check_signal(u0, "u0", channels=rig.n_inputs)
        if u0.shape[0] != z_target.shape[0] or u0.shape[-1] != z_target.shape[-1]:
            raise ValueError(
                f"u0 has shape {tuple(u0.shape)} but z_target {tuple(z_target.shape)}; give "
                "one drive (B, q, m) per target recording, sampled at the same instants."
            )
    m = z_target.shape[-1]
    if mask is not None and (
        not isinstance(mask, Tensor) or mask.dtype != torch.bool or mask.shape != (m,)
    ):
        got = f"{mask.dtype} {tuple(mask.shape)}" if isinstance(mask, Tensor) else type(mask)
        raise ValueError(f"mask must be a bool tensor of shape ({m},), got {got}.")
    if limits is not None and not isinstance(limits, DriveLimits):
        raise TypeError(f"limits must be DriveLimits or None, got {type(limits).__name__}.")
