"""Ridge regression, the Tikhonov form with Gamma = alpha I (dissertation section 3.3)."""

from __future__ import annotations

from typing import ClassVar

import torch
from torch import Tensor

from torchrr._checks import check_fitted, check_positive
from torchrr.nn.regressors.base import (
    LinearRegressor,
    check_decomposition,
    check_rtol,
    check_xy,
    decomposition_repr,
    ridge_filters,
    thin_svd,
)
from torchrr.nn.regressors.paths import AlphaPath, DecompositionOption

__all__ = ["Ridge", "RidgePath"]


class Ridge(LinearRegressor):
    """Ridge regression through the SVD of X (eqs. 3.21-3.23).

    ``coef_ = V D U' Y`` with ``D_ii = s_i / (s_i^2 + alpha^2)``, i.e. the solution of
    ``(X'X + alpha^2 I) coef = X'Y``. ``alpha`` is in units of singular values, as in the
    dissertation; scikit-learn's ``Ridge(alpha=a)`` corresponds to ``Ridge(alpha=sqrt(a))``
    here (its penalty is ``a * ||coef||^2``). ``alpha = 0`` gives the pseudo-inverse.
    Directions with singular values below the rank cutoff (:func:`~.base.matrix_rank_tol`)
    are dropped; they would contribute at most ``s_i / alpha^2`` with ``s_i`` at rounding level.

    Args:
        alpha: Regularisation constant, ``>= 0``.
        decomposition: How the thin SVD of X is computed: ``"svd"`` (default) or ``"gram"``,
            the eigendecomposition of ``X'X``, faster when ``n >> p`` but accurate only for
            components with ``s_i`` well above ``s_max * sqrt(eps)`` (see
            :func:`~.base.gram_svd_flipped`, which also drops the smaller ones).
            ``"structured"``: the same eigendecomposition from ``X'X`` and ``X'Y`` alone
            (:meth:`fit_gram`, which the pipelines feed from the signals without forming
            windows), with the SVD of X where :func:`~.base.gram_route` finds it inaccurate.
        rtol: also drop the singular values at or below ``rtol * s_max``, so that every
            decomposition keeps the same components (see
            :class:`~.paths.DecompositionOption`); ``None`` (default) keeps what the route
            resolves.

    Shape:
        - fit: X ``(n, p)``, Y ``(n, r)``.
        - fit_gram: gram ``(p, p)``, cross ``(p, r)``.
        - forward: ``(..., p) -> (..., r)``.
    """

    regularisation: ClassVar[str] = "alpha"
    target: ClassVar[str] = "window"

    def __init__(
        self, alpha: float = 1.0, decomposition: str = "svd", rtol: float | None = None
    ) -> None:
        super().__init__()
        self.alpha = check_positive(alpha, "alpha", allow_zero=True)
        self.decomposition = check_decomposition(decomposition)
        self.rtol = check_rtol(rtol)

    def extra_repr(self) -> str:
        extra = decomposition_repr(self.decomposition, self.rtol)
        return f"alpha={self.alpha:g}" + (f", {extra}" if extra else "")

    def fit(self, X: Tensor, Y: Tensor) -> Ridge:
        """Fit ``coef_`` (p, r) from X (n, p) and Y (n, r)."""
        X, Y = check_xy(X, Y)
        if self.decomposition == "structured":
            return self._from_path(self.path().fit(X, Y))
        u, s, v, _ = thin_svd(X, self.decomposition, self.rtol)
        d = ridge_filters(s, self.alpha)
        self.coef_ = (v * d) @ (u.mT @ Y)
        return self

    def fit_gram(self, gram: Tensor, cross: Tensor, n: int, *, windows=None, factor=None) -> Ridge:
        """Fit ``coef_`` from ``X'X`` and ``X'Y`` of ``n`` windows (see
        :meth:`~.paths.DecompositionOption.fit_gram`)."""
        return self._from_path(self.path().fit_gram(gram, cross, n, windows=windows, factor=factor))

    def _from_path(self, path: RidgePath) -> Ridge:
        self.coef_ = path.regressor(self.alpha).coef_
        return self

    @classmethod
    def _path_class(cls) -> type[RidgePath]:
        return RidgePath


class RidgePath(DecompositionOption, AlphaPath):
    """Ridge for a whole grid of alpha from one SVD of X (see :mod:`~.paths`).

    Buffers: ``singular_values_`` ``(K,)``, ``weights_ = V`` ``(p, K)``,
    ``loadings_ = U'Y`` ``(K, r)``, K = rank(X) (or the
    retained rank of :func:`~.base.gram_svd_flipped` for ``decomposition="gram"``).

    Args:
        decomposition: as for :class:`Ridge`.
        rtol: as for :class:`Ridge`.

    Shape:
        - fit: X ``(n, p)``, Y ``(n, r)``.
        - fit_gram: gram ``(p, p)``, cross ``(p, r)``.
    """

    estimator = Ridge

    def _weights(self, v: Tensor, s: Tensor) -> Tensor:
        return v  # the filter factors of eq. 3.23 carry the singular values

    def _vectors(self) -> Tensor:
        return self.weights_.clone()

    def component_scale(self) -> Tensor:
        check_fitted(self, "singular_values_")
        return torch.ones_like(self.singular_values_)
