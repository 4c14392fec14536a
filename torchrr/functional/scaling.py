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

    A column whose standard deviation is at most ``eps * (1 + |mean|)`` is constant up to
    rounding; its std is set to ``1`` so that :func:`zscore` only centres it instead of
    dividing by (almost) zero.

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
    mean = X.mean(dim=dim, keepdim=True)
    std = (X - mean).pow(2).mean(dim=dim, keepdim=True).sqrt()
    constant = std <= eps * (1.0 + mean.abs())
    std = torch.where(constant, torch.ones_like(std), std)
    if not keepdim:
        mean, std = mean.squeeze(dim), std.squeeze(dim)
    return mean, std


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
