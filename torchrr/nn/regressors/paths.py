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

Window predictions are then ``(X @ weights_) * F[g] @ loadings_`` and the ADA-merged ones come
from :func:`torchrr.functional.lowrank.ada_lowrank` in one FFT pass for all grid values.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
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
from torchrr.functional.lowrank import ada_lowrank, window_scores
from torchrr.nn.regressors.base import (
    FittedModule,
    LinearRegressor,
    check_decomposition,
    check_xy,
    thin_svd,
)

__all__ = [
    "AlphaPath",
    "DecompositionOption",
    "LatentPath",
    "RegularisationPath",
    "alpha_grid",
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


def _as_column_vector(v: Any, name: str, r: int, like: Tensor) -> Tensor:
    check_tensor(v, name)
    check_same_dtype_device(("X", like), (name, v))
    if v.numel() not in (1, r):
        raise ValueError(
            f"{name} must hold one value per target column ({r}) or a single value, got "
            f"shape {tuple(v.shape)}."
        )
    return v.reshape(-1).expand(r)


class RegularisationPath(FittedModule):
    """Base of the paths: stores one decomposition and predicts for any grid.

    Buffers (after ``fit``): ``singular_values_`` ``(K,)``, ``weights_`` ``(p, K')`` and
    ``loadings_`` ``(K', r)``; see the module docstring for what they hold per method.
    """

    estimator: ClassVar[type[LinearRegressor]]
    _fitted_buffers: ClassVar[tuple[str, ...]] = ("singular_values_", "weights_", "loadings_")
    singular_values_: Tensor | None
    weights_: Tensor | None
    loadings_: Tensor | None

    # -- to implement -------------------------------------------------------------------
    def _decompose(self, X: Tensor, Y: Tensor) -> None:
        raise NotImplementedError

    def _filters(self, grid: Sequence[Any]) -> Tensor:
        raise NotImplementedError

    def default_grid(self) -> list:
        """The dissertation's grid for this method (eq. 5.1 or section 7.1)."""
        raise NotImplementedError

    def _make_estimator(self, value: Any) -> LinearRegressor:
        return self.estimator(value)

    # -- shared ---------------------------------------------------------------------------
    def fit(self, X: Tensor, Y: Tensor) -> RegularisationPath:
        """Decompose once.

        Shape:
            - X: ``(n, p)``.
            - Y: ``(n, r)``.
        """
        check_xy(X, Y)
        self._decompose(X, Y)
        return self

    @property
    def max_components_(self) -> int:
        """Number of latent variables available, ``L_max``."""
        check_fitted(self, "singular_values_")
        return int(self.singular_values_.numel())

    def _check_x(self, X: Tensor, ndim: int | None = None) -> Tensor:
        check_fitted(self, "weights_", "loadings_")
        check_tensor(X, "X", ndim=ndim)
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
        f = self._filters(grid)
        scores = X @ self.weights_
        return torch.stack([(scores * fg) @ self.loadings_ for fg in f])

    def predict_merged(
        self,
        X: Tensor,
        grid: Sequence[Any],
        *,
        size: int,
        stride: int,
        channels: int,
        length: int,
        y_scale: Tensor | None = None,
        y_offset: Tensor | None = None,
        fill: float = 0.0,
    ) -> Tensor:
        """ADA-merged predictions (``fold(Y_hat) / fold(ones)``) for every grid value.

        Before merging, each predicted column is unscaled as ``Y_hat * y_scale + y_offset``
        (the inverse of a per-column z-score). Both are folded into the rank-one terms, so the
        cost does not grow with the grid beyond one ``(G, K)`` matrix product.

        Args:
            X: Windows of B recordings, each of ``length`` samples.
            grid: Hyper-parameter values (see :meth:`default_grid`).
            size: Window length ``s``; the number of columns r must equal ``channels * size``.
            stride: Window step.
            channels: Number of target channels.
            length: Samples per recording.
            y_scale: Per-column scale, ``(r,)`` or one value; default 1.
            y_offset: Per-column offset, ``(r,)`` or one value; default 0.
            fill: Value of samples no window covers.

        Shape:
            - X: ``(B, n, p)``.
            - output: ``(G, B, channels, length)``.
        """
        if isinstance(X, Tensor) and X.ndim == 2:
            raise ValueError(
                f"X must be 3-D (B, n, p), got shape {tuple(X.shape)}; use X[None] for one "
                "recording."
            )
        self._check_x(X, ndim=3)
        self._check_merge(size, channels)
        # (W'X')' keeps the scores component-major, as the FFT over windows wants them.
        scores = (self.weights_.mT @ X.mT).mT
        return self._merge(scores, grid, size, stride, channels, length, y_scale, y_offset, fill)

    def predict_merged_signal(
        self,
        z: Tensor,
        grid: Sequence[Any],
        *,
        x_mean: Tensor | None,
        x_std: Tensor | None,
        size: int,
        stride: int,
        channels: int,
        length: int | None = None,
        y_scale: Tensor | None = None,
        y_offset: Tensor | None = None,
        fill: float = 0.0,
    ) -> Tensor:
        """:meth:`predict_merged` of the standardized windows of raw signals ``z``.

        Equals ``predict_merged(zscore(unfold(z, size, stride), x_mean, x_std), grid, ...)``
        (to about ``1e-12`` relative in float64, tested to ``1e-10``) without forming the
        window matrix: the scores ``X @ weights_`` are cross-correlations of each channel of
        ``z`` with the component filters, computed by FFT
        (:func:`~torchrr.functional.lowrank.window_scores`).
        The FFT route is used only when it is cheaper by the operation count of
        :func:`~torchrr.functional.lowrank.window_scores_use_fft` (long windows, many
        components); otherwise this falls back to unfolding ``z`` and the matrix product.
        Input and target windows share ``size`` and ``stride``. The correlation spectra are
        not reused by the ADA transform: only the ``n`` complete windows (every ``stride``-th
        lag) may enter the merge, a time-domain mask, so the scores return to the time
        domain in between (both transforms use the same FFT length).

        Args:
            z: Raw responses of B recordings with o channels, ``o * size = p``.
            grid: Hyper-parameter values (see :meth:`default_grid`).
            x_mean: Window-column means of the input z-score (``None``: 0).
            x_std: Window-column scales of the input z-score (``None``: 1).
            size: Window length ``s``; the number of columns r must equal ``channels * size``.
            stride: Window step.
            channels: Number of target channels.
            length: Samples per merged recording; default ``m``, the length of ``z``.
            y_scale: Per-column scale of the targets, ``(r,)`` or one value; default 1.
            y_offset: Per-column offset of the targets, ``(r,)`` or one value; default 0.
            fill: Value of samples no window covers.

        Shape:
            - z: ``(B, o, m)``.
            - x_mean, x_std: ``(p,)`` with ``p = o * size``.
            - output: ``(G, B, channels, length)``.
        """
        check_fitted(self, "weights_", "loadings_")
        check_tensor(z, "z", ndim=3)
        check_same_dtype_device(("weights_", self.weights_), ("z", z))
        size = check_int(size, "size", minimum=1)
        p = self.weights_.shape[0]
        if z.shape[1] * size != p:
            raise ValueError(
                f"z must have p / size = {p} / {size} channels (the fitted p), got shape "
                f"{tuple(z.shape)}."
            )
        self._check_merge(size, channels)
        scores = window_scores(z, self.weights_, size=size, stride=stride, mean=x_mean, std=x_std)
        length = z.shape[-1] if length is None else length
        return self._merge(scores, grid, size, stride, channels, length, y_scale, y_offset, fill)

    def _check_merge(self, size: int, channels: int) -> None:
        r = self.loadings_.shape[1]
        size = check_int(size, "size", minimum=1)
        channels = check_int(channels, "channels", minimum=1)
        if channels * size != r:
            raise ValueError(
                f"channels * size must equal the number of target columns r={r}, got "
                f"{channels} * {size} = {channels * size}."
            )

    def _merge(
        self,
        scores: Tensor,
        grid: Sequence[Any],
        size: int,
        stride: int,
        channels: int,
        length: int,
        y_scale: Tensor | None,
        y_offset: Tensor | None,
        fill: float,
    ) -> Tensor:
        """ADA of ``scores * F[g] @ loadings_``, unscaled; scores ``(B, n, K)``."""
        r = self.loadings_.shape[1]
        f = self._filters(grid)
        loadings = self.loadings_
        if y_scale is not None:
            loadings = loadings * _as_column_vector(y_scale, "y_scale", r, scores)
        kw = dict(size=size, stride=stride, channels=channels, length=length)
        out = ada_lowrank(scores, loadings, f, fill=fill, **kw)
        if y_offset is not None:
            # ADA of ones(n) * offset' is one more rank-one term, the same for every g and
            # recording; uncovered samples get fill + 0.
            offset = _as_column_vector(y_offset, "y_offset", r, scores)
            ones = scores.new_ones(1, scores.shape[1], 1)
            out = out + ada_lowrank(ones, offset[None], f.new_ones(1, 1), fill=0.0, **kw)
        return out

    def regressor(self, value: Any) -> LinearRegressor:
        """The fitted regressor for one grid value, from the stored decomposition."""
        check_fitted(self, "weights_", "loadings_")
        est = self._make_estimator(value)
        f = self._filters([value])[0]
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

    def _filters(self, grid: Sequence[Any]) -> Tensor:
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

    def _filters(self, grid: Sequence[Any]) -> Tensor:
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
        return s[None, :] / (s[None, :] ** 2 + alphas[:, None] ** 2)


class DecompositionOption:
    """Mixin of the paths whose one decomposition is a thin SVD of X (PCR and Ridge).

    Args:
        decomposition: ``"svd"`` (default) or ``"gram"`` (see :func:`~.base.thin_svd`).
    """

    estimator: ClassVar[type[LinearRegressor]]

    def __init__(self, decomposition: str = "svd") -> None:
        super().__init__()
        self.decomposition = check_decomposition(decomposition)

    def extra_repr(self) -> str:
        return "" if self.decomposition == "svd" else f"decomposition={self.decomposition!r}"

    def _make_estimator(self, value: Any) -> LinearRegressor:
        return self.estimator(value, decomposition=self.decomposition)

    def _thin_svd(self, X: Tensor) -> tuple[Tensor, Tensor, Tensor, int]:
        return thin_svd(X, self.decomposition)
