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

from typing import Any, ClassVar

import torch
from torch import Tensor

from torchrr._checks import check_choice, check_int, check_positive
from torchrr.nn.regressors.base import LinearRegressor, check_xy, ridge_filters, svd_flipped
from torchrr.nn.regressors.paths import AlphaPath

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


def _penalty_root(penalty: str, size: int, dtype: torch.dtype, device: Any) -> Tensor:
    """Lower-triangular ``G`` with ``G'G = M`` for one channel's lag axis."""
    eye = torch.eye(size, dtype=dtype, device=device)
    if penalty == "ridge":
        return eye
    lags = torch.arange(size, dtype=dtype, device=device)
    sqrt_w = torch.diag((lags - size // 2).abs().add(1).sqrt())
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


def _standard_form(X: Tensor, penalty: str, channels: int) -> tuple[Tensor, Tensor]:
    """``X G^-1`` per channel block and ``G^-1`` (s, s), turning the penalty into ridge.

    With ``beta~ = G beta``, ``||Y - X beta||^2 + alpha^2 ||G beta||^2`` becomes a ridge
    problem in ``X G^-1``; G is triangular with a positive diagonal, so always invertible.
    """
    n, p = X.shape
    size = p // channels
    g = _penalty_root(penalty, size, X.dtype, X.device)
    g_inv = torch.linalg.solve_triangular(
        g, torch.eye(size, dtype=X.dtype, device=X.device), upper=False
    )
    return (X.reshape(n, channels, size) @ g_inv).reshape(n, p), g_inv


def _standard_svd(X: Any, Y: Tensor, penalty: str) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """SVD of the standard-form windows: ``U``, ``s``, ``G^-1 V`` and ``U'Y``.

    X is ``(n, o, s)`` (the lag axis apart, so the penalty acts per channel) or ``(n, s)``.
    """
    X, channels = lag_blocks(X)
    X, Y = check_xy(X, Y)
    xt, g_inv = _standard_form(X, penalty, channels)
    u, s, v, _ = svd_flipped(xt)
    return u, s, _back(v, g_inv, channels), u.mT @ Y


def _back(v: Tensor, g_inv: Tensor, channels: int) -> Tensor:
    """Map standard-form coefficients ``(p, k)`` back: ``G^-1 v`` per channel block."""
    p, k = v.shape
    return (g_inv @ v.reshape(channels, p // channels, k)).reshape(p, k)


class FIR(LinearRegressor):
    """Non-causal FIR inverse model with a Tikhonov penalty (eqs. 7.8-7.15).

    Solves ``(X'X + alpha^2 M) coef = X'Y`` (eq. 3.21) through the SVD of the standard-form
    matrix ``X G^-1`` (``G'G = M``), which avoids squaring the condition number. See the
    module docstring for the penalties and the "centre" target.

    Args:
        alpha: Regularisation constant ``>= 0`` in singular-value units.
        penalty: ``"ridge"``, ``"triangular"`` or ``"difference-triangular"``.

    Shape:
        - fit: X ``(n, o, s)`` windows (or ``(n, s)`` for one channel), Y ``(n, q)`` drives at
          the window centres.
        - forward: ``(..., o*s) -> (..., q)``.
    """

    regularisation: ClassVar[str] = "alpha"
    target: ClassVar[str] = "centre"

    def __init__(self, alpha: float = 1.0, penalty: str = "ridge") -> None:
        super().__init__()
        self.alpha = check_positive(alpha, "alpha", allow_zero=True)
        self.penalty = check_choice(penalty, "penalty", PENALTIES)

    def extra_repr(self) -> str:
        return f"alpha={self.alpha:g}, penalty={self.penalty!r}"

    def fit(self, X: Tensor, Y: Tensor) -> FIR:
        """Fit ``coef_`` (o*s, q) from windows X (n, o, s) and centre targets Y (n, q)."""
        _, s, weights, loadings = _standard_svd(X, Y, self.penalty)
        self.coef_ = (weights * ridge_filters(s, self.alpha)) @ loadings
        return self

    @classmethod
    def _path_class(cls) -> type[FIRPath]:
        return FIRPath


class FIRPath(AlphaPath):
    """FIR for a whole grid of alpha from one SVD of the standard-form matrix ``X G^-1``.

    ``default_grid`` uses that matrix's singular values (section 7.1 range). Window
    predictions are centre samples, which the pipeline places rather than ADA-merges.

    Buffers: ``singular_values_`` ``(K,)``, ``weights_ = G^-1 V`` ``(p, K)``,
    ``loadings_ = U'Y`` ``(K, q)``.

    Shape:
        - fit: X ``(n, o, s)`` (or ``(n, s)``), Y ``(n, q)``.
    """

    estimator = FIR

    def __init__(self, penalty: str = "ridge") -> None:
        super().__init__()
        self.penalty = check_choice(penalty, "penalty", PENALTIES)

    def extra_repr(self) -> str:
        return f"penalty={self.penalty!r}"

    def fit(self, X: Tensor, Y: Tensor) -> FIRPath:
        """Decompose the standard-form windows once (X ``(n, o, s)`` or ``(n, s)``)."""
        _, self.singular_values_, self.weights_, self.loadings_ = _standard_svd(X, Y, self.penalty)
        return self


class _FixedPenaltyFIR(FIR):
    """An :class:`FIR` whose penalty is part of the class, so grids can name it."""

    fixed_penalty: ClassVar[str] = "ridge"

    def __init__(self, alpha: float = 1.0) -> None:
        super().__init__(alpha, self.fixed_penalty)

    def path(self) -> FIRPath:
        """An unfitted path over alpha for this class's penalty."""
        return FIRPath(self.fixed_penalty)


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
