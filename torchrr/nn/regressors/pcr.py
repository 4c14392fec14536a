"""Principal Component Regression (dissertation section 3.2)."""

from __future__ import annotations

from torch import Tensor

from torchrr._checks import check_fitted
from torchrr.nn.regressors.base import (
    LatentSVDRegressor,
    check_n_components,
    check_xy,
    thin_svd,
)
from torchrr.nn.regressors.paths import DecompositionOption, LatentPath

__all__ = ["PCR", "PCRPath"]


class PCR(LatentSVDRegressor):
    """PCR: regress Y on the first L principal-component scores of X (eqs. 3.15-3.19).

    ``coef_ = V_L S_L^-1 U_L' Y`` from the thin SVD ``X = U S V'`` (eq. 3.19). With
    ``n_components`` equal to the rank of X this is the minimum-norm least-squares solution.

    Args:
        n_components: Number of retained latent variables L, ``1 <= L <= rank(X)``; a larger
            value raises ``ValueError`` at ``fit`` (it is never clipped).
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

    Example:
        >>> X, Y = torch.randn(50, 8, dtype=torch.float64), torch.randn(50, 3, dtype=torch.float64)
        >>> PCR(4).fit(X, Y)(X).shape
        torch.Size([50, 3])
    """

    def fit(self, X: Tensor, Y: Tensor) -> PCR:
        """Fit ``coef_`` (p, r) from X (n, p) and Y (n, r)."""
        X, Y = check_xy(X, Y)
        if self.decomposition == "structured":
            return self._from_path(self.path().fit(X, Y))
        u, s, v, rank = thin_svd(X, self.decomposition, self.rtol)
        check_n_components(self.n_components, rank, "the numerical rank of X")
        L = self.n_components
        self.coef_ = (v[:, :L] / s[:L]) @ (u[:, :L].mT @ Y)
        return self

    def fit_gram(self, gram: Tensor, cross: Tensor, n: int, *, windows=None, factor=None) -> PCR:
        """Fit ``coef_`` from ``X'X`` and ``X'Y`` of ``n`` windows (see
        :meth:`~.paths.DecompositionOption.fit_gram`)."""
        return self._from_path(self.path().fit_gram(gram, cross, n, windows=windows, factor=factor))

    def _from_path(self, path: PCRPath) -> PCR:
        check_n_components(self.n_components, path.max_components_, "the numerical rank of X")
        self.coef_ = path.regressor(self.n_components).coef_
        return self

    @classmethod
    def _path_class(cls) -> type[PCRPath]:
        return PCRPath


class PCRPath(DecompositionOption, LatentPath):
    """PCR for a whole grid of L from one SVD of X (see :mod:`~.paths`).

    Buffers: ``singular_values_`` ``(K,)``, ``weights_ = V S^-1`` ``(p, K)``,
    ``loadings_ = U'Y`` ``(K, r)``, K = rank(X) (or the
    retained rank of :func:`~.base.gram_svd_flipped` for ``decomposition="gram"``).

    Args:
        decomposition: as for :class:`PCR`.
        rtol: as for :class:`PCR`.

    Shape:
        - fit: X ``(n, p)``, Y ``(n, r)``.
        - fit_gram: gram ``(p, p)``, cross ``(p, r)``.
    """

    estimator = PCR

    def _weights(self, v: Tensor, s: Tensor) -> Tensor:
        return v / s  # eq. 3.19

    def _vectors(self) -> Tensor:
        return self.weights_ * self.singular_values_

    def component_scale(self) -> Tensor:
        check_fitted(self, "singular_values_")
        return 1.0 / self.singular_values_
