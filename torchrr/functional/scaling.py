"""Z-score scaling of eqs. 3.50-3.52 as pure functions."""

from __future__ import annotations

import torch
from torch import Tensor

from torchrr._checks import check_same_dtype_device, check_tensor

__all__ = ["zscore", "zscore_inverse", "zscore_stats"]


def zscore_stats(
    X: Tensor,
    dim: int | tuple[int, ...] = 0,
    *,
    eps: float | None = None,
    keepdim: bool = False,
) -> tuple[Tensor, Tensor]:
    """Mean (eq. 3.51) and population standard deviation (eq. 3.52, ``1/N``) along ``dim``.

    The statistics are scale-invariant: each column is first divided by the power of two
    just above its largest magnitude (an exact operation), so multiplying ``X`` by any
    factor within the dtype's range (``1e-20`` or ``1e20`` alike) multiplies ``mean`` and
    ``std`` by it and changes nothing else, with no overflow or underflow of the squares.
    A column whose standard deviation is at most ``eps`` times its largest magnitude is
    constant up to rounding; its std is set to ``1`` so that :func:`zscore` only centres it
    instead of dividing by (almost) zero. The test is relative to the column itself, so a
    column of tiny but valid values is standardized like any other (a column that holds
    nothing but rounding noise of another computation cannot be told apart from it).

    Args:
        X: Data, e.g. a window matrix with observations in ``dim``.
        dim: Dimension(s) holding the observations. Default: ``0``.
        eps: Relative tolerance for a constant column. Default: ``10 * torch.finfo(X.dtype).eps``.
        keepdim: Keep the reduced dimensions (size 1), as in ``torch.mean``. Default: ``False``.

    Returns:
        ``(mean, std)``, both with ``dim`` reduced and ``std > 0``.

    Shape:
        - X: ``(N, p)`` (or any shape, reduced over ``dim``).
        - mean, std: ``(p,)`` for ``dim=0`` on ``(N, p)``.

    Example:
        >>> mean, std = zscore_stats(torch.randn(50, 4))
        >>> mean.shape, std.shape
        (torch.Size([4]), torch.Size([4]))
    """
    check_tensor(X, "X")
    if X.numel() == 0:
        raise ValueError(f"X must not be empty, got shape {tuple(X.shape)}.")
    if eps is None:
        eps = 10.0 * torch.finfo(X.dtype).eps
    elif isinstance(eps, bool) or not isinstance(eps, (int, float)) or eps < 0:
        raise ValueError(f"eps must be a real number >= 0, got {eps!r}.")
    scale = _power_of_two_scale(X.abs().amax(dim=dim, keepdim=True))
    Xn = X / scale  # exact: a power of two
    mean_n = Xn.mean(dim=dim, keepdim=True)
    std_n = (Xn - mean_n).pow(2).mean(dim=dim, keepdim=True).sqrt()
    constant = std_n <= eps  # relative to the column's magnitude (in [1, 2) after scaling)
    mean = mean_n * scale
    std = torch.where(constant, torch.ones_like(std_n), std_n * scale)
    if not keepdim:
        mean, std = mean.squeeze(dim), std.squeeze(dim)
    return mean, std


def _power_of_two_scale(magnitude: Tensor) -> Tensor:
    """``2**k`` with ``magnitude / 2**k`` in ``[1, 2)``; ``1`` for zero magnitudes."""
    _, exponent = torch.frexp(magnitude)
    # 2**(e - 1) keeps the scale finite for magnitudes up to the largest float.
    scale = torch.ldexp(torch.ones_like(magnitude), exponent - 1)
    return torch.where(magnitude > 0, scale, torch.ones_like(magnitude))


def zscore(X: Tensor, mean: Tensor, std: Tensor) -> Tensor:
    """Scale ``X`` to zero mean and unit variance per column: ``(X - mean) / std`` (eq. 3.50).

    Shape:
        - X: ``(..., p)``.
        - mean, std: ``(p,)`` (or broadcastable to ``X``).
        - output: same as ``X``.
    """
    check_same_dtype_device(("X", X), ("mean", mean), ("std", std))
    return (X - mean) / std


def zscore_inverse(X: Tensor, mean: Tensor, std: Tensor) -> Tensor:
    """Undo :func:`zscore`: ``X * std + mean``.

    Shape:
        - X: ``(..., p)``.
        - mean, std: ``(p,)`` (or broadcastable to ``X``).
        - output: same as ``X``.
    """
    check_same_dtype_device(("X", X), ("mean", mean), ("std", std))
    return X * std + mean
