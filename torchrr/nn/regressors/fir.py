"""Non-causal FIR models with Tikhonov penalties (dissertation section 7.5).

How they fit the pipeline: the design matrix of eq. 7.9 is exactly the window matrix X
``(n, o*s)`` (channel-major columns) that ``Window`` produces, and the target of eq. 7.10 is
the drive at each window's centre, ``Y (n, q)`` with row w holding ``u[:, w*stride + s//2]``.
So ``FIR`` is a regressor with ``target = "centre"``: the pipeline gives it centre targets,
and places each window's prediction at sample ``w*stride + s//2`` (merge method "centre")
instead of ADA-merging whole windows. The penalties act along each channel's lags, so the
pipeline fits centre-target maps on windows ``(n, o, s)`` with the channel and lag axes apart;
``fit`` learns the channel count from them (a 2-D ``(n, s)`` X is one channel).

Penalties ``Gamma'Gamma = alpha^2 M`` with, per channel (acting along its s lags, then
block-diagonalised over the o channels):

- ``"ridge"``: ``M = I`` (eq. 7.15).
- ``"triangular"``: ``M = W`` with ``W = diag(|j - s//2| + 1)`` (eqs. 7.11-7.12): weight 1 at
  the centre lag, growing by one per lag away from it.
- ``"difference-triangular"``: ``M = A'WA`` with A the first-difference matrix of eq. 7.13
  (eq. 7.14).

The dissertation writes eqs. 7.11 and 7.14 as ``alpha W`` and ``alpha A'WA``; here alpha is
squared in every penalty so that it is in singular-value units as for ``Ridge`` (eq. 7.15)
and one log grid serves all three: the dissertation's alpha is this alpha squared.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import torch
from torch import Tensor

from torchrr._checks import check_choice, check_int, check_positive
from torchrr.nn.regressors.base import (
    LinearRegressor,
    check_decomposition,
    check_rtol,
    check_xy,
    decomposition_repr,
    factor_svd_flipped,
    gram_eigh_flipped,
    ridge_filters,
    svd_fallback_windows,
    thin_svd,
    warn_structured_fallback,
)
from torchrr.nn.regressors.paths import (
    AlphaPath,
    DecompositionParams,
    FactorFn,
    check_gram_products,
)

__all__ = [
    "FIR",
    "FIRDifferenceTriangular",
    "FIRPath",
    "FIRRidge",
    "FIRTriangular",
    "PENALTIES",
    "fir_penalty",
    "lag_blocks",
]

PENALTIES = ("ridge", "triangular", "difference-triangular")


def _lag_weights(size: int, like: Tensor) -> Tensor:
    """``sqrt(w_j)`` of eq. 7.12 along one channel's lags."""
    lags = torch.arange(size, dtype=like.dtype, device=like.device)
    return (lags - size // 2).abs().add(1).sqrt()


def _penalty_root(penalty: str, size: int, dtype: torch.dtype, device: Any) -> Tensor:
    """Lower-triangular ``G`` with ``G'G = M`` for one channel's lag axis."""
    eye = torch.eye(size, dtype=dtype, device=device)
    if penalty == "ridge":
        return eye
    sqrt_w = torch.diag(_lag_weights(size, eye))
    if penalty == "triangular":
        return sqrt_w
    diff = eye - torch.diag(torch.ones(size - 1, dtype=dtype, device=device), -1)  # eq. 7.13
    return sqrt_w @ diff


def fir_penalty(
    penalty: str,
    size: int,
    channels: int = 1,
    *,
    dtype: torch.dtype = torch.float64,
    device: Any = None,
) -> Tensor:
    """The penalty matrix ``M`` (``Gamma'Gamma = alpha^2 M``) for ``channels`` blocks of lags.

    Shape:
        - output: ``(channels * size, channels * size)``, block-diagonal.
    """
    check_choice(penalty, "penalty", PENALTIES)
    size = check_int(size, "size", minimum=1)
    channels = check_int(channels, "channels", minimum=1)
    g = _penalty_root(penalty, size, dtype, device)
    return torch.block_diag(*([g.mT @ g] * channels))


def lag_blocks(X: Any) -> tuple[Tensor, int]:
    """Flatten windows ``(n, o, s)`` to ``(n, o*s)`` and return ``o``; ``(n, s)`` is one channel."""
    if isinstance(X, Tensor) and X.ndim == 3:
        return X.reshape(X.shape[0], -1), X.shape[1]
    return X, 1


def _inverse_root_times(penalty: str, channels: int, m: Tensor, *, both: bool = False) -> Tensor:
    """``G^-T m`` (and ``G^-T m G^-1`` with ``both``), G block-diagonal over the channels,
    in O(p^2) from the structure of G instead of dense products.

    G is I (ridge), ``D = diag(sqrt(w))`` (triangular) or ``D A`` with A the first
    difference (difference-triangular), whose inverse ``A^-1`` is the lower-triangular
    matrix of ones: ``A^-T m`` sums the rows of ``m`` from each lag to the block's end.
    """
    if penalty == "ridge":
        return m
    p = m.shape[0]
    size = p // channels

    def rows(x: Tensor) -> Tensor:  # G^-T x on each channel block of rows
        blocks = x.reshape(channels, size, -1)
        if penalty == "difference-triangular":
            blocks = blocks.flip(1).cumsum(1).flip(1)
        return (blocks / _lag_weights(size, x)[:, None]).reshape(x.shape)

    out = rows(m)
    return rows(out.mT).mT if both else out


def _inverse_root_apply(penalty: str, channels: int, v: Tensor) -> Tensor:
    """``G^-1 v`` per channel block of rows (see :func:`_inverse_root_times`)."""
    if penalty == "ridge":
        return v
    size = v.shape[0] // channels
    blocks = v.reshape(channels, size, -1) / _lag_weights(size, v)[:, None]
    if penalty == "difference-triangular":
        blocks = blocks.cumsum(1)
    return blocks.reshape(v.shape)


def _standard_svd(
    X: Any, Y: Tensor, penalty: str, rtol: float | None = None, decomposition: str = "svd"
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """SVD of the standard-form windows ``X G^-1``: ``U``, ``s``, ``G^-1 V`` and ``U'Y``.

    With ``beta~ = G beta``, ``||Y - X beta||^2 + alpha^2 ||G beta||^2`` becomes a ridge
    problem in ``X G^-1``; G is triangular with a positive diagonal, so always invertible.
    X is ``(n, o, s)`` (the lag axis apart, so the penalty acts per channel) or ``(n, s)``.
    """
    X, channels = lag_blocks(X)
    X, Y = check_xy(X, Y)
    xt = _inverse_root_times(penalty, channels, X.mT).mT  # X G^-1 = (G^-T X')'
    u, s, v, _ = thin_svd(xt, "gram" if decomposition == "gram" else "svd", rtol)
    return u, s, _inverse_root_apply(penalty, channels, v), u.mT @ Y


class FIR(LinearRegressor):
    """Non-causal FIR inverse model with a Tikhonov penalty (eqs. 7.8-7.15).

    Solves ``(X'X + alpha^2 M) coef = X'Y`` (eq. 3.21) through the SVD of the standard-form
    matrix ``X G^-1`` (``G'G = M``), which avoids squaring the condition number. See the
    module docstring for the penalties and the "centre" target.

    Args:
        alpha: Regularisation constant ``>= 0`` in singular-value units.
        penalty: ``"ridge"``, ``"triangular"`` or ``"difference-triangular"``.
        decomposition: ``"svd"`` (default) or ``"gram"`` of the standard-form matrix, as for
            :class:`~.ridge.Ridge`, or ``"structured"``: the eigendecomposition of its Gram
            ``G^-T X'X G^-1`` from ``X'X`` and ``X'Y`` alone (:meth:`FIRPath.fit_gram`, which
            the pipelines feed from the signals), with the SVD where
            :func:`~.base.gram_route` finds it inaccurate.
        rtol: also drop the singular values of the standard-form matrix at or below
            ``rtol * s_max`` (see :class:`~.paths.DecompositionOption`).

    Shape:
        - fit: X ``(n, o, s)`` windows (or ``(n, s)`` for one channel), Y ``(n, q)`` drives at
          the window centres.
        - fit_gram: gram ``(o*s, o*s)``, cross ``(o*s, q)``.
        - forward: ``(..., o*s) -> (..., q)``.
    """

    regularisation: ClassVar[str] = "alpha"
    target: ClassVar[str] = "centre"

    def __init__(
        self,
        alpha: float = 1.0,
        penalty: str = "ridge",
        decomposition: str = "svd",
        rtol: float | None = None,
    ) -> None:
        super().__init__()
        self.alpha = check_positive(alpha, "alpha", allow_zero=True)
        self.penalty = check_choice(penalty, "penalty", PENALTIES)
        self.decomposition = check_decomposition(decomposition)
        self.rtol = check_rtol(rtol)

    def extra_repr(self) -> str:
        extra = decomposition_repr(self.decomposition, self.rtol)
        return f"alpha={self.alpha:g}, penalty={self.penalty!r}" + (f", {extra}" if extra else "")

    def fit(self, X: Tensor, Y: Tensor) -> FIR:
        """Fit ``coef_`` (o*s, q) from windows X (n, o, s) and centre targets Y (n, q)."""
        if self.decomposition == "structured":
            return self._from_path(self.path().fit(X, Y))
        _, s, weights, loadings = _standard_svd(X, Y, self.penalty, self.rtol, self.decomposition)
        self.coef_ = (weights * ridge_filters(s, self.alpha)) @ loadings
        return self

    def fit_gram(
        self,
        gram: Tensor,
        cross: Tensor,
        n: int,
        *,
        channels: int = 1,
        windows: Callable[[], tuple[Tensor, Tensor]] | None = None,
        factor: FactorFn | None = None,
    ) -> FIR:
        """Fit ``coef_`` from ``X'X`` and ``X'Y`` of ``n`` windows (see
        :meth:`FIRPath.fit_gram`)."""
        path = self.path().fit_gram(
            gram, cross, n, channels=channels, windows=windows, factor=factor
        )
        return self._from_path(path)

    def _from_path(self, path: FIRPath) -> FIR:
        self.coef_ = path.regressor(self.alpha).coef_
        return self

    @classmethod
    def _path_class(cls) -> type[FIRPath]:
        return FIRPath


class FIRPath(DecompositionParams, AlphaPath):
    """FIR for a whole grid of alpha from one SVD of the standard-form matrix ``X G^-1``.

    ``default_grid`` uses that matrix's singular values (section 7.1 range). Window
    predictions are centre samples, which the pipeline places rather than ADA-merges.

    Buffers: ``singular_values_`` ``(K,)``, ``weights_ = G^-1 V`` ``(p, K)``,
    ``loadings_ = U'Y`` ``(K, q)``.

    Args:
        penalty: as for :class:`FIR`.
        decomposition: as for :class:`FIR`.
        rtol: as for :class:`FIR`.

    Shape:
        - fit: X ``(n, o, s)`` (or ``(n, s)``), Y ``(n, q)``.
        - fit_gram: gram ``(o*s, o*s)``, cross ``(o*s, q)``.
    """

    estimator = FIR

    def __init__(
        self, penalty: str = "ridge", decomposition: str = "svd", rtol: float | None = None
    ) -> None:
        super().__init__(decomposition, rtol)
        self.penalty = check_choice(penalty, "penalty", PENALTIES)

    def extra_repr(self) -> str:
        extra = super().extra_repr()
        return f"penalty={self.penalty!r}" + (f", {extra}" if extra else "")

    def fit(self, X: Tensor, Y: Tensor) -> FIRPath:
        """Decompose the standard-form windows once (X ``(n, o, s)`` or ``(n, s)``)."""
        if self.decomposition == "structured":
            flat, channels = lag_blocks(X)
            flat, Y = check_xy(flat, Y)
            return self.fit_gram(
                flat.mT @ flat,
                flat.mT @ Y,
                flat.shape[0],
                channels=channels,
                windows=lambda: (X, Y),
            )
        _, s, weights, loadings = _standard_svd(X, Y, self.penalty, self.rtol, self.decomposition)
        self.singular_values_, self.weights_, self.loadings_ = s, weights, loadings
        return self

    def fit_gram(
        self,
        gram: Tensor,
        cross: Tensor,
        n: int,
        *,
        channels: int = 1,
        windows: Callable[[], tuple[Tensor, Tensor]] | None = None,
        factor: FactorFn | None = None,
    ) -> FIRPath:
        """Decompose from ``gram = X'X`` and ``cross = X'Y`` of ``n`` windows, never forming X.

        The standard form's Gram is ``G^-T X'X G^-1`` (G per channel block) and its cross
        product ``G^-T X'Y``; they are decomposed as
        :meth:`~.paths.DecompositionOption.fit_gram` decomposes ``X'X``, with the SVD of the
        standard-form windows where :func:`~.base.gram_route` refuses the Gram (with a
        warning): of ``R G^-1`` for the streamed QR factor ``R`` of ``factor("x")`` (see
        :data:`~.paths.FactorFn`; memory ``O(p^2)``), else of ``windows()``.

        Args:
            gram: ``X'X`` of the (z-scored) windows, columns channel-major ``(o*s)``.
            cross: ``X'Y`` with the centre targets.
            n: the number of windows.
            channels: ``o``, the response channels (blocks of ``s`` lags).
            windows: returns ``(X, Y)`` (X ``(n, o, s)`` or ``(n, o*s)``) for the fallback.
            factor: returns the streamed QR factor for the fallback; taken before ``windows``.
        """
        n = check_gram_products(gram, cross, n)
        channels = check_int(channels, "channels", minimum=1)
        p = gram.shape[0]
        if p % channels:
            raise ValueError(
                f"gram's p = {p} columns must be a multiple of channels={channels} (blocks of "
                "lags)."
            )
        gram_std = _inverse_root_times(self.penalty, channels, gram.detach(), both=True)
        cross_std = _inverse_root_times(self.penalty, channels, cross.detach())
        s, v, _, route, resolved = gram_eigh_flipped(gram_std, n, self.rtol)
        if route == "eigh":
            self.singular_values_ = s
            self.weights_ = _inverse_root_apply(self.penalty, channels, v)
            self.loadings_ = (v.mT @ cross_std) / s[:, None]
            return self
        message = (
            f"The standard-form Gram matrix of the {n} x {p} windows resolves {resolved} of "
            f"{min(n, p)} components in {gram.dtype}, too few for rtol={self.rtol} "
            "(see torchrr.nn.regressors.base.gram_route)"
        )
        if factor is not None:
            warn_structured_fallback(message, "SVD of the standard-form QR factor (streamed)")
            qr = factor("x")
            standard = _inverse_root_times(self.penalty, channels, qr.r.mT).mT  # X G^-1 = Q R G^-1
            u, s, v, _ = factor_svd_flipped(standard, n, self.rtol)
            self.singular_values_ = s
            self.weights_ = _inverse_root_apply(self.penalty, channels, v)
            self.loadings_ = u.mT @ qr.qty
            return self
        X, Y = svd_fallback_windows(message, windows, "SVD of the standard-form windows")
        if X.ndim == 2:
            X = X.reshape(X.shape[0], channels, -1)
        _, s, weights, loadings = _standard_svd(X, Y, self.penalty, self.rtol)
        self.singular_values_, self.weights_, self.loadings_ = s, weights, loadings
        return self


class _FixedPenaltyFIR(FIR):
    """An :class:`FIR` whose penalty is part of the class, so grids can name it."""

    fixed_penalty: ClassVar[str] = "ridge"

    def __init__(
        self, alpha: float = 1.0, decomposition: str = "svd", rtol: float | None = None
    ) -> None:
        super().__init__(alpha, self.fixed_penalty, decomposition, rtol)

    def path(self) -> FIRPath:
        """An unfitted path over alpha for this class's penalty."""
        return FIRPath(self.fixed_penalty, self.decomposition, self.rtol)


class FIRRidge(_FixedPenaltyFIR):
    """FIR with the ridge penalty of eq. 7.15 (registry name ``"fir_ridge"``)."""

    fixed_penalty: ClassVar[str] = "ridge"


class FIRTriangular(_FixedPenaltyFIR):
    """FIR with the triangular penalty of eqs. 7.11-7.12 (``"fir_triangular"``)."""

    fixed_penalty: ClassVar[str] = "triangular"


class FIRDifferenceTriangular(_FixedPenaltyFIR):
    """FIR with the difference-triangular penalty of eqs. 7.13-7.14
    (``"fir_difference_triangular"``)."""

    fixed_penalty: ClassVar[str] = "difference-triangular"
