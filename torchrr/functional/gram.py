"""Gram and cross-products of z-scored windows, computed from the signals without windowing.

For windows ``X`` ``(N, o*s)`` of the responses and ``Y`` ``(N, q*s)`` of the drives (rows
are windows of every recording, none straddling two), with column means ``mean`` and
population standard deviations ``std`` (eqs. 3.50-3.52), the z-scored products are

    X_s'X_s = D_x^-1 (X'X - N mean_x mean_x') D_x^-1,
    X_s'Y_s = D_x^-1 (X'Y - N mean_x mean_y') D_y^-1,

with ``D = diag(std)``. Neither ``X`` nor ``Y`` is formed: memory is ``O(p^2)``, not
``O(N p)``.

Stride 1 (``"correlation"``). Block ``(a, b)`` (channel ``a`` of one signal, ``b`` of the
other) of ``X'X`` is ``G[i, j] = sum_w a[w + i] b[w + j]`` over the ``n`` windows ``w`` of a
recording. Its first row and column are cross-correlations at lags ``0 .. s-1`` (by FFT), and
the rest follows from ``G[i + 1, j + 1] = G[i, j] + a[n + i] b[n + j] - a[i] b[j]``: the window
sums of ``i + 1, j + 1`` are those of ``i, j`` shifted by one sample. Per recording this costs
``O(o^2 m log m)`` for the correlations and ``O(p^2)`` for the recursion, against
``O(n p^2)`` for ``X'X``; the recursion is linear, so its terms are summed over recordings
first and run once.

Any stride ``t``. Window ``w`` column ``j = beta t + sigma`` holds ``x[(w + beta) t + sigma]``,
sample ``w + beta`` of the polyphase component ``x_sigma[k] = x[k t + sigma]``. So the
stride-``t`` products are stride-1 products of the ``min(t, s)`` polyphase components (window
``ceil(s / t)``), recombined: cost ``O(o^2 t m log m + p^2)``. For strides near the window
length the FFTs of many short components cost more than the products themselves, and
``"direct"`` accumulates ``X_c'X_c`` over chunks of windows instead (``O(N p^2)`` flops
like the window matrix, with ``O(p^2 + chunk p)`` memory); ``"auto"`` chooses by operation
count.

Accuracy: every signal is first shifted by its channel mean (an exact identity on the
centred products), so that large offsets do not cancel; the FFT correlations carry
``eps log2(m)`` relative errors and the recursion about ``s eps``. Centring by the column
means afterwards costs a factor ``(channel spread / column std)^2``, about 1 for recordings
much longer than a window: the products then match ``unfold`` + matmul to about ``1e-13``
relative in float64 (larger only for a handful of windows with nearly constant columns).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import scipy.fft
import torch
from torch import Tensor

from torchrr._checks import check_choice, check_int, check_same_dtype_device, check_tensor
from torchrr.functional.windows import n_windows

__all__ = ["WindowMoments", "window_moments"]

# Window rows per chunk of the "direct" route are sized to about this many entries.
_CHUNK_ENTRIES = 1 << 22


class WindowMoments(NamedTuple):
    """What :func:`window_moments` returns.

    Attributes:
        n: number of windows ``N`` (summed over recordings).
        x_mean, x_std: column means and scales of ``X`` ``(o*s,)``, as
            :func:`~torchrr.functional.zscore_stats` gives them.
        gram: ``X_s'X_s`` ``(o*s, o*s)`` of the z-scored windows.
        y_mean, y_std: ``(q*s,)`` for ``Y``; ``None`` without drives.
        cross: ``X_s'Y_s`` ``(o*s, q*s)``; ``None`` without drives.
        target_gram: ``Y_s'Y_s`` ``(q*s, q*s)`` when asked for (``target_gram=True``), else
            ``None``.
    """

    n: int
    x_mean: Tensor
    x_std: Tensor
    gram: Tensor
    y_mean: Tensor | None = None
    y_std: Tensor | None = None
    cross: Tensor | None = None
    target_gram: Tensor | None = None


def window_moments(
    z: Sequence[Tensor],
    u: Sequence[Tensor] | None,
    size: int,
    stride: int = 1,
    *,
    eps: float | None = None,
    method: str = "auto",
    target_gram: bool = False,
) -> WindowMoments:
    """Column statistics, ``X_s'X_s`` and ``X_s'Y_s`` of z-scored windows, without windows.

    Equal (to rounding) to ``window_pairs`` followed by ``zscore_stats``, ``zscore`` and the
    matrix products, for windows of ``size`` samples every ``stride`` samples of each
    recording. See the module docstring for the method and its cost.

    Args:
        z: response recordings, one ``(o, m_i)`` tensor each.
        u: drive recordings, one ``(q, m_i)`` each, or ``None`` (then only ``X``'s moments).
        size: window length ``s``.
        stride: window step ``t``.
        eps: tolerance of a constant column, as :func:`~torchrr.functional.zscore_stats`.
        method: ``"auto"``, ``"correlation"`` (FFT correlations and the recursion) or
            ``"direct"`` (chunked window products).
        target_gram: also ``Y_s'Y_s`` of the drive windows (SBTR decomposes ``Y`` too).

    Returns:
        A :class:`WindowMoments`.

    Shape:
        - z: ``(o, m_i)`` per recording; u: ``(q, m_i)``.
        - gram: ``(o*s, o*s)``; cross: ``(o*s, q*s)``; target_gram: ``(q*s, q*s)``; means and
          scales ``(o*s,)``, ``(q*s,)``.

    Example:
        >>> z = [torch.randn(2, 300, dtype=torch.float64)]
        >>> u = [torch.randn(1, 300, dtype=torch.float64)]
        >>> mom = window_moments(z, u, size=20, stride=2)
        >>> mom.n, mom.gram.shape, mom.cross.shape
        (141, torch.Size([40, 40]), torch.Size([40, 20]))
    """
    size = check_int(size, "size", minimum=1)
    stride = check_int(stride, "stride", minimum=1)
    method = check_choice(method, "method", ("auto", "correlation", "direct"))
    zs = _check_recordings(z, "z", size)
    us = None if u is None else _check_recordings(u, "u", size)
    if us is not None:
        if len(us) != len(zs) or any(a.shape[-1] != b.shape[-1] for a, b in zip(zs, us)):
            raise ValueError("u and z must hold the same number of recordings, of equal lengths.")
        check_same_dtype_device(("z[0]", zs[0]), ("u[0]", us[0]))
    counts = [n_windows(r.shape[-1], size, stride) for r in zs]
    n = sum(counts)
    if method == "auto":
        method = _choose_method(size, stride, max(r.shape[-1] for r in zs))
    # Exact shift by each channel's mean: centred products do not change.
    zc, zmean, zstd = _shifted_stats(zs, size, stride, counts, eps)
    if us is None:
        if target_gram:
            raise ValueError("target_gram needs the drives u.")
        gram = _products(zc, zc, size, stride, counts, method)
        return WindowMoments(n, zmean[1], zstd, _standardize(gram, n, zmean, zstd, zmean, zstd))
    uc, umean, ustd = _shifted_stats(us, size, stride, counts, eps)
    both = [torch.cat([a, b], 0) for a, b in zip(zc, uc)]
    prod = _products(zc, both, size, stride, counts, method)
    p = zc[0].shape[0] * size
    gram = _standardize(prod[:, :p], n, zmean, zstd, zmean, zstd)
    cross = _standardize(prod[:, p:], n, zmean, zstd, umean, ustd)
    del prod
    target = None
    if target_gram:
        target = _products(uc, uc, size, stride, counts, method)
        target = _standardize(target, n, umean, ustd, umean, ustd)
    return WindowMoments(n, zmean[1], zstd, gram, umean[1], ustd, cross, target)


def _check_recordings(x: Sequence[Tensor], name: str, size: int) -> list[Tensor]:
    items = [x] if isinstance(x, Tensor) else list(x)
    if not items:
        raise ValueError(f"{name} must hold at least one recording.")
    out = []
    for i, r in enumerate(items):
        check_tensor(r, f"{name}[{i}]", ndim=2)
        if not r.is_floating_point():
            raise TypeError(f"{name}[{i}] must be a floating-point tensor, got {r.dtype}.")
        if r.shape[-1] < size:
            raise ValueError(
                f"Recording {i} has {r.shape[-1]} samples, fewer than the window size {size}; "
                "use a shorter window or a longer recording."
            )
        out.append(r.detach())
    check_same_dtype_device(*((f"{name}[{i}]", r) for i, r in enumerate(out)))
    if len({r.shape[0] for r in out}) != 1:
        raise ValueError(f"All recordings in {name} must have the same channel count.")
    return out


def _choose_method(size: int, stride: int, length: int) -> str:
    """``"correlation"`` when its ``~4 t^2 log2(m)`` beats the ``s^2`` of direct products.

    Per channel pair, the polyphase FFTs cost about ``8 t m log2 m`` flops and the direct
    products ``2 (m / t) s^2``.
    """
    t = min(stride, size)
    return "correlation" if 4.0 * t * t * math.log2(max(length, 2)) < size * size else "direct"


def _column_view(x: Tensor, size: int, stride: int, n: int) -> Tensor:
    """View ``(C, s, n)``: entry ``(c, j, w)`` is ``x[c, w*stride + j]`` (no copy)."""
    return x.unfold(-1, (n - 1) * stride + 1, 1)[:, :size, ::stride]


def _shifted_stats(
    xs: list[Tensor], size: int, stride: int, counts: list[int], eps: float | None
) -> tuple[list[Tensor], Tensor, Tensor]:
    """Signals shifted by their channel means, and the window columns' mean and scale.

    Returns the shifted recordings, ``(mean - shift, mean)`` stacked ``(2, C*s)`` and
    ``std`` ``(C*s,)`` with :func:`~torchrr.functional.zscore_stats`'s constant-column rule.
    """
    total = sum(counts)
    shift = torch.cat(xs, -1).mean(-1, keepdim=True)
    shifted = [x - shift for x in xs]
    s1 = sum(_column_view(x, size, stride, k).sum(-1) for x, k in zip(shifted, counts))
    s2 = sum(_column_view(x * x, size, stride, k).sum(-1) for x, k in zip(shifted, counts))
    peak = torch.stack(
        [_column_view(x.abs(), size, stride, k).amax(-1) for x, k in zip(xs, counts)]
    ).amax(0)
    mean_c = s1 / total
    std = (s2 / total - mean_c * mean_c).clamp_min(0).sqrt()
    # zscore_stats: a column whose std is at most eps times the power of two just above its
    # largest magnitude is constant, and keeps std = 1.
    if eps is None:
        eps = 10.0 * torch.finfo(std.dtype).eps
    _, exponent = torch.frexp(peak)
    scale = torch.where(peak > 0, torch.ldexp(torch.ones_like(peak), exponent - 1), 1.0)
    std = torch.where(std / scale <= eps, torch.ones_like(std), std)
    mean = mean_c + shift
    return shifted, torch.stack([mean_c.reshape(-1), mean.reshape(-1)]), std.reshape(-1)


def _standardize(
    prod: Tensor, n: int, mean_a: Tensor, std_a: Tensor, mean_b: Tensor, std_b: Tensor
) -> Tensor:
    """``D_a^-1 (A'B - n mean_a mean_b') D_b^-1`` with the shifted means (row 0 of mean_*)."""
    out = prod.clone(memory_format=torch.contiguous_format)
    out.addr_(mean_a[0], mean_b[0], alpha=-n)
    return out.div_(std_a[:, None]).div_(std_b[None, :])


def _products(
    a: list[Tensor], b: list[Tensor], size: int, stride: int, counts: list[int], method: str
) -> Tensor:
    """``sum_r X_a,r' X_b,r`` over recordings, ``(Ca*s, Cb*s)``, channel-major columns."""
    if method == "direct":
        return _direct_products(a, b, size, stride, counts)
    return _correlation_products(a, b, size, stride, counts)


def _direct_products(
    a: list[Tensor], b: list[Tensor], size: int, stride: int, counts: list[int]
) -> Tensor:
    """Window products accumulated over chunks of windows: ``O(N p^2)``, memory-light."""
    ca, cb = a[0].shape[0], b[0].shape[0]
    out = a[0].new_zeros(ca * size, cb * size)
    rows = max(1, _CHUNK_ENTRIES // ((ca + cb) * size))
    for xa, xb, n in zip(a, b, counts):
        va, vb = xa.unfold(-1, size, stride), xb.unfold(-1, size, stride)  # (C, n, s) views
        for w0 in range(0, n, rows):
            w1 = min(n, w0 + rows)
            wa = va[:, w0:w1].permute(1, 0, 2).reshape(w1 - w0, ca * size)
            wb = vb[:, w0:w1].permute(1, 0, 2).reshape(w1 - w0, cb * size)
            out += wa.mT @ wb
    return out


def _polyphase(x: Tensor, stride: int, phases: int, length: int) -> Tensor:
    """``(C*phases, length)``: row ``c*phases + sigma`` holds ``x[c, k*stride + sigma]``.

    Samples past the end of ``x`` are zeros; they only enter products that are discarded.
    """
    c, m = x.shape
    need = length * stride
    x = torch.nn.functional.pad(x, (0, max(0, need - m)))[:, :need]
    return x.reshape(c, length, stride)[:, :, :phases].transpose(1, 2).reshape(c * phases, length)


def _correlation_products(
    a: list[Tensor], b: list[Tensor], size: int, stride: int, counts: list[int]
) -> Tensor:
    """Stride-1 products of the polyphase components by correlations and the recursion."""
    phases = min(stride, size)
    sub = -(-size // stride)  # window length of every polyphase component
    pa, pb = a[0].shape[0] * phases, b[0].shape[0] * phases
    first_row = a[0].new_zeros(pa, pb, sub)  # sum_w a[w] b[w + j]
    first_col = a[0].new_zeros(pa, pb, sub)  # sum_w a[w + i] b[w]
    # Layout (a, i, b, j): the recursion's rank-one terms are in-place outer products.
    steps = a[0].new_zeros(pa * max(sub - 1, 0), pb * max(sub - 1, 0))
    for xa, xb, n in zip(a, b, counts):
        length = n + sub - 1
        ya = _polyphase(xa, stride, phases, length)
        yb = _polyphase(xb, stride, phases, length)
        row, col = _lag_correlations(ya, yb, n, sub)
        first_row += row
        first_col += col
        if sub > 1:
            tail_a, tail_b = ya[:, n : n + sub - 1], yb[:, n : n + sub - 1]
            steps.addr_(tail_a.reshape(-1), tail_b.reshape(-1))
            steps.addr_(ya[:, : sub - 1].reshape(-1), yb[:, : sub - 1].reshape(-1), alpha=-1)
    steps = steps.reshape(pa, max(sub - 1, 0), pb, max(sub - 1, 0))
    blocks = a[0].new_empty(pa, sub, pb, sub)
    blocks[:, 0, :, :] = first_row
    blocks[:, :, :, 0] = first_col.transpose(1, 2)
    for i in range(sub - 1):  # G[i + 1, j + 1] = G[i, j] + a[n + i] b[n + j] - a[i] b[j]
        blocks[:, i + 1, :, 1:] = blocks[:, i, :, :-1] + steps[:, i]
    del steps
    return _from_polyphase(blocks, a[0].shape[0], b[0].shape[0], phases, sub, size)


def _lag_correlations(ya: Tensor, yb: Tensor, n: int, lags: int) -> tuple[Tensor, Tensor]:
    """``sum_{w<n} ya[., w] yb[., w + j]`` and ``sum_{w<n} ya[., w + i] yb[., w]``, lags < ``lags``.

    One FFT per signal and its first ``n`` samples; the length ``n + lags - 1`` needs no
    wrap-around. Returned as ``(Pa, Pb, lags)`` each.
    """
    nfft = scipy.fft.next_fast_len(n + lags - 1, real=True)
    fa, fb = torch.fft.rfft(ya, n=nfft), torch.fft.rfft(yb, n=nfft)
    ha, hb = torch.fft.rfft(ya[:, :n], n=nfft), torch.fft.rfft(yb[:, :n], n=nfft)
    row = ya.new_empty(ya.shape[0], yb.shape[0], lags)
    col = ya.new_empty(ya.shape[0], yb.shape[0], lags)
    for i in range(ya.shape[0]):  # one row of pairs at a time bounds the memory
        row[i] = torch.fft.irfft(ha[i].conj() * fb, n=nfft)[:, :lags]
        col[i] = torch.fft.irfft(fa[i] * hb.conj(), n=nfft)[:, :lags]
    return row, col


def _from_polyphase(blocks: Tensor, ca: int, cb: int, phases: int, sub: int, size: int) -> Tensor:
    """Channel-major ``(ca*s, cb*s)`` from polyphase blocks ``(ca*P, S, cb*P, S)``.

    Column ``j = beta * P + sigma`` (``P`` = stride when it is below ``s``, else ``S = 1``).
    """
    g = blocks.reshape(ca, phases, sub, cb, phases, sub)
    g = g.permute(0, 2, 1, 3, 5, 4).reshape(ca, sub * phases, cb, sub * phases)
    return g[:, :size, :, :size].reshape(ca * size, cb * size)
