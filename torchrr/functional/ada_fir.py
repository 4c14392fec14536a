"""The ADA path at stride 1 as a linear time-invariant filter of the responses.

Away from the record's ends every sample of a stride-1 ADA merge (eq. 5.15) is the mean of
the ``s`` window predictions that cover it. With the path's low-rank windows
``Y_hat(g) = sum_k F[g, k] t_k b_k'`` (see :mod:`torchrr.functional.lowrank`) and scores
that are correlations of the standardized responses with ``a_k``, that mean is

    u_g[c, t] = sum_o sum_{d=-(s-1)}^{s-1} h_g[c, o, d] z[o, t + d] + const_g[c],
    h_g[c, o, d] = (1 / s) sum_k F[g, k] sum_{i - j = d} a~_k[o, i] b~_k[c, j],

with ``a~_k = a_k / std`` (the responses' column scales) and ``b~_k = b_k * y_scale``:

an FIR filter of ``2 s - 1`` taps per channel pair. The taps cost one ``(G, K)`` product on
spectra of length ``2 s``; the filtering one FFT convolution of the record per grid value,
instead of the ``(G, K)`` product on spectra of the record's length that the low-rank merge
needs. The first and last ``s - 1`` samples, which fewer windows cover, are taken from the
exact merge of the record's first and last ``2 s - 2`` samples.
"""

from __future__ import annotations

from collections.abc import Callable

import scipy.fft
import torch
from torch import Tensor

from torchrr._checks import check_int, check_tensor

__all__ = ["ada_fir_taps", "ada_path_fir", "ada_path_fir_is_cheaper"]

# Components per chunk of the taps' spectral product (bounds the complex intermediates).
_CHUNK = 512


def ada_path_fir_is_cheaper(length: int, size: int) -> bool:
    """Whether :func:`ada_path_fir` beats the low-rank merge: for records of at least 12
    window lengths. The two exact merges of ``2 s - 2`` samples at the ends cost about as
    much as the low-rank merge of ``4 s`` samples, and the taps little more. At the sizes of
    ``benchmarks/path.py`` (``s = 1925``, ``o = 2``, 3850 components, 30 grid values, one
    thread) the FIR route took 3.0 s against the low-rank merge's 2.6 s at ``m = 4.6 s`` and
    9.9 s at ``m = 19 s``."""
    return length >= 12 * size


def ada_fir_taps(
    weights: Tensor,
    loadings: Tensor,
    filters: Tensor,
    *,
    size: int,
    in_channels: int,
    out_channels: int,
    x_mean: Tensor | None = None,
    x_std: Tensor | None = None,
    y_scale: Tensor | None = None,
    y_offset: Tensor | None = None,
) -> tuple[Tensor, Tensor, Tensor]:
    """The FIR taps and offsets of the interior of a stride-1 ADA path (module docstring).

    The filter is applied to ``z - level``, each channel shifted by the mean of its window
    means (an exact identity, folded into ``const``), so that a large offset, which the
    scores' standardization removes, does not cost accuracy.

    Args:
        weights: column weights ``a_k`` of the standardized windows, channel-major rows.
        loadings: column loadings ``b_k``, channel-major columns.
        filters: weight of each component for each grid value.
        size: window length ``s``.
        in_channels: response channels ``o``.
        out_channels: drive channels ``q``.
        x_mean, x_std: the responses' column means and scales (default 0 and 1).
        y_scale, y_offset: the drives' column scales and offsets (default 1 and 0).

    Returns:
        ``(taps, const, level)``: ``taps[g, c, o, e]`` multiplies
        ``z[o, t + e - (s - 1)] - level[o]``.

    Shape:
        - weights: ``(o * s, K)``; loadings: ``(K, q * s)``; filters: ``(G, K)``.
        - taps: ``(G, q, o, 2 s - 1)``; const: ``(G, q)``; level: ``(o,)``.
    """
    s = check_int(size, "size", minimum=1)
    o, q = in_channels, out_channels
    k = weights.shape[1]
    w = weights if x_std is None else weights / x_std.reshape(-1, 1)
    b = loadings if y_scale is None else loadings * y_scale.reshape(1, -1)
    nfft = scipy.fft.next_fast_len(2 * s - 1, real=True)
    spec = filters.new_zeros(
        (filters.shape[0], q, o, nfft // 2 + 1), dtype=torch.promote_types(w.dtype, torch.complex64)
    )
    for start in range(0, k, _CHUNK):
        part = slice(start, start + _CHUNK)
        wf = torch.fft.rfft(w[:, part].T.reshape(-1, o, s), n=nfft, dim=-1)  # (K, o, F)
        bf = torch.fft.rfft(b[part].reshape(-1, q, s), n=nfft, dim=-1)  # (K, q, F)
        # sum_j w[i = j + d] b[j] is a correlation: W(f) conj(B(f)).
        pair = bf.conj()[:, :, None, :] * wf[:, None, :, :]  # (K, q, o, F)
        spec += (filters[:, part].to(spec.dtype) @ pair.flatten(1)).view_as(spec)
    circular = torch.fft.irfft(spec, n=nfft, dim=-1) / s  # lag d at index d mod nfft
    taps = torch.cat((circular[..., nfft - (s - 1) :], circular[..., :s]), dim=-1)
    # Constant part: the scores' mean shift and the drives' offsets.
    per_column = b.reshape(k, q, s).sum(-1) / s  # (K, q)
    const = filters.new_zeros(filters.shape[0], q)
    if x_mean is not None:
        shift = x_mean.reshape(1, -1) @ w  # (1, K)
        const = const - (filters * shift) @ per_column
    if y_offset is not None:
        const = const + y_offset.reshape(q, s).mean(-1)
    level = weights.new_zeros(o) if x_mean is None else x_mean.reshape(o, s).mean(-1)
    const = const + (taps.sum(-1) * level).sum(-1)
    return taps, const, level


def ada_path_fir(
    z: Tensor,
    taps: Tensor,
    const: Tensor,
    level: Tensor,
    *,
    edges: Callable[[Tensor], Tensor],
) -> Tensor:
    """The stride-1 ADA path of every grid value: FIR filtering inside, exact at the ends.

    Args:
        z: the raw responses.
        taps, const, level: from :func:`ada_fir_taps`.
        edges: the exact merged path of a segment of ``z`` (e.g. the low-rank merge), used
            on the first and last ``2 s - 2`` samples for their first and last ``s - 1``.

    Returns:
        The merged drives.

    Shape:
        - z: ``(B, o, m)`` with ``m >= 4 s - 4``; taps: ``(G, q, o, 2 s - 1)``; const:
          ``(G, q)``; level: ``(o,)``; ``edges``: ``(B, o, m') -> (G, B, q, m')``.
        - output: ``(G, B, q, m)``.
    """
    check_tensor(z, "z", ndim=3)
    check_tensor(taps, "taps", ndim=4)
    m = z.shape[-1]
    s = (taps.shape[-1] + 1) // 2
    if m < 4 * s - 4:
        raise ValueError(f"ada_path_fir needs m >= 4 s - 4 = {4 * s - 4} samples, got {m}.")
    n = scipy.fft.next_fast_len(m + 2 * s - 2, real=True)
    zf = torch.fft.rfft(z - level[:, None], n=n, dim=-1)  # (B, o, F)
    kf = torch.fft.rfft(taps.flip(-1), n=n, dim=-1)  # (G, q, o, F)
    full = torch.fft.irfft(torch.einsum("bof,gcof->gbcf", zf, kf), n=n, dim=-1)
    out = full[..., 2 * s - 2 : m] + const[:, None, :, None]  # samples s - 1 .. m - s
    if s == 1:
        return out
    head = edges(z[..., : 2 * s - 2])[..., : s - 1]
    tail = edges(z[..., m - (2 * s - 2) :])[..., s - 1 :]
    return torch.cat((head, out, tail), dim=-1)
