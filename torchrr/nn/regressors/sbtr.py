"""Spanning Basis Transformation Regression (dissertation section 3.4)."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import torch
from torch import Tensor

from torchrr._checks import check_int, check_same_dtype_device, check_tensor
from torchrr.nn.regressors.base import (
    LatentSVDRegressor,
    check_n_components,
    check_xy,
    factor_svd_flipped,
    gram_eigh_flipped,
    svd_fallback_windows,
    thin_svd,
    warn_structured_fallback,
)
from torchrr.nn.regressors.paths import DecompositionParams, FactorFn, LatentPath

__all__ = ["SBTR", "SBTRPath"]


class SBTR(LatentSVDRegressor):
    """SBTR: map the first L scores of X onto the first L scores of Y (eqs. 3.28-3.35).

    ``coef_ = V_x,L S_x,L^-1 U_x,L' U_y,L S_y,L V_y,L'`` (eq. 3.35) with independent thin
    SVDs of X and Y and ``L_x = L_y = L`` as in the dissertation. This is PCR(L) applied to
    the rank-L approximation of Y, so it equals PCR(L) whenever ``L >= rank(Y)``.

    Args:
        n_components: Number of latent variables L, ``1 <= L <= min(rank X, rank Y)``; a
            larger value raises ``ValueError`` at ``fit``.
        decomposition: ``"svd"`` (default), ``"gram"`` or ``"structured"``, as for
            :class:`~.pcr.PCR`. Structured, both SVDs come from ``X'X``, ``Y'Y`` and ``X'Y``
            (:meth:`fit_gram`): ``U_x'U_y S_y = S_x^-1 V_x' (X'Y) V_y``.
        rtol: keep only the singular values of X and of Y above ``rtol`` times their largest
            (see :class:`~.paths.DecompositionOption`); ``None`` keeps what the route resolves.

    Shape:
        - fit: X ``(n, p)``, Y ``(n, r)``.
        - fit_gram: gram ``(p, p)``, cross ``(p, r)``, target_gram ``(r, r)``.
        - forward: ``(..., p) -> (..., r)``.
    """

    #: ``fit_gram`` takes ``Y'Y`` too (the pipelines compute it from the drives).
    uses_target_gram: ClassVar[bool] = True

    def fit(self, X: Tensor, Y: Tensor) -> SBTR:
        """Fit ``coef_`` (p, r) from X (n, p) and Y (n, r)."""
        X, Y = check_xy(X, Y)
        if self.decomposition == "structured":
            return self._from_path(self.path().fit(X, Y))
        ux, sx, vx, rx = thin_svd(X, self.decomposition, self.rtol)
        uy, sy, vy, ry = thin_svd(Y, self.decomposition, self.rtol)
        check_n_components(
            self.n_components, min(rx, ry), f"min(rank X = {rx}, rank Y = {ry}) with L_x = L_y"
        )
        L = self.n_components
        inner = ux[:, :L].mT @ (uy[:, :L] * sy[:L])  # beta of eq. 3.33, (L, L)
        self.coef_ = (vx[:, :L] / sx[:L]) @ inner @ vy[:, :L].mT
        return self

    def fit_gram(
        self,
        gram: Tensor,
        cross: Tensor,
        n: int,
        *,
        target_gram: Tensor,
        windows: Callable[[], tuple[Tensor, Tensor]] | None = None,
        factor: FactorFn | None = None,
    ) -> SBTR:
        """Fit ``coef_`` from ``X'X``, ``X'Y`` and ``Y'Y`` of ``n`` windows (see
        :meth:`SBTRPath.fit_gram`)."""
        path = self.path().fit_gram(
            gram, cross, n, target_gram=target_gram, windows=windows, factor=factor
        )
        return self._from_path(path)

    def _from_path(self, path: SBTRPath) -> SBTR:
        check_n_components(self.n_components, path.max_components_, "min(rank X, rank Y)")
        self.coef_ = path.regressor(self.n_components).coef_
        return self

    @classmethod
    def _path_class(cls) -> type[SBTRPath]:
        return SBTRPath


class SBTRPath(DecompositionParams, LatentPath):
    """SBTR for a whole grid of L from one SVD each of X and Y (see :mod:`~.paths`).

    With ``a_i = v_x,i / s_x,i`` and ``C = U_x'U_y S_y``, eq. 3.35 is
    ``coef_L = sum_{i,j<L} a_i C_ij v_y,j'``. Grouping by ``k = max(i, j)`` gives two rank-one
    terms per latent variable, ``a_k g_k' + h_k v_y,k'`` with ``g_k = sum_{j<=k} C_kj v_y,j``
    and ``h_k = sum_{i<k} a_i C_ik``, both on for ``k < L``. The terms do not depend on the
    signs of the singular vectors, so the structured route (which forms no U) gives the
    same path.

    Buffers: ``singular_values_`` of X ``(K,)``, ``singular_values_y_`` of Y ``(K,)``,
    ``weights_ = [A, A triu(C, 1)]`` ``(p, 2K)``, ``loadings_ = [tril(C) V_y', V_y']``
    ``(2K, r)``, K = min(rank X, rank Y) (the ranks the decomposition resolves, cut at
    ``rtol`` when it is set).

    Args:
        decomposition: as for :class:`SBTR`.
        rtol: as for :class:`SBTR`.
    """

    estimator = SBTR
    uses_target_gram: ClassVar[bool] = True
    _fitted_buffers = (*LatentPath._fitted_buffers, "singular_values_y_")

    def _decompose(self, X: Tensor, Y: Tensor) -> None:
        if self.decomposition == "structured":
            gram, cross, target = X.mT @ X, X.mT @ Y, Y.mT @ Y
            self._decompose_gram(gram, cross, target, X.shape[0], lambda: (X, Y), None)
            return
        ux, sx, vx, _ = thin_svd(X, self.decomposition, self.rtol)
        uy, sy, vy, _ = thin_svd(Y, self.decomposition, self.rtol)
        self._store(sx, vx, sy, vy, ux.mT @ (uy * sy))

    def fit_gram(
        self,
        gram: Tensor,
        cross: Tensor,
        n: int,
        *,
        target_gram: Tensor,
        windows: Callable[[], tuple[Tensor, Tensor]] | None = None,
        factor: FactorFn | None = None,
    ) -> SBTRPath:
        """Decompose from ``X'X``, ``X'Y`` and ``Y'Y`` of ``n`` windows, never forming them.

        Both Gram matrices are eigendecomposed (:func:`~.base.gram_eigh_flipped`) and
        ``C = S_x^-1 V_x' (X'Y) V_y``. Where :func:`~.base.gram_route` finds either spectrum
        too ill-conditioned for the dtype, the path warns
        (:class:`~.base.StructuredRouteWarning`) and takes the SVD instead: with ``factor``
        (see :data:`~.paths.FactorFn`), of the streamed QR factor of each side the Gram
        refused (``C = U_R' (Q'Y) V_y`` where X's was), memory ``O(p (p + r))``; else of
        ``windows()``' X and Y. It raises ``ValueError`` with neither.

        Shape:
            - gram: ``(p, p)``; cross: ``(p, r)``; target_gram: ``(r, r)``.
        """
        for name, value in (("gram", gram), ("cross", cross), ("target_gram", target_gram)):
            check_tensor(value, name, ndim=2)
        check_same_dtype_device(("gram", gram), ("cross", cross), ("target_gram", target_gram))
        p, r = cross.shape
        if gram.shape != (p, p) or target_gram.shape != (r, r) or min(p, r) < 1:
            raise ValueError(
                "gram must be (p, p), cross (p, r) and target_gram (r, r) with p, r >= 1, got "
                f"{tuple(gram.shape)}, {tuple(cross.shape)} and {tuple(target_gram.shape)}."
            )
        n = check_int(n, "n", minimum=1)
        gram, cross, target_gram = gram.detach(), cross.detach(), target_gram.detach()
        self._decompose_gram(gram, cross, target_gram, n, windows, factor)
        return self

    def _decompose_gram(
        self,
        gram: Tensor,
        cross: Tensor,
        target_gram: Tensor,
        n: int,
        windows: Callable[[], tuple[Tensor, Tensor]] | None,
        factor: FactorFn | None,
    ) -> None:
        sx, vx, _, route_x, rx = gram_eigh_flipped(gram, n, self.rtol)
        sy, vy, _, route_y, ry = gram_eigh_flipped(target_gram, n, self.rtol)
        if route_x == route_y == "eigh":
            self._store(sx, vx, sy, vy, (vx.mT @ cross @ vy) / sx[:, None])
            return
        bound = "GRAM_RESOLUTION" if self.rtol is None else f"rtol={self.rtol:g}"
        failed = " and ".join(
            f"{side} ({cols} columns) resolves {k}"
            for side, cols, k, route in (
                ("X'X", gram.shape[0], rx, route_x),
                ("Y'Y", target_gram.shape[0], ry, route_y),
            )
            if route == "svd"
        )
        message = (
            f"Of the Gram matrices of the {n} windows, {failed} components in {gram.dtype}, "
            f"and the resolution sqrt(min(n, p) eps) is above {bound} (see "
            "torchrr.nn.regressors.base.gram_route)"
        )
        if factor is not None:
            warn_structured_fallback(message, "SVD of the streamed QR factor of each")
            if route_y == "svd":
                _, sy, vy, _ = factor_svd_flipped(factor("y").r, n, self.rtol)
            if route_x == "eigh":
                self._store(sx, vx, sy, vy, (vx.mT @ cross @ vy) / sx[:, None])
                return
            qr = factor("x")
            ux, sx, vx, _ = factor_svd_flipped(qr.r, n, self.rtol)
            self._store(sx, vx, sy, vy, ux.mT @ qr.qty @ vy)  # U_x'Y V_y = U_x'U_y S_y
            return
        X, Y = svd_fallback_windows(message, windows, "SVDs of X and Y")
        ux, sx, vx, _ = thin_svd(X, "svd", self.rtol)
        uy, sy, vy, _ = thin_svd(Y, "svd", self.rtol)
        self._store(sx, vx, sy, vy, ux.mT @ (uy * sy))

    def _store(self, sx: Tensor, vx: Tensor, sy: Tensor, vy: Tensor, c: Tensor) -> None:
        k = min(sx.numel(), sy.numel())
        sx, vx, sy, vy, c = sx[:k], vx[:, :k], sy[:k], vy[:, :k], c[:k, :k]
        a = vx / sx
        self.singular_values_ = sx
        self.singular_values_y_ = sy
        self.weights_ = torch.cat([a, a @ torch.triu(c, diagonal=1)], dim=1)
        self.loadings_ = torch.cat([torch.tril(c) @ vy.mT, vy.mT], dim=0)
