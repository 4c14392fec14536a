"""Fitted z-score scaling (eqs. 3.50-3.52)."""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

import torchrr.functional as Fr
from torchrr._checks import check_fitted, check_positive, check_same_dtype_device, check_tensor

__all__ = ["Standardize"]


class Standardize(nn.Module):
    """Z-score per column (eqs. 3.50-3.52): ``(X - mean_) / std_``.

    :meth:`fit` stores the column means and population standard deviations as the buffers
    ``mean_`` and ``std_``, so they appear in ``state_dict()`` and follow ``.to()``. A column
    that is constant in the fitted data (up to rounding) gets ``std_ = 1`` (it is only
    centred), see :func:`torchrr.functional.zscore_stats`. The scaling is relative to the
    data, not to an absolute threshold: data of any magnitude (``1e-20`` or ``1e20``) are
    standardized alike, so reconstructions do not depend on the units of the signals. A
    fitted ``state_dict`` loads into a fresh, unfitted instance.

    Args:
        eps: Tolerance, relative to each column's largest magnitude, below which its
            standard deviation counts as zero (a constant column). Default: ``None``,
            ``10 * machine epsilon`` of the fitted dtype.

    Shape:
        - fit X: ``(N, p)`` or ``(..., p)``, flattened over the leading dimensions.
        - Input: ``(..., p)``.
        - Output: ``(..., p)``.

    Example:
        >>> scale = Standardize().fit(torch.randn(500, 30) * 4 + 2)
        >>> scale
        Standardize(features=30)
        >>> scale(torch.randn(8, 46, 30)).size(), scale.mean_.size()
        (torch.Size([8, 46, 30]), torch.Size([30]))
    """

    mean_: Tensor | None
    std_: Tensor | None

    def __init__(self, eps: float | None = None) -> None:
        super().__init__()
        self.eps = None if eps is None else check_positive(eps, "eps")
        self.register_buffer("mean_", None)
        self.register_buffer("std_", None)

    def fit(self, X: Tensor) -> Standardize:
        """Store the column means and standard deviations of ``X``; returns ``self``."""
        check_tensor(X, "X")
        if X.ndim < 2:
            raise ValueError(
                f"X must be (N, p) or (..., p) with observations in the leading dims, got shape "
                f"{tuple(X.shape)}; use X[:, None] for a single column."
            )
        # Fitted statistics are constants: keep no autograd graph in the buffers.
        mean, std = Fr.zscore_stats(X.detach().reshape(-1, X.shape[-1]), dim=0, eps=self.eps)
        self.mean_ = mean
        self.std_ = std
        return self

    def _check_input(self, X: Tensor) -> None:
        check_fitted(self, "mean_", "std_")
        if not isinstance(X, Tensor):
            raise TypeError(f"X must be a torch.Tensor, got {type(X).__name__}.")
        p = self.mean_.shape[0]
        if X.ndim < 1 or X.shape[-1] != p:
            raise ValueError(
                f"X must have {p} features in its last dim (as fitted), got shape {tuple(X.shape)}."
            )
        check_same_dtype_device(("X", X), ("mean_", self.mean_))

    def forward(self, X: Tensor) -> Tensor:
        """Scale ``X`` with the fitted statistics."""
        self._check_input(X)
        return Fr.zscore(X, self.mean_, self.std_)

    def inverse(self, X: Tensor) -> Tensor:
        """Undo :meth:`forward`: ``X * std_ + mean_``."""
        self._check_input(X)
        return Fr.zscore_inverse(X, self.mean_, self.std_)

    def _load_from_state_dict(
        self, state_dict: dict[str, Any], prefix: str, *args: Any, **kwargs: Any
    ) -> None:
        # Buffers registered as None are skipped by the default loader, so an unfitted
        # instance would report the fitted keys as unexpected: allocate them first.
        for name in ("mean_", "std_"):
            key = prefix + name
            if self._buffers.get(name) is None and isinstance(state_dict.get(key), Tensor):
                self._buffers[name] = torch.empty_like(state_dict[key])
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def extra_repr(self) -> str:
        s = "" if self.mean_ is None else f"features={self.mean_.shape[0]}"
        if self.eps is not None:
            s += (", " if s else "") + f"eps={self.eps}"
        return s
