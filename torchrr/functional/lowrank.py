"""ADA merging of low-rank window matrices without forming them.

A regularisation path predicts, for every grid value g, windows of the form

    Y_hat(g) = sum_k F[g, k] * t_k b_k'          (t_k over windows, b_k over columns),

which covers PCR, Ridge (eq. 3.22 with the filter factors of eq. 3.23), PLS-SVD and SBTR.
ADA (eq. 5.15, ``fold(Y) / fold(ones)``) is linear, and the fold of one rank-one term is, per
channel, the full convolution of the stride-upsampled score ``t_k`` with that channel's part
of ``b_k``. So all components are merged once by FFT and every grid value is a weighted sum of
the per-component spectra: one ``(G, K) @ (K, ...)`` product instead of G folds of
``(n, C*s)`` matrices.
"""

from __future__ import annotations

import scipy.fft
import torch
from torch import Tensor

from torchrr._checks import check_int, check_same_dtype_device, check_tensor

__all__ = ["ada_lowrank"]

# Upper bound on complex entries per chunk of components (about 256 MiB in complex128).
_CHUNK_ELEMENTS = 1 << 24


def _coverage(n: int, size: int, stride: int, length: int, like: Tensor) -> Tensor:
    """Exact number of windows covering each sample (what ``fold(ones)`` returns)."""
    starts = torch.arange(n, device=like.device) * stride
    diff = torch.zeros(length + 1, dtype=like.dtype, device=like.device)
    diff.index_add_(0, starts, torch.ones(n, dtype=like.dtype, device=like.device))
    diff.index_add_(0, starts + size, -torch.ones(n, dtype=like.dtype, device=like.device))
    return diff.cumsum(0)[:length]


def ada_lowrank(
    scores: Tensor,
    loadings: Tensor,
    filters: Tensor,
    *,
    size: int,
    stride: int,
    channels: int,
    length: int,
    fill: float = 0.0,
) -> Tensor:
    """ADA-merge ``sum_k filters[g, k] * scores[..., k] loadings[k]`` for every ``g`` at once.

    Equals, for each ``g`` and recording ``b``, ``fold(Y) / fold(ones)`` of the window matrix
    ``Y = scores[b] @ diag(filters[g]) @ loadings`` with kernel ``(size, 1)`` and stride
    ``(stride, 1)``, where columns of ``loadings`` are channel-major (channel 1's ``size``
    samples, then channel 2's, ...). The cost is one batched FFT over components plus one
    ``(G, K)`` matrix product, independent of how many grid values are asked for.

    Args:
        scores: Per-window scores ``t_k`` of each component.
        loadings: Column loadings ``b_k`` of each component.
        filters: Weight of each component for each grid value (e.g. 0/1 truncation for PCR,
            ``s/(s^2 + alpha^2)`` for Ridge).
        size: Window length ``s``.
        stride: Window step.
        channels: Number of merged channels ``C``; ``loadings`` has ``C * size`` columns.
        length: Length ``m`` of the merged signal; needs ``(n - 1) * stride + size <= m``.
        fill: Value of samples that no window covers (default 0.0).

    Returns:
        The merged signals.

    Shape:
        - scores: ``(B, n, K)``, windows of B recordings. Storage with K before n (a
          transposed view of ``(B, K, n)``) is fastest.
        - loadings: ``(K, C * s)``.
        - filters: ``(G, K)``.
        - output: ``(G, B, C, m)``.
    """
    check_tensor(scores, "scores", ndim=3)
    check_tensor(loadings, "loadings", ndim=2)
    check_tensor(filters, "filters", ndim=2)
    check_same_dtype_device(("scores", scores), ("loadings", loadings), ("filters", filters))
    size = check_int(size, "size", minimum=1)
    stride = check_int(stride, "stride", minimum=1)
    channels = check_int(channels, "channels", minimum=1)
    length = check_int(length, "length", minimum=1)
    b, n, k = scores.shape
    if loadings.shape != (k, channels * size):
        raise ValueError(
            f"loadings must have shape (K, channels*size) = ({k}, {channels * size}), "
            f"got {tuple(loadings.shape)}."
        )
    if filters.shape[1] != k:
        raise ValueError(f"filters must have shape (G, {k}), got {tuple(filters.shape)}.")
    span = (n - 1) * stride + size
    if span > length:
        raise ValueError(
            f"{n} windows of size {size} with stride {stride} span {span} samples, "
            f"more than length={length}; pass the length of the windowed recording."
        )
    g = filters.shape[0]
    nfft = scipy.fft.next_fast_len(span, real=True)
    nfreq = nfft // 2 + 1
    spec = torch.zeros(g, b, channels, nfreq, dtype=torch.promote_types(scores.dtype, torch.cfloat))
    spec = spec.to(scores.device)
    chunk = max(1, _CHUNK_ELEMENTS // max(1, b * channels * nfreq))
    for k0 in range(0, k, chunk):
        k1 = min(k, k0 + chunk)
        # Upsampled scores: window w's score sits at sample w * stride. Scores stored
        # component-major (e.g. computed as (W' X')') are read without a transposing copy.
        if stride == 1:
            up = scores[..., k0:k1].transpose(1, 2)
        else:
            up = scores.new_zeros(b, k1 - k0, (n - 1) * stride + 1)
            up[..., ::stride] = scores[..., k0:k1].transpose(1, 2)
        t_hat = torch.fft.rfft(up, n=nfft)  # (B, k, F)
        b_hat = torch.fft.rfft(loadings[k0:k1].reshape(k1 - k0, channels, size), n=nfft)
        prod = t_hat[:, :, None, :] * b_hat[None]  # (B, k, C, F)
        # Weighted sum over components as one real matrix product on (re, im) pairs.
        flat = torch.view_as_real(prod.transpose(0, 1)).reshape(k1 - k0, -1)
        part = (filters[:, k0:k1] @ flat).reshape(g, b, channels, nfreq, 2)
        spec += torch.view_as_complex(part.contiguous())
    num = torch.fft.irfft(spec, n=nfft)[..., :span]
    cov = _coverage(n, size, stride, length, scores)
    out = scores.new_full((g, b, channels, length), float(fill))
    covered = cov[:span] > 0
    out[..., :span] = torch.where(covered, num / cov[:span].clamp_min(1), out[..., :span])
    return out
