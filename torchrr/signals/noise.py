"""Measurement noise scaled to each channel (dissertation eq. 5.25)."""

from __future__ import annotations

import torch
from torch import Tensor

from torchrr._checks import check_positive, check_signal

from ._common import make_generator


def add_noise(
    z: Tensor,
    percent: float,
    *,
    generator: torch.Generator | None = None,
    seed: int | None = None,
    mask: Tensor | None = None,
) -> Tensor:
    r"""Add zero-mean Gaussian noise of ``percent`` % of each channel's standard deviation.

    Eq. 5.25: :math:`z_{o,\mathrm{noisy}} = z_o + \mathcal{N}(0, \eta^2 \sigma_{z_o}^2)`
    with :math:`\eta` = ``percent / 100``. :math:`\sigma_{z_o}` is the (population)
    standard deviation over time of channel ``o`` of each recording, so every recording
    and channel gets noise in proportion to its own scale. ``z`` is not modified.

    A record padded with rest (section 4.1.4) has a smaller deviation than its scored
    samples; ``mask`` takes the deviation over the samples it selects instead. The noise is
    drawn over every sample either way, and the same generator state gives the same draw,
    only scaled differently.

    Args:
        z: batch-first responses, finite and real.
        percent: noise level :math:`\eta_\%` in percent, ``>= 0`` (e.g. 2, 5 or 20).
        generator: random source; it is advanced. Its device is where the noise is drawn.
        seed: seed for a fresh CPU generator when ``generator`` is ``None``; with neither,
            torch's global generator is used. Passing both raises ``ValueError``.
        mask: boolean, ``(m,)``: the samples whose deviation sets the scale (e.g. the
            scored samples, without the dead time); all samples when ``None``.

    Returns:
        The noisy responses, in the dtype and device of ``z``.

    Shape:
        - z: :math:`(B, C, m)`; mask: :math:`(m,)`; output: :math:`(B, C, m)`.

    Raises:
        ValueError: for NaN/Inf, a negative or infinite ``percent``, or a mask of another
            length or that selects no sample.
        TypeError: for a complex or integer ``z``, or a mask that is not a boolean tensor.
    """
    check_signal(z, "z")
    if z.is_complex():
        raise TypeError(f"z must be real, got dtype {z.dtype}.")
    percent = check_positive(percent, "percent", allow_zero=True)
    gen = make_generator(generator, seed)
    scaled_on = z if mask is None else z[..., _checked_mask(mask, z.shape[-1]).to(z.device)]
    sigma = scaled_on.std(dim=-1, keepdim=True, correction=0)
    noise = torch.randn(z.shape, generator=gen, dtype=z.dtype, device=gen.device).to(z.device)
    return z + (percent / 100.0) * sigma * noise


def _checked_mask(mask: Tensor, length: int) -> Tensor:
    if not isinstance(mask, Tensor) or mask.dtype != torch.bool:
        kind = mask.dtype if isinstance(mask, Tensor) else type(mask).__name__
        raise TypeError(f"mask must be a boolean tensor, got {kind}.")
    if mask.shape != (length,):
        raise ValueError(
            f"mask must have shape ({length},), one flag per sample; got {tuple(mask.shape)}."
        )
    if not bool(mask.any()):
        raise ValueError("mask selects no sample; the noise's deviation would be undefined.")
    return mask
