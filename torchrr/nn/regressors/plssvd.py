"""Partial Least Squares by SVD of the cross-covariance (dissertation section 3.5)."""

from __future__ import annotations

import torch
from torch import Tensor

from torchrr.nn.regressors.base import LatentRegressor, check_n_components, check_xy, svd_flipped
from torchrr.nn.regressors.paths import LatentPath

__all__ = ["PLSSVD", "PLSSVDPath"]


def _qr_weights(X: Tensor, U: Tensor) -> tuple[Tensor, Tensor]:
    """``U R^-1`` and ``Q`` of ``T = X U = Q R``.

    ``T (T'T)^-1 T' = Q Q'``, so eq. 3.44's ``U (T'T)^-1 T'Y`` is ``(U R^-1) (Q'Y)``, without
    forming the squared-condition matrix ``T'T``. Householder QR keeps the column nesting: the
    leading L columns give the factorisation of ``T_L``, which the path relies on.
    """
    q, r = torch.linalg.qr(X @ U)
    return torch.linalg.solve_triangular(r, U, upper=True, left=False), q


class PLSSVD(LatentRegressor):
    """PLS-SVD: scores from the SVD of ``X'Y``, prediction by eq. 3.44.

    ``X'Y = U_xy S_xy V_xy'`` (eq. 3.36), ``T = X U_L`` (eq. 3.37) and
    ``coef_ = U_L (T'T)^-1 T' Y`` (eq. 3.44), evaluated through a QR of T.

    Args:
        n_components: Number of latent variables L, ``1 <= L <= rank(X'Y)`` (at most
            ``min(rank X, rank Y)``); a larger value raises ``ValueError`` at ``fit``.

    Shape:
        - fit: X ``(n, p)``, Y ``(n, r)``.
        - forward: ``(..., p) -> (..., r)``.
    """

    def fit(self, X: Tensor, Y: Tensor) -> PLSSVD:
        """Fit ``coef_`` (p, r) from X (n, p) and Y (n, r)."""
        X, Y = check_xy(X, Y)
        u, _, _, rank = svd_flipped(X.mT @ Y)
        check_n_components(self.n_components, rank, "the numerical rank of X'Y")
        w, q = _qr_weights(X, u[:, : self.n_components])
        self.coef_ = w @ (q.mT @ Y)
        return self

    @classmethod
    def _path_class(cls) -> type[PLSSVDPath]:
        return PLSSVDPath


class PLSSVDPath(LatentPath):
    """PLS-SVD for a whole grid of L from one SVD of ``X'Y`` and one QR (see :mod:`~.paths`).

    Buffers: ``singular_values_`` of ``X'Y`` ``(K,)``, ``weights_ = U R^-1`` ``(p, K)``,
    ``loadings_ = Q'Y`` ``(K, r)``, K = rank(X'Y).
    """

    estimator = PLSSVD

    def _decompose(self, X: Tensor, Y: Tensor) -> None:
        u, s, _, _ = svd_flipped(X.mT @ Y)
        w, q = _qr_weights(X, u)
        self.singular_values_ = s
        self.weights_ = w
        self.loadings_ = q.mT @ Y
