"""Anti-aliased sample-rate conversion via scipy's polyphase filter."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import scipy.signal
import torch
from torch import Tensor

from torchrr._checks import check_fs, check_int, check_signal


def rational_ratio(fs_in: float, fs_out: float, max_denominator: int = 1000) -> tuple[int, int]:
    """``(up, down)`` with ``up / down == fs_out / fs_in``, the smallest that fit.

    Raises ``ValueError`` when no fraction with ``down <= max_denominator`` matches the
    ratio to a relative 1e-9, rather than resampling to a slightly different rate.
    """
    fs_in = check_fs(fs_in, "fs_in")
    fs_out = check_fs(fs_out, "fs_out")
    exact = Fraction(fs_out) / Fraction(fs_in)
    ratio = exact.limit_denominator(max_denominator)
    if abs(ratio - exact) > 1e-9 * exact:
        raise ValueError(
            f"fs_out / fs_in = {float(exact)!r} has no fraction with a denominator <= "
            f"{max_denominator} (best {ratio}); raise max_denominator or round the rates."
        )
    return ratio.numerator, ratio.denominator


def resample(
    x: Tensor,
    fs_in: float,
    fs_out: float,
    *,
    max_denominator: int = 1000,
    padtype: str = "line",
) -> Tensor:
    r"""Resample signals from ``fs_in`` to ``fs_out`` Hz with an anti-aliasing filter.

    Uses ``scipy.signal.resample_poly`` with ``up / down`` = ``fs_out / fs_in`` as a
    reduced fraction (``fractions.Fraction.limit_denominator``): upsample by ``up``,
    low-pass with a Kaiser-windowed FIR at the lower of the two Nyquist rates, and
    downsample by ``down``. Content above ``min(fs_in, fs_out) / 2`` is removed rather than
    aliased. ``padtype="line"`` assumes the signal continues the straight line through its
    end samples, which avoids the edge ringing that zero padding gives a drive that does
    not end at 0; any ``padtype`` of ``resample_poly`` is accepted.

    The computation runs in float64 numpy on the CPU and is not differentiable; the result
    is cast back to the dtype and device of ``x``. Equal rates return a copy.

    Args:
        x: batch-first signals, finite and real.
        fs_in: input sampling rate in Hz, ``> 0``.
        fs_out: output sampling rate in Hz, ``> 0``.
        max_denominator: largest ``down`` tried for the rational ratio.
        padtype: edge assumption passed to ``scipy.signal.resample_poly``.

    Returns:
        The resampled signals.

    Shape:
        - x: :math:`(B, C, m)`.
        - Output: :math:`(B, C, \lceil m \cdot up / down \rceil)`; a record of
          ``round(T * fs_in)`` samples maps to ``round(T * fs_out)`` whenever both are
          exact (e.g. 26.3 s at 350 Hz to 1000 Hz: 9205 to 26300).

    Example:
        >>> y = resample(torch.zeros(1, 2, 9205, dtype=torch.float64), 350.0, 1000.0)
        >>> y.shape
        torch.Size([1, 2, 26300])
    """
    check_signal(x, "x")
    if x.is_complex():
        raise TypeError(f"x must be real, got dtype {x.dtype}.")
    max_denominator = check_int(max_denominator, "max_denominator", minimum=1)
    up, down = rational_ratio(fs_in, fs_out, max_denominator)
    if up == down:
        return x.clone()
    y = scipy.signal.resample_poly(
        x.detach().cpu().double().numpy(), up, down, axis=-1, padtype=padtype
    )
    return torch.from_numpy(np.ascontiguousarray(y)).to(dtype=x.dtype, device=x.device)


def resample_to_length(x: Tensor, fs_in: float, fs_out: float, length: int) -> Tensor:
    """:func:`resample` to exactly ``length`` samples (cut, or the last sample held).

    Used to bring drives reconstructed at a model rate back to the rig rate with the
    length of the rig-rate recording (section 6.1.1).

    Shape:
        - x: ``(..., C, m)``.
        - output: ``(..., C, length)``.
    """
    if fs_in == fs_out:
        return x
    shape = x.shape
    up = resample(x.reshape(-1, shape[-2], shape[-1]), fs_in, fs_out)
    if up.shape[-1] >= length:
        up = up[..., :length]
    else:
        up = torch.cat([up, up[..., -1:].expand(*up.shape[:-1], length - up.shape[-1])], -1)
    return up.reshape(*shape[:-1], length)
