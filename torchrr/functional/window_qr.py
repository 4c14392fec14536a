"""The triangular factor of the z-scored window matrix, streamed by blocks of windows.

Where the Gram matrix ``X'X`` cannot resolve what a fit needs (its eigenvalues lose every
component below ``s_max sqrt(eps)``), the SVD of X can, but X holds ``N x p`` entries: at
1 kHz a 5.75 s window of two channels over a 60 s record is 54 702 x 11 508, 5 GB before the
SVD's own workspace. The SVD of X is that of R in ``X = QR``: the same singular values and
right singular vectors, at the same accuracy (Householder QR is backward stable, so R is the
exact factor of ``X + E`` with ``||E|| ~ eps ||X||``), and ``U'Y = U_R' (Q'Y)`` for
``R = U_R S V'``. Both are built a block of windows at a time: ``[R; X_block] = Q_k
[R_new; 0]`` and ``Q'Y <- Q_k' [Q'Y; Y_block]``, cut to its first rows (a sequential TSQR,
LAPACK ``geqrf`` and ``ormqr``, in place in one column-major buffer of ``p + rows`` rows for
``[R; X_block]`` and one for ``[Q'Y; Y_block]``). No Q is kept, and the windows are written
straight into the buffers, z-scored in place, so peak memory is ``(p + rows)(p + r)``
entries: ``3 p (p + r)`` with the default ``rows = 2p``.

``Q'Y`` is what keeps the smallest components accurate: ``S^-1 V' (X'Y)``, which the Gram
route uses, amplifies the rounding of ``X'Y`` by ``s_max / s_i``, and on noise-free
band-limited windows (``s_min / s_max`` about ``1e-13``) put ridge paths 4e-4 to 3e3 off the
SVD's where ``Q'Y`` stays within 1.2e-8 (``tests/test_window_qr.py``).

Blocks of ``2p`` windows (or more, for narrow windows) keep the repeated factorisation of R
to a third of the work. At ``p = 4000``, ``r = 2000``, ``N = 24 301`` (one thread) R and
``Q'Y`` took 52 s and the SVD of R 37 s, against 126 s for the SVD of X with its U, at
2.8 times less memory (``benchmarks/scale.py``, the ``exact`` route); allocating each stacked
block afresh took 64 s, and blocks of ``p`` 77 s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple

import torch
from torch import Tensor

from torchrr._checks import check_int, check_same_dtype_device, check_tensor
from torchrr.functional.windows import n_windows

__all__ = ["TriangularFactor", "stacked_triangular_factor", "window_triangular_factor"]

# Narrow windows get blocks of at least this many entries (32 MiB in float64), so that a
# QR of [R; block] does much more new work than repeat.
_BLOCK_ENTRIES = 1 << 22


class TriangularFactor(NamedTuple):
    """``R`` of ``X = QR`` and ``Q'Y``, as :func:`stacked_triangular_factor` returns them.

    Attributes:
        r: the upper-triangular ``R`` ``(k, p)``, ``k = min(N, p)``.
        qty: ``Q'Y`` ``(k, r)`` of the targets stacked alongside, or ``None`` without them.
    """

    r: Tensor
    qty: Tensor | None = None


def default_rows(width: int) -> int:
    """Rows per block for ``width`` columns: ``max(2 width, 2^22 / width)``."""
    width = max(1, width)
    return max(2 * width, _BLOCK_ENTRIES // width)


def even_rows(total: int, width: int, rows: int) -> int:
    """At most ``rows`` rows per later block, evened out over ``total`` rows so that the
    last block is about as full as the others (the first takes ``width`` more)."""
    if total <= width + rows:
        return max(1, min(rows, total - width))
    blocks = math.ceil((total - width - rows) / rows) + 1
    return math.ceil((total - width) / blocks)


#: Writes the next rows of X (and of Y, or ``None``) into the given views, from row offset.
Fill = Callable[[int, Tensor, "Tensor | None"], None]


class _StreamedQR:
    """``[R; block] = Q_k [R_new; 0]`` in place, one block after another.

    ``stack`` ``(p + rows, p)`` and ``target_stack`` ``(p + rows, r)`` are column-major, as
    LAPACK works on them, so ``geqrf`` and ``ormqr`` write into them without a copy. The
    first block fills all ``p + rows`` rows; later ones rows ``p:``, under R (and ``Q'Y``)
    of the step before. A block that does not fill its rows is padded with zero rows, which
    change neither R nor the first rows of ``Q'Y``.
    """

    def __init__(self, p: int, r: int | None, rows: int, like: Tensor) -> None:
        kw = {"dtype": like.dtype, "device": like.device}
        self.p, self.rows, self.count, self.filled = p, rows, 0, 0
        self.stack = torch.zeros(p, p + rows, **kw).mT
        self.target_stack = None if r is None else torch.zeros(r, p + rows, **kw).mT
        self.tau = torch.empty(p, **kw)

    def _top(self) -> int:
        return 0 if self.count == 0 else self.p

    def _free(self) -> int:
        return self.p + self.rows - self._top() - self.filled

    def write(self, rows: int, fill: Fill) -> None:
        """``fill(offset, x_rows, y_rows)`` for consecutive pieces of ``rows`` rows in all,
        factoring each block as it fills."""
        offset = 0
        while offset < rows:
            piece = min(self._free(), rows - offset)
            first = self._top() + self.filled
            target = self.target_stack
            y_rows = None if target is None else target[first : first + piece]
            fill(offset, self.stack[first : first + piece], y_rows)
            self.filled += piece
            offset += piece
            if not self._free():
                self._step()

    def _step(self) -> None:
        if not self.filled:
            return
        end = self._top() + self.filled
        self.stack[end:].zero_()
        if self.target_stack is not None:
            self.target_stack[end:].zero_()
        torch.geqrf(self.stack, out=(self.stack, self.tau))
        if self.target_stack is not None:
            torch.ormqr(
                self.stack,
                self.tau,
                self.target_stack,
                left=True,
                transpose=True,
                out=self.target_stack,
            )
        self.stack[: self.p].triu_()  # R; the reflectors below it are spent
        self.count += self.filled
        self.filled = 0

    def result(self) -> TriangularFactor:
        self._step()
        k = min(self.count, self.p)
        qty = None if self.target_stack is None else self.target_stack[:k].contiguous()
        return TriangularFactor(self.stack[:k].contiguous(), qty)


def stacked_triangular_factor(
    blocks: Iterable[Tensor], targets: Iterable[Tensor] | None = None
) -> TriangularFactor:
    """``R`` of ``X = [B_1; B_2; ...] = QR``, and ``Q'Y``, one block in memory at a time.

    ``R`` equals ``torch.linalg.qr(X, mode="r")`` up to the signs of its rows (``Q'Y``
    with it), so ``R'R = X'X``, ``R'(Q'Y) = X'Y``, and ``R`` has X's singular values and
    right singular vectors. The blocks are factored in pieces of the first block's length.

    Args:
        blocks: row blocks of X, each ``(rows_i, p)``, one dtype and device.
        targets: row blocks of Y paired with ``blocks`` (the same rows), or ``None``.

    Returns:
        A :class:`TriangularFactor`.

    Shape:
        - blocks: ``(rows_i, p)``; targets: ``(rows_i, r)``.
        - output: ``r`` ``(min(N, p), p)``, ``qty`` ``(min(N, p), r)``; ``N`` all rows.

    Raises:
        ValueError: for no blocks, blocks of different widths, targets that do not pair up
            with the blocks, or NaN/Inf.
    """
    acc: _StreamedQR | None = None
    paired = None if targets is None else iter(targets)
    for i, block in enumerate(blocks):
        check_tensor(block, f"block {i}", ndim=2)
        target = None if paired is None else _paired_target(next(paired, None), i, block)
        if acc is None:
            width = None if target is None else target.shape[1]
            acc = _StreamedQR(block.shape[1], width, max(1, block.shape[0]), block)
        check_same_dtype_device(("block 0", acc.stack), (f"block {i}", block))
        if block.shape[1] != acc.p:
            raise ValueError(f"block {i} has {block.shape[1]} columns, block 0 has {acc.p}.")
        if target is not None and target.shape[1] != acc.target_stack.shape[1]:
            raise ValueError(
                f"target block {i} has {target.shape[1]} columns, target block 0 has "
                f"{acc.target_stack.shape[1]}."
            )

        def fill(offset: int, x_rows: Tensor, y_rows: Tensor | None, x=block, y=target) -> None:
            x_rows.copy_(x[offset : offset + x_rows.shape[0]])
            if y_rows is not None:
                y_rows.copy_(y[offset : offset + y_rows.shape[0]])

        acc.write(block.shape[0], fill)
    if acc is None:
        raise ValueError("blocks must hold at least one block.")
    if paired is not None and next(paired, None) is not None:
        raise ValueError("targets has more blocks than blocks.")
    return acc.result()


def _paired_target(target: Tensor | None, i: int, block: Tensor) -> Tensor:
    if target is None:
        raise ValueError(f"targets has fewer blocks than blocks ({i}).")
    check_tensor(target, f"target block {i}", ndim=2)
    check_same_dtype_device((f"block {i}", block), (f"target block {i}", target))
    if target.shape[0] != block.shape[0]:
        raise ValueError(
            f"target block {i} has {target.shape[0]} rows, block {i} has {block.shape[0]}."
        )
    return target


def window_triangular_factor(
    z: Sequence[Tensor],
    size: int,
    stride: int,
    mean: Tensor,
    std: Tensor,
    *,
    u: Sequence[Tensor] | None = None,
    u_mean: Tensor | None = None,
    u_std: Tensor | None = None,
    centre: bool = False,
    rows: int | None = None,
) -> TriangularFactor:
    """``R`` of the z-scored window matrix ``X_s = (X - mean) / std``, and ``Q'Y_s``, never
    forming X or Y.

    The windows are those ``window_pairs`` stacks: row ``w`` of a recording holds samples
    ``w*stride ... w*stride + size - 1`` of each channel, channel-major, and none straddles
    two recordings; with ``centre`` a target row is the drive at the window's centre sample
    ``w*stride + size // 2``. They are written straight into the factorisation's buffers and
    z-scored there.

    Args:
        z: recordings whose windows are X, one ``(o, m_i)`` tensor each.
        size: window length ``s``.
        stride: window step.
        mean: column means of X (channel-major).
        std: column scales of X.
        u: recordings whose windows are the targets Y (the lengths of ``z``), or ``None``.
        u_mean: column means of Y.
        u_std: column scales of Y.
        centre: Y holds the drive at each window's centre, not whole windows.
        rows: windows per block after the first (which takes ``o s`` more), at most; default
            :func:`default_rows` of ``o s``. They are evened out so that the last block is
            about as full as the others (its padding costs as much as windows).

    Returns:
        A :class:`TriangularFactor` in ``mean``'s dtype and on its device.

    Shape:
        - z: ``(o, m_i)``; mean, std: ``(o * size,)``.
        - u: ``(q, m_i)``; u_mean, u_std: ``(q * size,)``, or ``(q,)`` with ``centre``.
        - output: ``r`` ``(min(N, o s), o s)``, ``qty`` ``(min(N, o s), q s)`` (or ``q``).

    Example:
        >>> z = [torch.randn(2, 300, dtype=torch.float64)]
        >>> mean, std = torch.zeros(40, dtype=torch.float64), torch.ones(40, dtype=torch.float64)
        >>> window_triangular_factor(z, 20, 2, mean, std).r.shape
        torch.Size([40, 40])
    """
    size = check_int(size, "size", minimum=1)
    stride = check_int(stride, "stride", minimum=1)
    z = list(z)
    if not z:
        raise ValueError("z must hold at least one recording.")
    for i, x in enumerate(z):
        check_tensor(x, f"z[{i}]", ndim=2)
    channels = z[0].shape[0]
    for i, x in enumerate(z):
        if x.shape[0] != channels:
            raise ValueError(f"z[{i}] has {x.shape[0]} channels, z[0] has {channels}.")
    _check_scale(mean, std, channels * size, "mean", "std")
    targets = None if u is None else list(u)
    if targets is not None:
        if len(targets) != len(z) or any(a.shape[-1] != b.shape[-1] for a, b in zip(targets, z)):
            raise ValueError("u and z must hold the same number of recordings, of equal lengths.")
        for i, x in enumerate(targets):
            check_tensor(x, f"u[{i}]", ndim=2)
        if u_mean is None or u_std is None:
            raise ValueError("u needs u_mean and u_std.")
        q = targets[0].shape[0]
        _check_scale(u_mean, u_std, q if centre else q * size, "u_mean", "u_std")
        check_same_dtype_device(("mean", mean), ("u_mean", u_mean))
    counts = [n_windows(x.shape[-1], size, stride) for x in z]
    rows = check_int(default_rows(channels * size) if rows is None else rows, "rows", minimum=1)
    rows = even_rows(sum(counts), channels * size, rows)
    acc = _StreamedQR(channels * size, None if targets is None else u_mean.numel(), rows, mean)
    for i, (x, n) in enumerate(zip(z, counts)):

        def fill(offset: int, x_rows: Tensor, y_rows: Tensor | None, i=i, x=x) -> None:
            count = x_rows.shape[0]
            _write_windows(x_rows, x, size, stride, offset, count, centre=False)
            x_rows.sub_(mean).div_(std)
            if y_rows is not None:
                _write_windows(y_rows, targets[i], size, stride, offset, count, centre=centre)
                y_rows.sub_(u_mean).div_(u_std)

        acc.write(n, fill)
    return acc.result()


def _write_windows(
    slot: Tensor, x: Tensor, size: int, stride: int, start: int, count: int, *, centre: bool
) -> None:
    """Windows ``start ... start + count - 1`` of ``x`` into the rows of ``slot``."""
    if centre:
        first = start * stride + size // 2
        slot.copy_(x[:, first : first + (count - 1) * stride + 1 : stride].mT)
        return
    segment = x[:, start * stride : (start + count - 1) * stride + size]
    windows = segment.unfold(-1, size, stride).transpose(0, 1)  # (count, C, size), a view
    slot.unflatten(1, (x.shape[0], size)).copy_(windows)


def _check_scale(mean: Tensor, std: Tensor, width: int, mean_name: str, std_name: str) -> None:
    check_tensor(mean, mean_name, ndim=1)
    check_tensor(std, std_name, ndim=1)
    check_same_dtype_device((mean_name, mean), (std_name, std))
    if mean.numel() != width or std.numel() != width:
        raise ValueError(
            f"{mean_name} and {std_name} must have {width} entries, got {mean.numel()} and "
            f"{std.numel()}."
        )
