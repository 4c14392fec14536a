"""Spanning Basis Transformation Regression (dissertation section 3.4)."""

from __future__ import annotations

import torch
from torch import Tensor

from torchrr.nn.regressors.base import LatentRegressor, check_n_components, check_xy, svd_flipped
from torchrr.nn.regressors.paths import LatentPath

__all__ = ["SBTR", "SBTRPath"]


class SBTR(LatentRegressor):
    """SBTR: map the first L scores of X onto the first L scores of Y (eqs. 3.28-3.35).

    ``coef_ = V_x,L S_x,L^-1 U_x,L' U_y,L S_y,L V_y,L'`` (eq. 3.35) with independent thin
    SVDs of X and Y and ``L_x = L_y = L`` as in the dissertation. This is PCR(L) applied to
    the rank-L approximation of Y, so it equals PCR(L) whenever ``L >= rank(Y)``.

    Args:
        n_components: Number of latent variables L, ``1 <= L <= min(rank X, rank Y)``; a
            larger value raises ``ValueError`` at ``fit``.

    Shape:
        - fit: X ``(n, p)``, Y ``(n, r)``.
        - forward: ``(..., p) -> (..., r)``.
    """

    def fit(self, X: Tensor, Y: Tensor) -> SBTR:
        """Fit ``coef_`` (p, r) from X (n, p) and Y (n, r)."""
        X, Y = check_xy(X, Y)
        ux, sx, vx, rx = svd_flipped(X)
        uy, sy, vy, ry = svd_flipped(Y)
        check_n_components(
            self.n_components, min(rx, ry), f"min(rank X = {rx}, rank Y = {ry}) with L_x = L_y"
        )
        L = self.n_components
        inner = ux[:, :L].mT @ (uy[:, :L] * sy[:L])  # beta of eq. 3.33, (L, L)
        self.coef_ = (vx[:, :L] / sx[:L]) @ inner @ vy[:, :L].mT
        return self

    @classmethod
    def _path_class(cls) -> type[SBTRPath]:
        return SBTRPath


class SBTRPath(LatentPath):
    """SBTR for a whole grid of L from one SVD each of X and Y (see :mod:`~.paths`).

    With ``a_i = v_x,i / s_x,i`` and ``C = U_x'U_y S_y``, eq. 3.35 is
    ``coef_L = sum_{i,j<L} a_i C_ij v_y,j'``. Grouping by ``k = max(i, j)`` gives two rank-one
    terms per latent variable, ``a_k g_k' + h_k v_y,k'`` with ``g_k = sum_{j<=k} C_kj v_y,j``
    and ``h_k = sum_{i<k} a_i C_ik``, both on for ``k < L``.

    Buffers: ``singular_values_`` of X ``(K,)``, ``singular_values_y_`` of Y ``(K,)``,
    ``weights_ = [A, A triu(C, 1)]`` ``(p, 2K)``, ``loadings_ = [tril(C) V_y', V_y']``
    ``(2K, r)``, K = min(rank X, rank Y).
    """

    estimator = SBTR
    _fitted_buffers = (*LatentPath._fitted_buffers, "singular_values_y_")

    def _decompose(self, X: Tensor, Y: Tensor) -> None:
        ux, sx, vx, rx = svd_flipped(X)
        uy, sy, vy, ry = svd_flipped(Y)
        k = min(rx, ry)
        ux, sx, vx, uy, sy, vy = ux[:, :k], sx[:k], vx[:, :k], uy[:, :k], sy[:k], vy[:, :k]
        a = vx / sx
        c = ux.mT @ (uy * sy)
        self.singular_values_ = sx
        self.singular_values_y_ = sy
        self.weights_ = torch.cat([a, a @ torch.triu(c, diagonal=1)], dim=1)
        self.loadings_ = torch.cat([torch.tril(c) @ vy.mT, vy.mT], dim=0)
