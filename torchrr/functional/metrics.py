"""Reconstruction error measures."""

from __future__ import annotations

import torch
from torch import Tensor

from torchrr._checks import check_same_dtype_device, check_signal

__all__ = ["mffe"]


def mffe(z: Tensor, z_hat: Tensor, mask: Tensor | None = None) -> Tensor:
    """Mean Fit Function Error in percent, per recording and channel (eq. 4.2).

    Both signals are first mean-centred per channel (eqs. 4.4-4.5), then
    ``MFFE = 100 * sum |z0 - z0_hat| / sum |z0|`` over the samples (eqs. 4.2-4.3). With a
    ``mask``, only the samples where it is ``True`` count, in the means as well as in the sums,
    so dead time (section 4.1.4) or samples that no window covers can be excluded.

    Args:
        z: Reference (true) signals.
        z_hat: Reconstructed signals, same shape, dtype and device as ``z``.
        mask: Optional boolean mask of the samples to score, ``(m,)`` or broadcastable to
            ``(B, C, m)``.

    Returns:
        MFFE in percent; ``0`` is a perfect fit up to a constant offset.

    Shape:
        - z, z_hat: ``(B, C, m)``: recordings, channels, samples.
        - mask: ``(m,)`` or broadcastable to ``(B, C, m)``.
        - output: ``(B, C)``.

    Raises:
        ValueError: for shape mismatch, NaN/Inf, a mask that selects no sample of some
            channel, or a reference channel that is constant over the scored samples (its
            centred sum ``sum |z0|`` is zero, so the MFFE is undefined).
        TypeError: for a mask that is not boolean, or mixed dtypes.

    Example:
        >>> z = torch.randn(2, 3, 100, dtype=torch.float64)
        >>> mffe(z, 0.9 * z).shape
        torch.Size([2, 3])
    """
    check_signal(z, "z")
    check_signal(z_hat, "z_hat")
    if z.shape != z_hat.shape:
        raise ValueError(
            f"z and z_hat must have the same shape (B, C, m), got {tuple(z.shape)} and "
            f"{tuple(z_hat.shape)}."
        )
    check_same_dtype_device(("z", z), ("z_hat", z_hat))
    if mask is None:
        z0 = z - z.mean(dim=-1, keepdim=True)
        z0_hat = z_hat - z_hat.mean(dim=-1, keepdim=True)
        num = (z0 - z0_hat).abs().sum(dim=-1)
        den = z0.abs().sum(dim=-1)
    else:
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
        count = w.sum(dim=-1, keepdim=True)
        if bool((count == 0).any()):
            raise ValueError("mask selects no sample for some recording/channel; nothing to score.")
        z0 = z - (z * w).sum(dim=-1, keepdim=True) / count
        z0_hat = z_hat - (z_hat * w).sum(dim=-1, keepdim=True) / count
        num = ((z0 - z0_hat).abs() * w).sum(dim=-1)
        den = (z0.abs() * w).sum(dim=-1)
    if bool((den == 0).any()):
        bad = torch.nonzero(den == 0).tolist()
        raise ValueError(
            "MFFE is undefined for a reference that is constant over the scored samples "
            f"(sum |z - mean(z)| = 0) at (recording, channel) {bad[:5]}; drop those channels "
            "or score another region."
        )
    return 100.0 * num / den
