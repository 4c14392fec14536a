"""Regularisation paths: one decomposition, predictions for a whole grid (section 4.4.1).

Every method's coefficient for a grid value ``g`` is written as

    coef(g) = weights_ @ diag(F[g]) @ loadings_,          F = filters(grid) of shape (G, K),

with ``weights_`` ``(p, K)`` and ``loadings_`` ``(K, r)`` fixed by one decomposition:

- PCR (eq. 3.19): ``a_k = v_k / s_k``, ``b_k = Y'u_k``, ``F[g, k] = [k < L_g]``.
- Ridge (eqs. 3.22-3.23): ``a_k = v_k``, ``b_k = Y'u_k``, ``F[g, k] = s_k / (s_k^2 + a_g^2)``.
- PLS-SVD (eq. 3.44): with ``T = X U_xy = Q R`` (QR keeps the column nesting),
  ``T_L (T_L'T_L)^-1 T_L' = Q_L Q_L'`` and ``U_L R_L^-1`` is the first L columns of
  ``U R^-1`` (R is triangular), so ``a_k = (U R^-1)_k``, ``b_k = Y'q_k``, ``F = [k < L]``.
- SBTR (eq. 3.35): ``coef_L = sum_{i,j<L} a_i C_ij v_yj'`` with ``C = U_x'U_y S_y``; grouping
  the pairs by ``max(i, j)`` gives two rank-one terms per latent variable, both switched on
  for ``k < L``.
- FIR (section 7.5): ridge in standard form (see :mod:`torchrr.nn.regressors.fir`).

Window predictions are then ``(X @ weights_) * F[g] @ loadings_``. A path is algebra only: it
exposes its factors (``weights_``, ``loadings_``) and ``filters(grid)``; windowing, scaling and
merging (the low-rank ADA of :func:`torchrr.functional.ada_path` among them) happen in
:class:`torchrr.reconstruct.ReconstructionPath`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import torch
from torch import Tensor

from torchrr._checks import (
    check_fitted,
    check_int,
    check_nonempty,
    check_positive,
    check_same_dtype_device,
    check_tensor,
)
from torchrr.functional.window_qr import TriangularFactor
from torchrr.nn.regressors.base import (
    FittedModule,
    LinearRegressor,
    check_decomposition,
    check_rtol,
    check_xy,
    decomposition_repr,
    factor_svd_flipped,
    gram_eigh_flipped,
    gram_rank_tol,
    ridge_filters,
    svd_fallback_windows,
    thin_svd,
    warn_structured_fallback,
)
from torchrr.params import Params

#: ``factor(side)`` gives the streamed QR factor of the z-scored windows
#: (:func:`torchrr.functional.window_triangular_factor`): for ``"x"`` R of ``X_s = QR`` with
#: ``Q'Y_s``, for ``"y"`` R of the drive windows ``Y_s`` alone.
FactorFn = Callable[[str], TriangularFactor]

__all__ = [
    "AlphaPath",
    "FactorFn",
    "DecompositionOption",
    "DecompositionParams",
    "LatentPath",
    "RegularisationPath",
    "alpha_grid",
    "check_gram_products",
    "latent_grid",
]


def latent_grid(max_components: int) -> list[int]:
    """The latent-variable grid of eq. 5.1.

    ``d_L = min(40, max(10, ceil(L_max / 10)))`` equally spaced values in ``[1, L_max]``,
    rounded to integers; duplicates (when ``L_max < d_L``) are dropped.
    """
    max_components = check_int(max_components, "max_components", minimum=1)
    d = min(40, max(10, math.ceil(max_components / 10)))
    values = torch.linspace(1, max_components, d, dtype=torch.float64).round().long()
    return sorted({int(v) for v in values})


def alpha_grid(singular_values: Tensor, num: int = 30) -> list[float]:
    """``num`` log-spaced ridge constants in ``[s_min * 1e-5, s_max]`` (section 7.1)."""
    s = singular_values.detach().double()
    lo, hi = math.log10(float(s.min()) * 1e-5), math.log10(float(s.max()))
    return [float(a) for a in torch.logspace(lo, hi, num, dtype=torch.float64)]


class RegularisationPath(Params, FittedModule):
    """Base of the paths: stores one decomposition and predicts for any grid.

    Buffers (after ``fit``): ``singular_values_`` ``(K,)``, ``weights_`` ``(p, K')`` and
    ``loadings_`` ``(K', r)``; see the module docstring for what they hold per method.
    Subclasses implement ``_decompose``, ``filters`` and ``default_grid``, and name the
    regressor they sweep in ``estimator``; the path's own hyper-parameters (e.g.
    ``decomposition``) are passed on to it.
    """

    estimator: ClassVar[type[LinearRegressor]]
    _fitted_buffers: ClassVar[tuple[str, ...]] = ("singular_values_", "weights_", "loadings_")
    singular_values_: Tensor | None
    weights_: Tensor | None
    loadings_: Tensor | None

    def _decompose(self, X: Tensor, Y: Tensor) -> None:
        raise TypeError(f"{type(self).__name__} does not define its decomposition.")

    def fit(self, X: Tensor, Y: Tensor) -> RegularisationPath:
        """Decompose once.

        Shape:
            - X: ``(n, p)``.
            - Y: ``(n, r)``.
        """
        self._decompose(*check_xy(X, Y))
        return self

    @property
    def max_components_(self) -> int:
        """Number of latent variables available, ``L_max``."""
        check_fitted(self, "singular_values_")
        return int(self.singular_values_.numel())

    def _check_x(self, X: Tensor) -> Tensor:
        check_fitted(self, "weights_", "loadings_")
        check_tensor(X, "X")
        check_same_dtype_device(("weights_", self.weights_), ("X", X))
        p = self.weights_.shape[0]
        if X.ndim < 1 or X.shape[-1] != p:
            raise ValueError(f"X must have {p} columns (the fitted p), got {tuple(X.shape)}.")
        return X

    def predict(self, X: Tensor, grid: Sequence[Any]) -> Tensor:
        """Window predictions for every grid value.

        Shape:
            - X: ``(..., p)``.
            - output: ``(G, ..., r)``, G = ``len(grid)``.
        """
        self._check_x(X)
        f = self.filters(grid)
        p, k = self.weights_.shape
        n, r, g = X.numel() // max(p, 1), self.loadings_.shape[1], f.shape[0]
        if g * (p * k * r + n * p * r) < n * p * k + g * n * k * r:
            # Few targets (FIR's centre samples): a p x r map per grid value is far cheaper
            # than the n x K scores.
            # coef_g = W diag(f_g) L for every g at once, one pass over W and one over X.
            scaled = (f.mT[:, :, None] * self.loadings_[:, None, :]).reshape(k, g * r)
            out = X @ (self.weights_ @ scaled)
            return out.reshape(*X.shape[:-1], g, r).movedim(-2, 0)
        scores = X @ self.weights_
        return torch.stack([(scores * fg) @ self.loadings_ for fg in f])

    def regressor(self, value: Any) -> LinearRegressor:
        """The fitted regressor for one grid value, from the stored decomposition."""
        check_fitted(self, "weights_", "loadings_")
        est = self.estimator(**{self.estimator.regularisation: value}, **self.get_params())
        f = self.filters([value])[0]
        est.coef_ = (self.weights_ * f) @ self.loadings_
        return est


class LatentPath(RegularisationPath):
    """Path over ``n_components`` with nested 0/1 filters (PCR, PLS-SVD, SBTR).

    Term ``k`` of ``weights_`` belongs to latent variable ``k % max_components_`` and is
    switched on when that index is below L.
    """

    def default_grid(self) -> list[int]:
        """The eq. 5.1 grid in ``[1, max_components_]``."""
        return latent_grid(self.max_components_)

    def filters(self, grid: Sequence[Any]) -> Tensor:
        """0/1 filters ``(G, K')``: term k is on when its latent variable is below L."""
        check_fitted(self, "weights_")
        check_nonempty(grid, "grid")
        bound = self.max_components_
        values = []
        for v in grid:
            # numpy and 0-d tensor integers are accepted; floats and bools are not.
            v = int(v) if isinstance(v, numbers.Integral) and not isinstance(v, bool) else v
            v = check_int(v, "n_components", minimum=1)
            if v > bound:
                raise ValueError(
                    f"n_components={v} in the grid exceeds the number of available latent "
                    f"variables, {bound}; use values in [1, {bound}]."
                )
            values.append(v)
        w = self.weights_
        idx = torch.arange(w.shape[1], device=w.device) % bound
        lv = torch.tensor(values, device=w.device)
        return (idx[None, :] < lv[:, None]).to(w.dtype)


class AlphaPath(RegularisationPath):
    """Path over the ridge constant with filters ``s / (s^2 + alpha^2)`` (eq. 3.23)."""

    def default_grid(self) -> list[float]:
        """30 log-spaced values in ``[s_min * 1e-5, s_max]`` (section 7.1)."""
        check_fitted(self, "singular_values_")
        return alpha_grid(self.singular_values_)

    def filters(self, grid: Sequence[Any]) -> Tensor:
        """Ridge filter factors ``s / (s^2 + alpha^2)`` ``(G, K)`` (eq. 3.23)."""
        check_fitted(self, "singular_values_")
        check_nonempty(grid, "grid")
        s = self.singular_values_
        alphas = torch.tensor(
            [
                check_positive(
                    float(a) if isinstance(a, numbers.Real) and not isinstance(a, bool) else a,
                    "alpha",
                    allow_zero=True,
                )
                for a in grid
            ],
            dtype=s.dtype,
            device=s.device,
        )
        return ridge_filters(s[None, :], alphas[:, None])


def check_gram_products(gram: Any, cross: Any, n: Any) -> int:
    """Validate ``gram = X'X`` ``(p, p)``, ``cross = X'Y`` ``(p, r)`` and the window count
    ``n`` of a ``fit_gram``; returns ``n``."""
    check_tensor(gram, "gram", ndim=2)
    check_tensor(cross, "cross", ndim=2)
    check_same_dtype_device(("gram", gram), ("cross", cross))
    p = gram.shape[0]
    if gram.shape[1] != p or cross.shape[0] != p or p < 1 or cross.shape[1] < 1:
        raise ValueError(
            "gram must be (p, p) and cross (p, r) with p, r >= 1, got "
            f"{tuple(gram.shape)} and {tuple(cross.shape)}."
        )
    return check_int(n, "n", minimum=1)


class DecompositionParams:
    """Mixin of the paths that take ``decomposition`` and ``rtol`` (PCR, Ridge, SBTR); see
    :class:`DecompositionOption` for their meaning."""

    def __init__(self, decomposition: str = "svd", rtol: float | None = None) -> None:
        super().__init__()
        self.decomposition = check_decomposition(decomposition)
        self.rtol = check_rtol(rtol)

    def extra_repr(self) -> str:
        return decomposition_repr(self.decomposition, self.rtol)


class DecompositionOption(DecompositionParams):
    """Mixin of the paths whose one decomposition is a thin SVD of X (PCR and Ridge).

    Besides ``fit(X, Y)``, these paths take the products of the z-scored windows alone:
    :meth:`fit_gram` (``X_s'X_s``, ``X_s'Y_s``), which ``ReconstructionPath`` computes from the
    signals (:func:`torchrr.functional.window_moments`) for ``decomposition="structured"``.

    Which route a structured fit took is recorded in the buffer ``gram_cutoff_`` (0-d): the
    singular value ``s_max sqrt(min(n, p) eps)`` below which the Gram resolved nothing when
    it dropped components, ``0`` when it kept all of them, and ``None`` after an SVD (the
    fallback, which also warns, or the other decompositions). Ridge constants well above
    ``gram_cutoff_`` see the same path as the SVD's (see :func:`~.base.gram_route`).

    Args:
        decomposition: ``"svd"`` (default), ``"gram"`` (see :func:`~.base.thin_svd`) or
            ``"structured"`` (the eigendecomposition of ``X'X``, by :meth:`fit_gram`; ``fit``
            forms ``X'X`` and ``X'Y`` from the given windows).
        rtol: keep only the singular values above ``rtol * s_max``
            (:func:`~.base.retained_rank`); ``None`` (default) keeps every one the route
            resolves. One ``rtol`` at or above the Gram route's resolution
            ``sqrt(min(n, p) eps)`` gives every route the same components, hence the same
            ``L_max`` and grids (in float64, :data:`~.base.GRAM_RESOLUTION` is above it for
            ``min(n, p) < 4.5e5``); below it, a Gram or structured fit that dropped
            components decomposes X by its SVD instead (:func:`~.base.gram_route`), so in
            float32 a cutoff of ``1e-5`` always takes the SVD. ``0`` keeps what the SVD
            resolves (see :func:`~.base.check_rtol`).
    """

    _fitted_buffers: ClassVar[tuple[str, ...]] = (
        "singular_values_",
        "weights_",
        "loadings_",
        "gram_cutoff_",
    )
    gram_cutoff_: Tensor | None

    def _decompose(self, X: Tensor, Y: Tensor) -> None:
        if self.decomposition == "structured":
            self._decompose_gram(X.mT @ X, X.mT @ Y, X.shape[0], lambda: (X, Y), None)
            return
        u, s, v, _ = thin_svd(X, self.decomposition, self.rtol)
        self._store(s, v, u.mT @ Y)

    def fit_gram(
        self,
        gram: Tensor,
        cross: Tensor,
        n: int,
        *,
        windows: Callable[[], tuple[Tensor, Tensor]] | None = None,
        factor: FactorFn | None = None,
    ) -> DecompositionOption:
        """Decompose from ``gram = X'X`` and ``cross = X'Y`` of ``n`` windows, never forming X.

        ``X'X = V S^2 V'`` by ``eigh`` (:func:`~.base.gram_eigh_flipped`) and
        ``U'Y = S^-1 V' (X'Y)``: the same factors as ``fit(X, Y)`` with the SVD, for every
        component that the Gram matrix resolves. When :func:`~.base.gram_route` finds the
        spectrum too ill-conditioned for the dtype, the path warns
        (:class:`~.base.StructuredRouteWarning`) and takes the SVD instead: of the triangular
        factor ``R`` of ``X = QR`` from ``factor("x")`` (:func:`~.base.factor_svd_flipped`,
        ``U'Y = U_R' (Q'Y)``; memory ``O(p (p + r))``), else of ``windows()``' X; it raises
        ``ValueError`` if neither is given then.

        Args:
            gram: ``X'X`` of the (z-scored) windows.
            cross: ``X'Y``.
            n: the number of windows (rows of X).
            windows: a function returning ``(X, Y)`` for the fallback.
            factor: a function returning the streamed QR factor for the fallback (see
                :data:`FactorFn`); taken before ``windows``.

        Shape:
            - gram: ``(p, p)``; cross: ``(p, r)``.
        """
        n = check_gram_products(gram, cross, n)
        self._decompose_gram(gram.detach(), cross.detach(), n, windows, factor)
        return self

    def _decompose_gram(
        self,
        gram: Tensor,
        cross: Tensor,
        n: int,
        windows: Callable[[], tuple[Tensor, Tensor]] | None,
        factor: FactorFn | None,
    ) -> None:
        s, v, rank, route, resolved = gram_eigh_flipped(gram, n, self.rtol)
        p = gram.shape[0]
        if route == "eigh":
            self._store(s, v, (v.mT @ cross) / s[:, None])
            dropped = resolved < min(n, p) and rank > 0
            cutoff = gram_rank_tol(float(s[0]), (n, p), gram.dtype) if dropped else 0.0
            self.gram_cutoff_ = gram.new_tensor(cutoff)
            return
        bound = "GRAM_RESOLUTION" if self.rtol is None else f"rtol={self.rtol:g}"
        message = (
            f"The Gram matrix of the {n} x {p} windows resolves {resolved} of {min(n, p)} "
            f"components in {gram.dtype}, and its resolution sqrt(min(n, p) eps) is above "
            f"{bound} (see torchrr.nn.regressors.base.gram_route)"
        )
        if factor is not None:
            warn_structured_fallback(message, "SVD of the QR factor R of X (streamed)")
            qr = factor("x")
            u, s, v, _ = factor_svd_flipped(qr.r, n, self.rtol)
            self._store(s, v, u.mT @ qr.qty)
            return
        X, Y = svd_fallback_windows(message, windows, "SVD of X")
        u, s, v, _ = thin_svd(X, "svd", self.rtol)
        self._store(s, v, u.mT @ Y)

    def adopt(self, source: DecompositionOption) -> DecompositionOption:
        """Take the decomposition of ``source``, a fitted PCR or Ridge path, instead of
        decomposing again; returns ``self``.

        Both paths store one thin SVD of the same X (``s``, ``V``, ``U'Y``) and differ only in
        their filters, so a search that sweeps PCR and Ridge on one window configuration
        decomposes once. The right singular vectors are recovered from ``source``'s weights
        (``V S^-1`` for PCR), which costs one rounding. The buffers are copies: refitting
        either path leaves the other alone.
        """
        if not isinstance(source, DecompositionOption):
            raise TypeError(f"adopt takes a fitted PCR or Ridge path, got {type(source).__name__}.")
        mine, theirs = (self.decomposition, self.rtol), (source.decomposition, source.rtol)
        if mine != theirs:
            raise ValueError(
                f"adopt needs the same decomposition and rtol, got {mine} here and {theirs} "
                "in the source."
            )
        check_fitted(source, "singular_values_", "weights_", "loadings_")
        s = source.singular_values_.clone()
        self._store(s, source._vectors(), source.loadings_.clone())
        cutoff = source.gram_cutoff_
        self.gram_cutoff_ = None if cutoff is None else cutoff.clone()
        return self

    def _vectors(self) -> Tensor:
        """The right singular vectors ``V`` that :meth:`_weights` turned into ``weights_``."""
        raise TypeError(f"{type(self).__name__} does not define its weights.")

    def component_scale(self) -> Tensor:
        """The column scale ``c`` of ``weights_ = V diag(c)`` (``1 / s`` for PCR, ones for
        Ridge): paths of one decomposition predict alike with filters times ``c``.

        Shape:
            - output: ``(K,)``.
        """
        raise TypeError(f"{type(self).__name__} does not define its weights.")

    def _store(self, s: Tensor, v: Tensor, loadings: Tensor) -> None:
        self.gram_cutoff_ = None
        self.singular_values_ = s
        self.weights_ = self._weights(v, s)
        self.loadings_ = loadings

    def _weights(self, v: Tensor, s: Tensor) -> Tensor:
        """Per-component column weights from the right singular vectors and values."""
        raise TypeError(f"{type(self).__name__} does not define its weights.")
