"""Windowing of signals and merging of window predictions back into signals.

Notation (dissertation chapter 5): window length ``size`` = s_w, ``stride`` = s_tau and
overlap ``size - stride`` = s_gamma (eqs. 5.2-5.3). Windows are counted from 0 here: window
``i`` covers the samples ``i*stride ... i*stride + size - 1`` of each channel.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor

from torchrr._checks import check_int, check_tensor
from torchrr.functional.spec import (
    EDGE,
    MERGE_METHODS,
    WindowSpec,
    check_fill,
    check_merge_stride,
)

__all__ = [
    "MERGE_METHODS",
    "block_columns",
    "coverage",
    "fill_edges",
    "merge",
    "merge_block_columns",
    "n_windows",
    "unfold",
    "unfold_centre",
    "window_pairs",
]


def n_windows(length: int, size: int, stride: int = 1) -> int:
    """Number of windows of ``size`` samples at ``stride`` in a signal of ``length`` samples.

    ``n = floor((length - size) / stride) + 1``: eq. 5.4 in terms of the stride, which reduces
    to eq. 1.5 when ``stride == size``.

    Raises:
        ValueError: if ``size > length``, ``stride > length`` with ``size < length`` (one
            window, the rest of the signal never windowed), ``size < 1`` or ``stride < 1``.
    """
    size = check_int(size, "size", minimum=1)
    stride = check_int(stride, "stride", minimum=1)
    length = check_int(length, "length", minimum=1)
    if size > length:
        raise ValueError(
            f"Window size={size} is longer than the signal (length={length} samples); "
            "use a shorter window or a longer signal."
        )
    if stride > length and size < length:
        raise ValueError(
            f"stride={stride} is longer than the signal (length={length} samples): only the "
            f"window at sample 0 would be used and samples {size}..{length - 1} never "
            f"predicted; use a stride <= {length} (at most the window size, {size}, to "
            "cover every sample)."
        )
    return (length - size) // stride + 1


def unfold(x: Tensor, size: int, stride: int = 1) -> Tensor:
    """Cut a batch of signals into (overlapping) windows, one window per row.

    Row ``i`` holds samples ``i*stride ... i*stride + size - 1`` of every channel, channel-major
    (channel 1's ``size`` samples, then channel 2's), as in eqs. 1.9 and 5.5. The result equals
    ``torch.nn.functional.unfold`` with kernel ``(size, 1)`` and stride ``(stride, 1)`` on ``x``
    viewed as ``(B, C, m, 1)``, transposed to rows of windows.

    Args:
        x: Signals, batch-first.
        size: Window length s_w in samples.
        stride: Step s_tau between window starts in samples (``1`` is maximal overlap, ``size``
            gives non-overlapping windows). Default: ``1``.

    Returns:
        The window matrix; trailing samples that do not fill a whole window are dropped.

    Shape:
        - x: ``(B, C, m)``: recordings, channels, samples.
        - output: ``(B, n, C * size)`` with ``n = floor((m - size) / stride) + 1``.

    Raises:
        ValueError: for a window longer than the signal, ``stride < 1`` or NaN/Inf in ``x``.

    Example:
        >>> unfold(torch.randn(2, 3, 100), size=10, stride=5).shape
        torch.Size([2, 19, 30])
    """
    check_tensor(x, "x", ndim=3)
    n = n_windows(x.shape[-1], size, stride)
    batch, channels = x.shape[0], x.shape[1]
    # Tensor.unfold is a strided view (no im2col copy); the one copy is the final reshape.
    windows = x.unfold(-1, size, stride)  # (B, C, n, size)
    return windows.permute(0, 2, 1, 3).reshape(batch, n, channels * size)


def unfold_centre(x: Tensor, size: int, stride: int = 1) -> Tensor:
    """The sample at the centre index ``size // 2`` of every window.

    This is the target of single-sample-per-window predictors (the non-causal FIR models of
    dissertation section 7.5): window ``i`` of :func:`unfold` is paired with
    ``x[..., i*stride + size // 2]``. :func:`merge` with ``method="centre"`` inverts it.

    Shape:
        - x: ``(B, C, m)``.
        - output: ``(B, n, C)`` with ``n = floor((m - size) / stride) + 1``.

    Example:
        >>> unfold_centre(torch.randn(2, 3, 100), size=11).shape
        torch.Size([2, 90, 3])
    """
    check_tensor(x, "x", ndim=3)
    n = n_windows(x.shape[-1], size, stride)
    c = size // 2
    return x[..., c : c + (n - 1) * stride + 1 : stride].transpose(1, 2)


def _offset(method: str, size: int, stride: int) -> int:
    """Index in a window of the first of the ``stride`` samples that a block method keeps."""
    if method in ("none", "first"):
        return 0
    if method == "last":
        return size - stride
    # middle, average, sigmoid: centre the kept block (see merge() on eq. 5.8).
    return (size - stride) // 2


def coverage(
    method: str,
    *,
    size: int,
    stride: int,
    length: int,
    device: torch.device | str | None = None,
) -> Tensor:
    """Which samples of a merged signal come from at least one window.

    The other samples of :func:`merge`'s output hold ``fill`` (with ``fill="edge"``, the
    nearest prediction: :func:`fill_edges`); exclude them when scoring (for instance with
    ``mffe(z, z_hat, mask=coverage(...))``) or pad the signals with dead time (section 4.1.4).

    Args:
        method: One of :data:`MERGE_METHODS`.
        size: Window length in samples.
        stride: Step between windows in samples.
        length: Length of the merged signal in samples.
        device: Device of the returned mask. Default: CPU.

    Returns:
        ``True`` where the sample is predicted.

    Shape:
        - output: ``(length,)``, dtype ``torch.bool``.

    Example:
        >>> coverage("middle", size=4, stride=2, length=9).int().tolist()
        [0, 1, 1, 1, 1, 1, 1, 0, 0]
    """
    method, size, stride = check_merge_stride(method, size, stride)
    n = n_windows(length, size, stride)
    k = torch.arange(length, device=device)
    if method == "ada":
        # The last window that starts at or before k covers k if k is within its size.
        last_start = torch.clamp(k // stride, max=n - 1) * stride
        return (k - last_start) < size
    if method == "centre":
        rel = k - size // 2
        return (rel >= 0) & (rel % stride == 0) & (rel // stride < n)
    start = _offset(method, size, stride)
    return (k >= start) & (k < start + n * stride)


def _place(block: Tensor, offset: int, length: int, fill: float) -> Tensor:
    """Put ``block`` (B, C, k) at ``offset`` of a ``length``-sample signal filled with ``fill``."""
    b, c, k = block.shape
    left = block.new_full((b, c, offset), fill)
    right = block.new_full((b, c, length - offset - k), fill)
    return torch.cat([left, block, right], dim=-1)


def _blend_weights(method: str, overlap: int, like: Tensor) -> Tensor:
    """Weights w of eq. 5.10 for the ``overlap`` samples shared with the next window."""
    if method == "average":
        return like.new_full((overlap,), 0.5)  # eq. 5.12
    # eq. 5.13: w_k = 1 / (1 + exp(-6 + 12 k / s_gamma)), k = 1..s_gamma, from ~1 down to ~0.
    k = torch.arange(1, overlap + 1, dtype=like.dtype, device=like.device)
    return torch.sigmoid(6.0 - 12.0 * k / overlap)


def merge(
    Y: Tensor,
    method: str | WindowSpec,
    *,
    size: int | None = None,
    stride: int | None = None,
    channels: int,
    length: int,
    fill: float | str = 0.0,
) -> Tensor:
    """Merge window predictions back into signals.

    With s = ``size``, t = ``stride``, g = s - t (the overlap) and 0-based window ``i``
    starting at sample ``i*t``:

    - ``"none"``: non-overlapping windows (section 1.7, requires ``t == s``): the rows are
      concatenated, inverting eq. 1.9.
    - ``"first"`` (eq. 5.6): window ``i`` gives its first ``t`` samples, to ``i*t ... i*t+t-1``.
    - ``"last"`` (eq. 5.7): window ``i`` gives its last ``t`` samples, to
      ``g + i*t ... g + i*t + t - 1``.
    - ``"middle"`` (eqs. 5.8-5.9): window ``i`` gives ``t`` samples starting at the offset
      ``a = floor((s - t) / 2) = floor(g / 2)``, to ``a + i*t ...``. Eq. 5.8 prints
      ``floor((s_w - s_gamma) / 2)``, which equals ``floor(t / 2)``: that block is not centred
      and runs past the window end for ``t > 2s/3``, so the centring offset is used; it reduces
      to ``"none"`` at ``t == s``.
    - ``"average"`` and ``"sigmoid"`` (eqs. 5.10-5.13): the last ``g`` samples of window ``i``
      are first blended with the first ``g`` samples of window ``i + 1`` (the same signal
      samples) as ``w * Y_i + (1 - w) * Y_{i+1}``, with ``w = 0.5`` (eq. 5.12) or the sigmoid
      ``w_k = 1 / (1 + exp(-6 + 12 k / g))``, ``k = 1..g`` (eq. 5.13). The last window is kept
      as is. Then ``"middle"`` sampling is applied to the blended windows, as the text after
      eq. 5.13 prescribes. Only neighbouring windows are blended, even when ``g > t``.
    - ``"ada"`` (eq. 5.15): every sample is the mean of all window entries that predict it,
      computed as ``fold(Y) / fold(ones)`` (any stride; section 5.5). At ``t == 1`` this is the
      anti-diagonal mean (Hankelization) of each channel's block.
    - ``"centre"``: for single-sample-per-window predictors (the FIR models of section 7.5),
      ``Y`` holds one value per window and channel, which is placed at ``i*t + s // 2``
      (the inverse of :func:`unfold_centre`).

    Samples that no window gives (the ends for first/middle/last/average/sigmoid, gaps for
    ada/centre with ``t > s`` or ``t > 1``) are set to ``fill``. The default ``0.0`` keeps a
    reconstructed drive finite for a rig; :func:`coverage` returns the mask of valid samples.
    ``fill="edge"`` gives a drive without steps to a constant at its ends instead: the block
    merges take the samples before their first block and after their last one from the
    outermost windows' own predictions, and any sample still left repeats the nearest
    merged one (:func:`fill_edges`).

    Args:
        Y: Window predictions, rows are windows, columns channel-major as :func:`unfold`.
        method: One of :data:`MERGE_METHODS`, or a :class:`WindowSpec`, which then gives
            the method, size, stride and fill (do not pass those separately).
        size: Window length s_w in samples.
        stride: Step s_tau between windows in samples.
        channels: Number of merged channels q.
        length: Length m of the merged signal; ``n`` must equal
            ``floor((length - size) / stride) + 1``, as :func:`unfold` gives.
        fill: Value of samples that no window predicts, or ``"edge"``. Default: ``0.0``.

    Returns:
        The merged signals.

    Shape:
        - Y: ``(B, n, channels * size)``, or ``(B, n, channels)`` for ``"centre"``.
        - output: ``(B, channels, length)``.

    Raises:
        ValueError: for an unknown method (the message lists the valid ones), a stride that
            the method cannot use, a channel count that does not match ``Y``'s last dimension,
            an ``n`` that does not match ``length``, or NaN/Inf in ``Y``.

    Example:
        >>> x = torch.randn(2, 3, 100)
        >>> Y = unfold(x, size=10, stride=2)
        >>> merge(Y, "ada", size=10, stride=2, channels=3, length=100).shape
        torch.Size([2, 3, 100])
    """
    if isinstance(method, WindowSpec):
        if size is not None or stride is not None:
            raise TypeError("merge() takes size and stride from the WindowSpec; do not pass them.")
        method, size, stride, fill = method.merge, method.size, method.stride, method.fill
    elif size is None or stride is None:
        raise TypeError("merge() needs size= and stride= when method is a name.")
    method, size, stride = check_merge_stride(method, size, stride)
    channels = check_int(channels, "channels", minimum=1)
    fill = check_fill(fill)
    check_tensor(Y, "Y", ndim=3)
    n_expected = n_windows(length, size, stride)
    batch, n, width = Y.shape
    per_channel = 1 if method == "centre" else size
    if width != channels * per_channel:
        what = "channels" if method == "centre" else "channels * size"
        raise ValueError(
            f"Y has {width} columns but {what} = {channels * per_channel} "
            f"(channels={channels}, size={size}, method={method!r}); pass the channel count "
            "of the predicted signal."
        )
    if n != n_expected:
        raise ValueError(
            f"Y has n={n} windows, but length={length}, size={size}, stride={stride} give "
            f"n={n_expected}; pass the length of the signal that the windows came from "
            f"(between {(n - 1) * stride + size} and {n * stride + size - 1} for n={n})."
        )
    if fill == EDGE:
        merged = merge(Y, method, size=size, stride=stride, channels=channels, length=length)
        ends = None if method in ("ada", "centre") else Y[:, [0, -1]]
        return fill_edges(merged, method, size=size, stride=stride, ends=ends)

    if method == "ada":
        cols = Y.transpose(1, 2)  # (B, channels*size, n): channel-major columns, as fold wants
        kw = {"output_size": (length, 1), "kernel_size": (size, 1), "stride": (stride, 1)}
        total = F.fold(cols, **kw).squeeze(-1)  # (B, channels, length)
        counts = F.fold(Y.new_ones(1, size, n), **kw).squeeze(-1)  # (1, 1, length)
        mean = total / counts.clamp_min(1.0)
        return torch.where(counts > 0, mean, torch.full_like(mean, fill))

    if method == "centre":
        c = size // 2
        # Each window's value, followed by stride - 1 fill samples, spans n*stride samples.
        pad = Y.new_full((batch, channels, n, stride - 1), fill)
        seq = torch.cat([Y.transpose(1, 2).unsqueeze(-1), pad], dim=-1)
        seq = seq.reshape(batch, channels, n * stride)[..., : length - c]
        return _place(seq, c, length, fill)

    lo, hi = block_columns(method, size, stride)
    kept = Y.reshape(batch, n, channels, size)[..., lo:hi]
    return _merge_kept(kept, lo, method, size, stride, length, fill)


def block_columns(method: str, size: int, stride: int) -> tuple[int, int]:
    """The window columns ``[lo, hi)`` of each channel that a block merge reads.

    A block merge (``none``, ``first``, ``middle``, ``last``, ``average``, ``sigmoid``) keeps
    ``stride`` samples of every window, from the offset ``a`` that :func:`merge` describes;
    ``average`` and ``sigmoid`` blend those of them that the next window also covers with that
    window's samples ``stride`` columns earlier. Predicting only these columns, and merging
    them with :func:`merge_block_columns`, gives :func:`merge`'s result without the other
    ``size - (hi - lo)`` columns of every window (one column of ``size`` for ``middle`` at
    stride 1).

    Args:
        method: A block merge (:data:`~torchrr.functional.spec.BLOCK_MERGES` or ``none``).
        size: Window length in samples.
        stride: Step between windows in samples.

    Returns:
        ``(lo, hi)`` with ``0 <= lo < hi <= size`` and ``hi - lo <= 2 * stride``.

    Example:
        >>> block_columns("middle", 9, 1), block_columns("average", 9, 2)
        ((4, 5), (1, 5))
    """
    method, size, stride = check_merge_stride(method, size, stride)
    if method in ("ada", "centre"):
        raise ValueError(f"block_columns is for block merges; {method!r} reads whole windows.")
    a = _offset(method, size, stride)
    if method in ("average", "sigmoid") and a > 0:
        # Kept columns c >= stride are blended with column c - stride of the next window.
        return max(a, stride) - stride, a + stride
    return a, a + stride


def merge_block_columns(
    Y: Tensor,
    method: str,
    *,
    size: int,
    stride: int,
    channels: int,
    length: int,
    fill: float | str = 0.0,
    ends: Tensor | None = None,
) -> Tensor:
    """:func:`merge` for a block merge, from only the columns :func:`block_columns` names.

    Args:
        Y: Window predictions restricted to columns ``[lo, hi)`` of each channel, channel-major.
        method: A block merge.
        size: Window length s_w in samples.
        stride: Step s_tau between windows in samples.
        channels: Number of merged channels q.
        length: Length m of the merged signal (as for :func:`merge`).
        fill: Value of samples that no window gives, or ``"edge"`` (see :func:`fill_edges`).
        ends: The whole predictions of the first and the last window, which
            ``fill="edge"`` needs (:func:`fill_edges`); ignored otherwise.

    Returns:
        The merged signals, equal to ``merge`` of the full windows.

    Shape:
        - Y: ``(B, n, channels * (hi - lo))``.
        - ends: ``(B, 2, channels * size)``.
        - output: ``(B, channels, length)``.

    Example:
        >>> Yfull = unfold(torch.randn(1, 2, 50), size=8, stride=2)
        >>> lo, hi = block_columns("sigmoid", 8, 2)
        >>> part = Yfull.reshape(1, -1, 2, 8)[..., lo:hi].reshape(1, -1, 2 * (hi - lo))
        >>> kw = dict(size=8, stride=2, channels=2, length=50)
        >>> torch.equal(merge_block_columns(part, "sigmoid", **kw), merge(Yfull, "sigmoid", **kw))
        True
    """
    lo, hi = block_columns(method, size, stride)
    channels = check_int(channels, "channels", minimum=1)
    check_tensor(Y, "Y", ndim=3)
    batch, n, width = Y.shape
    if width != channels * (hi - lo):
        raise ValueError(
            f"Y has {width} columns but a {method!r} merge of size {size}, stride {stride} reads "
            f"{hi - lo} per channel, {channels * (hi - lo)} for {channels} channels."
        )
    if n != n_windows(length, size, stride):
        raise ValueError(
            f"Y has n={n} windows, but length={length}, size={size}, stride={stride} give "
            f"n={n_windows(length, size, stride)}."
        )
    kept = Y.reshape(batch, n, channels, hi - lo)
    fill = check_fill(fill)
    if fill != EDGE:
        return _merge_kept(kept, lo, method, size, stride, length, fill)
    merged = _merge_kept(kept, lo, method, size, stride, length, 0.0)
    return fill_edges(merged, method, size=size, stride=stride, ends=ends)


def _edges_needed(method: str, size: int, stride: int) -> bool:
    """Whether a merge leaves samples at the record's ends that its outermost windows hold."""
    if method in ("ada", "centre"):
        return False
    a = _offset(method, size, stride)
    return a > 0 or a + stride < size


def fill_edges(
    u: Tensor,
    method: str,
    *,
    size: int,
    stride: int,
    ends: Tensor | None = None,
) -> Tensor:
    """Fill the samples of a merged signal that no window's merge rule gives (``fill="edge"``).

    A block merge (eqs. 5.6-5.13) keeps ``stride`` samples of every window, so the samples
    before the first window's block and after the last window's block get none, though
    those two windows predict them: they are taken from ``ends``, the whole predictions of
    the outermost windows. Samples that no window predicts at all (past the last window's
    end when the stride does not divide the record, the gaps of ``stride > size`` for ADA,
    the ends and gaps of the centre merge) repeat the nearest merged sample before them, or
    the first merged sample before the first. A reconstructed drive then has no step to a
    constant at its ends, which a rig would play as a shock.

    Args:
        u: A merged signal, as :func:`merge` returns it (the values of the samples to fill
            are ignored).
        method: The merge that made ``u``, one of :data:`MERGE_METHODS`.
        size: Window length s_w in samples.
        stride: Step s_tau between windows in samples.
        ends: The predictions of the first and the last window (rows 0 and n - 1 of the
            merged ``Y``); needed by the block merges that leave samples at the ends
            (all but ``first`` and ``last`` at ``stride == size``, and ``none``).

    Returns:
        ``u`` with every sample filled.

    Shape:
        - u: ``(B, q, m)``.
        - ends: ``(B, 2, q * size)``.
        - output: ``(B, q, m)``.

    Raises:
        ValueError: if ``ends`` is needed and missing or of the wrong shape.

    Example:
        >>> x = torch.arange(1.0, 12.0).reshape(1, 1, 11)
        >>> Y = unfold(x, size=4, stride=2)  # 4 windows; sample 10 is in none
        >>> kw = dict(size=4, stride=2, channels=1, length=11)
        >>> merge(Y, "middle", **kw).tolist()
        [[[0.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 0.0, 0.0]]]
        >>> merge(Y, "middle", **kw, fill="edge").tolist()
        [[[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 10.0]]]
    """
    check_tensor(u, "u", ndim=3)
    method, size, stride = check_merge_stride(method, size, stride)
    batch, q, m = u.shape
    covered = coverage(method, size=size, stride=stride, length=m, device=u.device)
    if _edges_needed(method, size, stride):
        if ends is None or tuple(ends.shape) != (batch, 2, q * size):
            got = None if ends is None else tuple(ends.shape)
            raise ValueError(
                f"fill='edge' with a {method!r} merge needs the first and last windows' "
                f"predictions, ends of shape {(batch, 2, q * size)}, got {got}."
            )
        first, last = ends.reshape(batch, 2, q, size).to(u.dtype).unbind(1)
        a, start = _offset(method, size, stride), (n_windows(m, size, stride) - 1) * stride
        head = first[..., :a]
        tail = last[..., a + stride :]
        body = u[..., a : start + a + stride]
        u = torch.cat([head, body, tail, u[..., start + size :]], dim=-1)
        covered = covered.clone()
        covered[: start + size] = True
    # No data-dependent branch (torch.compile): covered samples index themselves.
    k = torch.arange(m, device=u.device)
    held = torch.where(covered, k, -1).cummax(0).values  # the last merged sample at or before k
    first_merged = size // 2 if method == "centre" else 0
    held = held.clamp_min(first_merged)
    return u.index_select(-1, held)


def _merge_kept(
    kept: Tensor, lo: int, method: str, size: int, stride: int, length: int, fill: float
) -> Tensor:
    """Block merge of ``kept`` ``(B, n, C, hi - lo)``, the columns of :func:`block_columns`."""
    batch, n, channels, _ = kept.shape
    a = _offset(method, size, stride)
    block = kept[..., a - lo : a - lo + stride]
    start = max(a, stride)  # the first kept column that the next window also covers
    if method in ("average", "sigmoid") and start < a + stride and n > 1:
        w = _blend_weights(method, size - stride, kept)[start - stride : a]  # eq. 5.10
        own = kept[:, :-1, :, start - lo : a + stride - lo]
        nxt = kept[:, 1:, :, start - stride - lo : a - lo]
        blended = w * own + (1.0 - w) * nxt
        head = kept[:, :-1, :, a - lo : start - lo]  # eq. 5.11: the non-overlapping part stays
        inner = torch.cat([head, blended], dim=-1)
        block = torch.cat([inner, block[:, -1:]], dim=1)  # the last window is kept as is
    block = block.permute(0, 2, 1, 3).reshape(batch, channels, n * stride)
    return _place(block, a, length, fill)


def window_pairs(
    z: Sequence[Tensor], u: Sequence[Tensor] | None, spec: WindowSpec
) -> tuple[Tensor, Tensor | None]:
    """Training windows of every recording, each windowed on its own.

    No window straddles two recordings. Response windows are :func:`unfold`'s rows; drive
    targets are whole windows, or for ``spec.target == "centre"`` the drive sample at each
    window's centre (:func:`unfold_centre`).

    Args:
        z: response recordings, one ``(o, m_i)`` tensor each.
        u: drive recordings, one ``(q, m_i)`` tensor each, or ``None`` for responses only.
        spec: the window specification.

    Returns:
        ``X`` and ``Y`` (``None`` when ``u`` is ``None``), ``N`` summed over recordings.

    Shape:
        - X: ``(N, o*s)``.
        - Y: ``(N, q*s)``, or ``(N, q)`` for the ``"centre"`` target.
    """
    xs, ys = [], []
    for i, zi in enumerate(z):
        if zi.shape[-1] < spec.size:
            raise ValueError(
                f"Recording {i} has {zi.shape[-1]} samples, fewer than the window size "
                f"{spec.size}; use a shorter window or a longer recording."
            )
        xs.append(unfold(zi[None], spec.size, spec.stride)[0])
        if u is not None:
            cut = unfold_centre if spec.predicts_centre else unfold
            ys.append(cut(u[i][None], spec.size, spec.stride)[0])
    return torch.cat(xs, 0), (torch.cat(ys, 0) if u is not None else None)
