"""ADA merging of low-rank window matrices without forming them.

A regularisation path predicts, for every grid value g, windows of the form

    Y_hat(g) = sum_k F[g, k] * t_k b_k'          (t_k over windows, b_k over columns),

which covers PCR, Ridge (eq. 3.22 with the filter factors of eq. 3.23), PLS-SVD and SBTR.
ADA (eq. 5.15, ``fold(Y) / fold(ones)``) is linear, and the fold of one rank-one term is, per
channel, the full convolution of the stride-upsampled score ``t_k`` with that channel's part
of ``b_k``. So all components are merged once by FFT and every grid value is a weighted sum of
the per-component spectra: one ``(G, K) @ (K, ...)`` product instead of G folds of
``(n, C*s)`` matrices.

The scores themselves, ``t_k = zscore(unfold(z)) @ a_k``, are per-channel cross-correlations of
the raw signal with the columns of ``a_k`` (divided by the column scales), sampled every
``stride`` samples and shifted by a constant: :func:`window_scores` computes them by FFT
without forming the ``(n, o*s)`` window matrix.
"""

from __future__ import annotations

import math

import scipy.fft
import torch
from torch import Tensor

from torchrr._checks import check_choice, check_int, check_same_dtype_device, check_tensor
from torchrr.functional.spec import EDGE, WindowSpec
from torchrr.functional.windows import fill_edges, n_windows, unfold

__all__ = ["ada_lowrank", "ada_path", "window_scores", "window_scores_use_fft"]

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
    dtype = torch.promote_types(scores.dtype, torch.cfloat)
    spec = torch.zeros(g, b, channels, nfreq, dtype=dtype, device=scores.device)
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


def _column_vector(v: Tensor, name: str, r: int, like: Tensor) -> Tensor:
    check_tensor(v, name)
    check_same_dtype_device(("scores", like), (name, v))
    if v.numel() not in (1, r):
        raise ValueError(
            f"{name} must hold one value per target column ({r}) or a single value, got "
            f"shape {tuple(v.shape)}."
        )
    return v.reshape(-1).expand(r)


def ada_path(
    scores: Tensor,
    loadings: Tensor,
    filters: Tensor,
    spec: WindowSpec,
    *,
    channels: int,
    length: int,
    y_scale: Tensor | None = None,
    y_offset: Tensor | None = None,
) -> Tensor:
    """ADA-merged, unscaled window predictions of a regularisation path for every grid value.

    The windows ``Y(g) = (scores @ diag(filters[g]) @ loadings) * y_scale + y_offset`` (the
    inverse of a per-column z-score) are merged with ``fold(Y) / fold(ones)``. The scale is
    folded into the loadings and the offset is one more rank-one term (ones times offset),
    so the cost does not grow with the grid beyond one ``(G, K)`` matrix product.

    Args:
        scores: per-window scores of each component (``X @ weights_``).
        loadings: column loadings of each component (``loadings_``).
        filters: weight of each component for each grid value (``filters(grid)``).
        spec: window specification; its merge must be ``"ada"``.
        channels: merged channels ``q``; ``loadings`` has ``q * size`` columns.
        length: samples per merged recording.
        y_scale: per-column scale, ``(r,)`` or one value; default 1.
        y_offset: per-column offset, ``(r,)`` or one value; default 0.

    Shape:
        - scores: ``(B, n, K)``; loadings: ``(K, r)``; filters: ``(G, K)``.
        - output: ``(G, B, channels, length)``.
    """
    if spec.merge != "ada":
        raise ValueError(f"ada_path merges by ADA, got a WindowSpec with merge={spec.merge!r}.")
    check_tensor(loadings, "loadings", ndim=2)
    r = loadings.shape[1]
    if channels * spec.size != r:
        raise ValueError(
            f"channels * size must equal the number of target columns r={r}, got "
            f"{channels} * {spec.size} = {channels * spec.size}."
        )
    if y_scale is not None:
        loadings = loadings * _column_vector(y_scale, "y_scale", r, scores)
    kw = dict(size=spec.size, stride=spec.stride, channels=channels, length=length)
    edge = spec.fill == EDGE
    out = ada_lowrank(scores, loadings, filters, fill=0.0 if edge else spec.fill, **kw)
    if y_offset is not None:
        # The same term for every grid value and recording; uncovered samples get fill + 0.
        offset = _column_vector(y_offset, "y_offset", r, scores)
        ones = scores.new_ones(1, scores.shape[1], 1)
        out = out + ada_lowrank(ones, offset[None], filters.new_ones(1, 1), fill=0.0, **kw)
    if edge:
        window = {"size": spec.size, "stride": spec.stride}
        held = fill_edges(out.flatten(0, 1), "ada", **window)  # gaps of stride > size, the tail
        out = held.reshape(out.shape)
    return out


def window_scores_use_fft(
    batch: int, channels: int, length: int, size: int, stride: int, components: int
) -> bool:
    """Whether :func:`window_scores` by FFT is cheaper than the window-matrix product.

    Compares rough operation counts: ``2 B n p K`` for ``unfold(z) @ weights`` against
    ``K (o + B) * 5 nfft log2(nfft) + 8 B K o (nfft / 2 + 1)`` for the filter and inverse FFTs
    and the spectral products, the latter weighted by 4 as FFTs run at a lower rate than a
    matrix product. K appears on both sides, so in effect long windows (``o * s``) and many
    windows favour the FFT.

    Shape:
        - arguments: the sizes of ``z`` ``(batch, channels, length)`` and ``weights``
          ``(channels * size, components)``.
    """
    n = n_windows(length, size, stride)
    span = (n - 1) * stride + size
    nfft = scipy.fft.next_fast_len(span, real=True)
    k = components
    matmul = 2.0 * batch * n * channels * size * k
    fft = k * (channels + batch) * 5.0 * nfft * math.log2(max(nfft, 2))
    fft += 8.0 * batch * k * channels * (nfft // 2 + 1)
    return 4.0 * fft < matmul


def window_scores(
    z: Tensor,
    weights: Tensor,
    *,
    size: int,
    stride: int = 1,
    mean: Tensor | None = None,
    std: Tensor | None = None,
    method: str = "auto",
) -> Tensor:
    """Scores ``zscore(unfold(z, size, stride), mean, std) @ weights`` from the raw signal.

    With channel-major window columns ``(c, j)``, entry ``(b, w, k)`` is

        sum_{c,j} z[b, c, w*stride + j] * weights[(c,j), k] / std[c,j]
            - sum_{c,j} mean[c,j] * weights[(c,j), k] / std[c,j],

    a cross-correlation of every channel with per-component filters, sampled every ``stride``
    samples, minus a constant. ``method="fft"`` evaluates it by FFT (one transform of the
    signal, one per component filter and one inverse per component and recording), chunked
    over components to bound memory; the signal is shifted by a per-channel mean first (an
    exact identity) so that a large offset does not cost accuracy. Only the ``n`` complete
    windows are returned. ``method="matmul"`` forms the window matrix and multiplies;
    ``"auto"`` (default) picks the FFT only when :func:`window_scores_use_fft` says it is
    cheaper, i.e. for long windows and many components (``o*s*n`` large against
    ``(o + B) nfft log nfft``), and falls back to the product otherwise.

    The FFT route's rounding error is about ``eps * log2(nfft)`` relative to
    ``||z|| * ||weights / std||`` per score, comparable to the product's.

    Args:
        z: Raw (unstandardized) signals of B recordings with o channels.
        weights: Per-component column weights ``a_k`` of the standardized windows.
        size: Window length ``s``; ``weights`` has ``o * s`` rows.
        stride: Window step.
        mean: Column means of :func:`~torchrr.functional.zscore`; default 0.
        std: Column scales of :func:`~torchrr.functional.zscore`; default 1.
        method: ``"auto"``, ``"fft"`` or ``"matmul"``.

    Returns:
        The scores, stored component-major (a transposed view of ``(B, K, n)``, the layout
        :func:`ada_lowrank` reads fastest).

    Shape:
        - z: ``(B, o, m)``.
        - weights: ``(o * s, K)``.
        - mean, std: ``(o * s,)``.
        - output: ``(B, n, K)`` with ``n = floor((m - s) / stride) + 1``.
    """
    check_tensor(z, "z", ndim=3)
    check_tensor(weights, "weights", ndim=2)
    named = [("z", z), ("weights", weights)]
    for name, v in (("mean", mean), ("std", std)):
        if v is not None:
            check_tensor(v, name)
            named.append((name, v))
    check_same_dtype_device(*named)
    method = check_choice(method, "method", ("auto", "fft", "matmul"))
    size = check_int(size, "size", minimum=1)
    stride = check_int(stride, "stride", minimum=1)
    b, o, m = z.shape
    p, k = weights.shape
    if p != o * size:
        raise ValueError(
            f"weights must have channels*size = {o}*{size} = {o * size} rows, got "
            f"{tuple(weights.shape)}."
        )
    for name, v in (("mean", mean), ("std", std)):
        if v is not None and v.numel() not in (1, p):
            raise ValueError(
                f"{name} must hold one value per window column ({p}) or a single value, "
                f"got shape {tuple(v.shape)}."
            )
    n = n_windows(m, size, stride)
    if method == "auto":
        method = "fft" if window_scores_use_fft(b, o, m, size, stride, k) else "matmul"
    if method == "matmul":
        x = unfold(z, size, stride)
        if mean is not None:
            x = x - mean.reshape(-1)
        if std is not None:
            x = x / std.reshape(-1)
        return (weights.mT @ x.mT).mT
    w = weights if std is None else weights / std.reshape(-1, 1)
    # Per-component, per-channel filters, reversed: the correlation at lag t is the
    # convolution at t + size - 1, which needs no conjugated spectra.
    w = w.mT.reshape(k, o, size).flip(-1)
    # Exact shift z -> z - c0 per channel: scores = corr(z - c0, w) - sum (mean - c0) * w.
    if mean is None:
        mu = z.new_zeros(o, size)
        c0 = z.detach().mean(dim=(0, 2))
    else:
        mu = mean.reshape(-1).expand(p).reshape(o, size)
        c0 = mu.detach().mean(dim=1)
    const = ((mu - c0[:, None]).flip(-1) * w).sum(dim=(1, 2))  # (K,)
    span = (n - 1) * stride + size
    nfft = scipy.fft.next_fast_len(span, real=True)
    nfreq = nfft // 2 + 1
    z_hat = torch.fft.rfft(z[..., :span] - c0[:, None], n=nfft)  # (B, o, F)
    out = z.new_empty(b, k, n)
    chunk = max(1, _CHUNK_ELEMENTS // max(1, b * o * nfreq))
    # With nfft >= span, circular wrap-around only reaches lags below size - 1.
    lags = slice(size - 1, size - 1 + (n - 1) * stride + 1, stride)  # complete windows only
    for k0 in range(0, k, chunk):
        k1 = min(k, k0 + chunk)
        w_hat = torch.fft.rfft(w[k0:k1], n=nfft)  # (k, o, F)
        prod = w_hat[:, 0] * z_hat[:, None, 0]  # (B, k, F), summed over channels in place
        for c in range(1, o):
            prod.addcmul_(w_hat[:, c], z_hat[:, None, c])
        corr = torch.fft.irfft(prod, n=nfft)[..., lags]
        out[:, k0:k1] = corr - const[k0:k1, None]
    return out.transpose(1, 2)
