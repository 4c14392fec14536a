"""Reconstruction error measures."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torchrr._checks import check_choice, check_signal, check_signal_pair

__all__ = ["constant_channels", "mffe"]

_UNDEFINED = ("raise", "nan")


def mffe(
    z: Tensor, z_hat: Tensor, mask: Tensor | None = None, *, undefined: str = "raise"
) -> Tensor:
    """Mean Fit Function Error in percent, per recording and channel (eq. 4.2).

    Both signals are first mean-centred per channel (eqs. 4.4-4.5), then
    ``MFFE = 100 * sum |z0 - z0_hat| / sum |z0|`` over the samples (eqs. 4.2-4.3). With a
    ``mask``, only the samples where it is ``True`` count, in the means as well as in the sums,
    so dead time (section 4.1.4) or samples that no window covers can be excluded.

    The MFFE of a reference channel that is constant over the scored samples (up to
    rounding, see :func:`constant_channels`) is undefined: its centred sum ``sum |z0|`` is
    zero, and any rounding left in it would give an arbitrary number. Such channels raise
    (the default) or, with ``undefined="nan"``, score NaN while the others are scored.

    Args:
        z: Reference (true) signals.
        z_hat: Reconstructed signals, same shape, dtype and device as ``z``.
        mask: Optional boolean mask of the samples to score, ``(m,)`` or broadcastable to
            ``(B, C, m)``.
        undefined: ``"raise"`` or ``"nan"``: what a constant reference channel gives.

    Returns:
        MFFE in percent; ``0`` is a perfect fit up to a constant offset.

    Shape:
        - z, z_hat: ``(B, C, m)``: recordings, channels, samples.
        - mask: ``(m,)`` or broadcastable to ``(B, C, m)``.
        - output: ``(B, C)``.

    Raises:
        ValueError: for shape mismatch, NaN/Inf, a mask that selects no sample of some
            channel, or (with ``undefined="raise"``) a reference channel that is constant
            over the scored samples.
        TypeError: for a mask that is not boolean, or mixed dtypes.

    Example:
        >>> z = torch.randn(2, 3, 100, dtype=torch.float64)
        >>> mffe(z, 0.9 * z).shape
        torch.Size([2, 3])
    """
    check_signal_pair(z, z_hat)
    check_choice(undefined, "undefined", _UNDEFINED)
    w = _weights(mask, z)
    z0, den = _centred(z, w)
    z0_hat, _ = _centred(z_hat, w)
    num = ((z0 - z0_hat).abs() * w).sum(dim=-1)
    bad = _is_constant(z, den, w)
    if undefined == "raise" and bool(bad.any()):
        idx = torch.nonzero(bad).tolist()
        raise ValueError(
            "MFFE is undefined for a reference that is constant over the scored samples "
            f"(sum |z - mean(z)| = 0 up to rounding) at (recording, channel) {idx[:5]}; drop "
            "those channels, score another region, or pass undefined='nan'."
        )
    err = 100.0 * num / torch.where(bad, torch.ones_like(den), den)
    return err.masked_fill(bad, math.nan)


def constant_channels(z: Tensor, mask: Tensor | None = None) -> Tensor:
    """Which reference channels are constant over the scored samples, up to rounding.

    A channel is constant when its centred sum ``sum |z - mean(z)|`` is at most
    ``10 * eps`` times ``sum |z|`` over the scored samples (``eps`` of the dtype): what is
    left after centring is then rounding of the mean, so the test does not depend on the
    signal's scale, and an all-zero channel is constant. Its MFFE is undefined.

    Shape:
        - z: ``(B, C, m)``; mask: ``(m,)`` or broadcastable to ``(B, C, m)``.
        - output: ``(B, C)`` bool.
    """
    check_signal(z, "z")
    w = _weights(mask, z)
    _, den = _centred(z, w)
    return _is_constant(z, den, w)


def _weights(mask: Tensor | None, z: Tensor) -> Tensor:
    """The mask as weights ``(B, C, m)`` (ones without a mask), checked."""
    if mask is None:
        return torch.ones_like(z)
    if not isinstance(mask, Tensor) or mask.dtype != torch.bool:
        got = mask.dtype if isinstance(mask, Tensor) else type(mask).__name__
        raise TypeError(f"mask must be a bool tensor (True = scored sample), got {got}.")
    try:
        mask = torch.broadcast_to(mask.to(z.device), z.shape)
    except RuntimeError as err:
        raise ValueError(
            f"mask of shape {tuple(mask.shape)} does not broadcast to z's shape "
            f"{tuple(z.shape)}; use shape (m,) = ({z.shape[-1]},) or (B, C, m)."
        ) from err
    w = mask.to(z.dtype)
    if bool((w.sum(dim=-1) == 0).any()):
        raise ValueError("mask selects no sample for some recording/channel; nothing to score.")
    return w


def _centred(z: Tensor, w: Tensor) -> tuple[Tensor, Tensor]:
    """``z`` minus its mean over the weighted samples, and the weighted ``sum |z0|``."""
    z0 = z - (z * w).sum(dim=-1, keepdim=True) / w.sum(dim=-1, keepdim=True)
    return z0, (z0.abs() * w).sum(dim=-1)


def _is_constant(z: Tensor, den: Tensor, w: Tensor) -> Tensor:
    return den <= 10.0 * torch.finfo(z.dtype).eps * (z.abs() * w).sum(dim=-1)
