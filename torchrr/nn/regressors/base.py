"""Shared machinery of the closed-form regressors: fitted buffers, SVD helpers, validation.

Every regressor here is linear, ``Y_hat = X @ coef_``, and its coefficient is a sum of rank-one
terms ``coef = sum_k f_k a_k b_k'`` whose filter factors ``f_k`` depend on the
hyper-parameter only (dissertation eqs. 3.19, 3.22, 3.35 and 3.44). That shared form is what
lets :mod:`torchrr.nn.regressors.paths` predict a whole grid from one decomposition.

Inputs are assumed standardized (eqs. 3.50-3.52, e.g. with ``Standardize``): as in chapter 3
there is no intercept.
"""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Callable
from typing import Any, ClassVar

import torch
from torch import Tensor, nn

from torchrr._checks import (
    check_fitted,
    check_int,
    check_same_dtype_device,
    check_tensor,
)
from torchrr.functional import psd_eigh
from torchrr.params import Params

__all__ = [
    "DECOMPOSITIONS",
    "FittedModule",
    "GRAM_RESOLUTION",
    "LatentRankError",
    "LatentRegressor",
    "LatentSVDRegressor",
    "LinearRegressor",
    "StructuredRouteWarning",
    "check_n_components",
    "check_decomposition",
    "check_rtol",
    "check_xy",
    "decomposition_repr",
    "factor_svd_flipped",
    "gram_eigh_flipped",
    "gram_route",
    "gram_svd_flipped",
    "matrix_rank_tol",
    "retained_rank",
    "ridge_filters",
    "svd_fallback_windows",
    "svd_flipped",
    "thin_svd",
    "warn_structured_fallback",
]

#: Ways of computing the thin SVD of X accepted by ``decomposition=`` (see :func:`thin_svd`);
#: ``"structured"`` decomposes ``X_s'X_s`` built from the signals (see :func:`gram_route`).
DECOMPOSITIONS: tuple[str, ...] = ("svd", "gram", "structured")

#: Largest relative resolution ``sqrt(min(n, p) eps)`` of the Gram route that
#: :func:`gram_route` accepts for a numerically rank-deficient X (see there).
GRAM_RESOLUTION: float = 1e-5


class FittedModule(nn.Module):
    """A module whose fitted tensors are buffers that start as ``None``.

    ``None`` buffers are left out of ``state_dict()``, so a fresh, unfitted instance would
    otherwise reject the keys of a fitted one; ``_load_from_state_dict`` allocates them first.
    """

    _fitted_buffers: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        super().__init__()
        for name in self._fitted_buffers:
            self.register_buffer(name, None)

    def _load_from_state_dict(
        self,
        state_dict: dict[str, Any],
        prefix: str,
        local_metadata: dict[str, Any],
        strict: bool,
        missing_keys: list[str],
        unexpected_keys: list[str],
        error_msgs: list[str],
    ) -> None:
        for name in self._fitted_buffers:
            key = prefix + name
            if key in state_dict and self._buffers.get(name) is None:
                value = state_dict[key]
                self._buffers[name] = torch.empty_like(value, device=value.device)
        super()._load_from_state_dict(
            state_dict, prefix, local_metadata, strict, missing_keys, unexpected_keys, error_msgs
        )


def matrix_rank_tol(s: Tensor, shape: tuple[int, ...]) -> float:
    """Singular-value cutoff below which a direction counts as numerically null.

    This is numpy's ``matrix_rank`` default, ``s_max * max(n, p) * eps`` (also LAPACK's and
    Numerical Recipes' choice): singular values below it are indistinguishable from rounding
    errors of the factorisation of an ``n x p`` matrix in this dtype.
    """
    if s.numel() == 0:
        return 0.0
    return float(s[0]) * max(shape) * torch.finfo(s.dtype).eps


def svd_flipped(a: Tensor) -> tuple[Tensor, Tensor, Tensor, int]:
    """Thin SVD ``a = U diag(s) V'`` with deterministic signs, and the numerical rank.

    Signs follow scikit-learn's ``svd_flip`` (u-based): in every column of ``U`` the entry of
    largest magnitude is made positive, and the matching row of ``V'`` flips with it. The
    factors are truncated to the rank given by :func:`matrix_rank_tol`.

    Shape:
        - a: ``(n, p)``.
        - output: ``U (n, k)``, ``s (k,)``, ``V (p, k)`` and ``k``, the numerical rank.
    """
    u, s, vh = torch.linalg.svd(a, full_matrices=False)
    signs = _flip_signs(u)
    u = u * signs
    vh = vh * signs[:, None]
    rank = int((s > matrix_rank_tol(s, tuple(a.shape))).sum())
    return u[:, :rank], s[:rank], vh[:rank].mT, rank


def _flip_signs(u: Tensor) -> Tensor:
    """Signs making the largest-magnitude entry of every column of ``u`` positive."""
    idx = u.abs().argmax(dim=0)
    signs = torch.sign(u.gather(0, idx[None]).squeeze(0))
    return torch.where(signs == 0, torch.ones_like(signs), signs)


def gram_rank_tol(s_max: float, shape: tuple[int, ...], dtype: torch.dtype) -> float:
    """Singular-value cutoff of :func:`gram_svd_flipped`: ``s_max * sqrt(min(n, p) * eps)``.

    The eigenvalues of the Gram matrix carry absolute errors of about ``eps * s_max^2`` (times
    a modest factor of its order ``min(n, p)``), so ``s_i = sqrt(lambda_i)`` has relative error
    about ``eps * (s_max / s_i)^2``; at this cutoff that is ``1 / min(n, p)`` and below it the
    component is dominated by rounding.
    """
    return s_max * (min(shape) * torch.finfo(dtype).eps) ** 0.5


def gram_svd_flipped(a: Tensor) -> tuple[Tensor, Tensor, Tensor, int]:
    """Thin SVD of ``a`` via the eigendecomposition of its Gram matrix, signs of svd_flipped.

    For ``n >= p``: ``a'a = V diag(lambda) V'`` (``torch.linalg.eigh``), ``s = sqrt(lambda)``
    and ``U = a V / s``; for ``n < p`` the roles swap (``a a'`` gives ``U``, ``V = a'U / s``).
    A ``p x p`` product and eigendecomposition cost far less than a bidiagonalising SVD
    when ``n >> p`` (about 7x at 7000 x 3850 on a CPU).

    Accuracy trade-off: forming ``a'a`` squares the condition number. Singular values and
    vectors of component ``i`` carry relative errors of about ``eps * (s_max / s_i)^2``
    instead of the SVD's ``eps * s_max / s_i``, so components with ``s_i`` below about
    ``s_max * sqrt(eps)`` (``1.5e-8 * s_max`` in float64, ``3.5e-4 * s_max`` in float32) are
    lost. They are dropped: the returned rank counts the ``s_i`` above
    :func:`gram_rank_tol`, ``s_max * sqrt(min(n, p) * eps)``, which is lower than the SVD
    rank whenever ``s_max / s_min`` exceeds about ``1 / sqrt(min(n, p) * eps)`` (``1.1e6`` for
    ``p = 3850`` in float64). On well-conditioned ``a`` the factors equal
    :func:`svd_flipped`'s to about ``eps * (s_max / s_min)^2`` (for distinct singular values).

    Shape:
        - a: ``(n, p)``.
        - output: ``U (n, k)``, ``s (k,)``, ``V (p, k)`` and ``k``, the retained rank.
    """
    n, p = a.shape
    tall = n >= p
    gram = a.mT @ a if tall else a @ a.mT
    evals, vecs = torch.linalg.eigh(gram)
    evals, vecs = evals.flip(0), vecs.flip(1)  # descending, as the SVD
    s = evals.clamp_min(0).sqrt()
    if s.numel() == 0:
        return a.new_zeros(n, 0), s, a.new_zeros(p, 0), 0
    rank = int((s > gram_rank_tol(float(s[0]), (n, p), a.dtype)).sum())
    s, vecs = s[:rank], vecs[:, :rank]
    if tall:
        v = vecs
        u = (a @ v) / s
    else:
        u = vecs
        v = (a.mT @ u) / s
    signs = _flip_signs(u)
    return u * signs, s, v * signs, rank


def gram_eigh_flipped(
    gram: Tensor, n: int, rtol: float | None = None
) -> tuple[Tensor, Tensor, int, str, int]:
    """Singular values and right singular vectors of X from ``gram = X'X`` alone.

    ``X'X = V diag(lambda) V'``, ``s = sqrt(lambda)`` in descending order, truncated to the
    rank that :func:`gram_rank_tol` resolves. The eigenpairs come from
    :func:`torchrr.functional.gram_eigh`: eigh of the ``r x r`` Gram of the pivoted Cholesky
    factor where its Schur complement lies below that resolution (numerically rank-deficient
    float64 Gram matrices on the CPU), else ``torch.linalg.eigh``; only the eigenvectors
    kept are formed. Signs make the entry of
    largest magnitude of every column of ``V`` positive (``U`` is never formed, so this is not
    :func:`svd_flipped`'s U-based rule; products ``V f(s) U'Y`` do not depend on signs).

    Args:
        gram: the Gram matrix of an ``n x p`` matrix X.
        n: the number of rows of X (it enters the rank cutoff).
        rtol: a relative cutoff asked for (see :func:`retained_rank`); it also enters the
            route's test (:func:`gram_route`). The factors are truncated to it.

    Returns:
        ``s (k,)``, ``V (p, k)``, ``k``, the route :func:`gram_route` chose for this
        spectrum (``"eigh"`` or ``"svd"``) and the number of components the Gram resolved
        (``k`` or more: ``rtol`` may cut further).

    Shape:
        - gram: ``(p, p)``.
    """
    p = gram.shape[0]
    noise_floor = min(n, p) * torch.finfo(gram.dtype).eps  # gram_rank_tol, squared
    vector_floor = max(noise_floor, 0.0 if rtol is None else rtol**2)
    evals, vecs = psd_eigh.gram_eigh(gram, noise_floor, vector_floor)
    s = evals.clamp_min(0).sqrt()
    if p == 0 or float(s[0]) == 0.0:
        return s[:0], vecs[:, :0], 0, "eigh", 0
    resolved = int((s > gram_rank_tol(float(s[0]), (n, p), gram.dtype)).sum())
    route = gram_route(resolved, (n, p), gram.dtype, rtol)
    rank = retained_rank(s[:resolved], rtol)
    v = vecs[:, :rank]
    return s[:rank], v * _flip_signs(v), rank, route, resolved


def factor_svd_flipped(
    r: Tensor, n: int, rtol: float | None = None
) -> tuple[Tensor, Tensor, Tensor, int]:
    """Thin SVD of X from the triangular factor of ``X = QR``: ``R = U_R diag(s) V'``.

    X has R's singular values and right singular vectors, to the SVD of X's own accuracy
    (:mod:`torchrr.functional.window_qr`), and its left ones are ``Q U_R``, so
    ``U'Y = U_R' (Q'Y)``. The rank is the SVD's (:func:`matrix_rank_tol` of the ``n x p`` X),
    then ``rtol`` (:func:`retained_rank`). Signs make the entry of largest magnitude of every
    column of ``V`` positive, as :func:`gram_eigh_flipped` does (products
    ``V f(s) U_R' Q'Y`` do not depend on them).

    Args:
        r: R ``(k, p)``, ``k = min(n, p)``.
        n: the number of rows of X.
        rtol: a relative cutoff, or ``None``.

    Returns:
        ``U_R (k, K)``, ``s (K,)``, ``V (p, K)`` and the rank ``K``.
    """
    u, s, vh = torch.linalg.svd(r, full_matrices=False)
    rank = int((s > matrix_rank_tol(s, (n, r.shape[1]))).sum())
    rank = retained_rank(s[:rank], rtol)
    v = vh[:rank].mT
    signs = _flip_signs(v)
    return u[:, :rank] * signs, s[:rank], v * signs, rank


def gram_route(
    rank: int, shape: tuple[int, int], dtype: torch.dtype, rtol: float | None = None
) -> str:
    """Whether the eigendecomposition of ``X'X`` is accurate enough (``"eigh"``), or not
    (``"svd"``: decompose X itself).

    The test, on the spectrum that ``eigh`` measured:

    1. **Every component resolved** (``rank == min(n, p)``, i.e. the measured condition number
       ``s_max / s_min`` is below ``1 / sqrt(min(n, p) eps)``): the Gram route keeps what the
       SVD keeps, each component to a relative accuracy ``eps (s_max / s_i)^2 < 1 / min(n,
       p)`` (:func:`gram_svd_flipped`): ``"eigh"``.
    2. **Rank-deficient X** (components below ``s_max sqrt(min(n, p) eps)`` are dropped, see
       :func:`gram_rank_tol`): ``"eigh"`` only if that resolution is at most
       :data:`GRAM_RESOLUTION` (``1e-5``). The dropped components then lie below
       ``c = 1e-5 s_max``, and those kept near ``c`` carry errors of order one; a ridge
       constant ``alpha`` sees both with weight about ``(c / alpha)^2``, so the path agrees
       with the SVD's wherever ``alpha >> c``, and PCR agrees for the latent variables
       well above ``c`` (``benchmarks/scale.py``, noise-free nonlinear quarter car, p = 1000,
       ``c = 4.7e-7 s_max``: 1e-11 for ``alpha >= 1e-2 s_max``, 3e-7 for ``>= 1e-4 s_max``,
       1e-3 for ``>= 1e-6 s_max`` and 4e-2 at the grid's smallest constant, ``s_min *
       1e-5``; about ``1e-2 (c / alpha)^2``). With 1 % sensor noise every component is
       resolved (case 1) and the whole path agrees. In float64 the
       resolution is ``1.5e-8 sqrt(min(n, p))``, below ``1e-5`` for ``min(n, p) < 4.5e5``:
       band-limited responses, whose rank is about half of p, take the Gram route. In
       float32 it is ``3.5e-4 sqrt(min(n, p))``, far above: eigenvectors then carry errors
       of order one on the dropped scale and ridge predictions were measured 42 % off at
       ``s = 2000``, so ill-conditioned float32 windows are decomposed by the SVD of X.
    3. **A cutoff asked for** (``rtol``, see :func:`retained_rank`), in place of case 2:
       ``"eigh"`` if ``rtol`` is at least the resolution, since every component kept is then
       above ``rtol s_max`` and accurate to ``eps / rtol^2 <= 1 / min(n, p)``, and the SVD
       drops the same ones; ``"svd"`` if the resolution is above ``rtol`` while the Gram
       dropped components (some of them may lie above ``rtol s_max``).

    Args:
        rank: the components :func:`gram_eigh_flipped` resolved.
        shape: ``(n, p)`` of X.
        dtype: the dtype of the Gram matrix.
        rtol: the relative cutoff asked for, or ``None``.
    """
    full = min(shape)
    if rank >= full:
        return "eigh"
    resolution = (full * torch.finfo(dtype).eps) ** 0.5
    return "eigh" if resolution <= (GRAM_RESOLUTION if rtol is None else rtol) else "svd"


def decomposition_repr(decomposition: str, rtol: float | None) -> str:
    """The ``extra_repr`` part of the decomposition options that differ from the defaults.

    Args:
        decomposition: the ``decomposition=`` argument (``"svd"`` is the default).
        rtol: the ``rtol=`` argument (``None`` is the default).

    Returns:
        ``"decomposition='gram', rtol=1e-05"``-like text, empty for the defaults.
    """
    parts = [] if decomposition == "svd" else [f"decomposition={decomposition!r}"]
    return ", ".join(parts + ([] if rtol is None else [f"rtol={rtol:g}"]))


def warn_structured_fallback(message: str, what: str, stacklevel: int = 4) -> None:
    """Warn (:class:`StructuredRouteWarning`) that a structured fit decomposes ``what``
    because :func:`gram_route` refused its Gram matrix for the reason ``message``."""
    warnings.warn(
        f"{message}: decomposing the windows by the {what} instead.",
        StructuredRouteWarning,
        stacklevel=stacklevel,
    )


def svd_fallback_windows(
    message: str, windows: Callable[[], tuple[Tensor, Tensor]] | None, what: str
) -> tuple[Tensor, Tensor]:
    """The windows a structured fit decomposes instead, when :func:`gram_route` refused its
    Gram matrix and no triangular factor was given: warn (:class:`StructuredRouteWarning`)
    and return ``windows()``.

    Args:
        message: why the Gram route was refused.
        windows: returns ``(X, Y)``, or ``None``.
        what: the decomposition taken instead, e.g. ``"SVD of X"``.

    Raises:
        ValueError: without ``windows``.
    """
    if windows is None:
        raise ValueError(
            f"{message}; pass factor= (the streamed QR factor of the windows, "
            f"torchrr.functional.window_triangular_factor) or windows= for the {what}, or "
            "use float64."
        )
    warn_structured_fallback(message, what, stacklevel=5)
    return windows()


def check_rtol(value: Any) -> float | None:
    """Validate an ``rtol=`` argument: ``None`` or a real number in ``[0, 1)``.

    ``0`` keeps every component the SVD of X resolves, so a structured fit then decomposes
    X by its SVD whenever the Gram dropped any (:func:`gram_route`); ``None`` lets each route
    keep what it resolves.

    Returns:
        ``value`` as a float, or ``None``.

    Raises:
        TypeError: for a non-number (booleans included).
        ValueError: outside ``[0, 1)`` or NaN.
    """
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"rtol must be None or a real number, got {value!r}.")
    value = float(value)
    if not 0.0 <= value < 1.0:
        raise ValueError(f"rtol must lie in [0, 1), got {value!r}.")
    return value


def retained_rank(s: Tensor, rtol: float | None) -> int:
    """Components of the descending singular values ``s`` kept under the cutoff
    ``rtol * s_max``: all of ``s`` for ``None``.

    A route-independent cutoff: the SVD of X resolves singular values down to
    :func:`matrix_rank_tol`, the Gram route down to :func:`gram_rank_tol`, so their ranks,
    and the grids spaced by them (eq. 5.1, section 7.1), differ. With one ``rtol`` above
    both, they keep the same components.

    Args:
        s: singular values in descending order ``(K,)``.
        rtol: the relative cutoff, or ``None``.

    Returns:
        The number of leading entries of ``s`` above ``rtol * s[0]``.
    """
    if rtol is None or s.numel() == 0:
        return int(s.numel())
    return int((s > rtol * float(s[0])).sum())


def ridge_filters(s: Tensor, alpha: Any) -> Tensor:
    """Ridge filter factors ``s / (s^2 + alpha^2)`` (eq. 3.23) without overflow.

    Evaluated as ``1 / (s + alpha * (alpha / s))``, which is the same number but forms no
    square: ``alpha = 1e300`` gives factors that underflow to ``0`` (the ridge limit,
    ``coef -> 0``) instead of an ``OverflowError`` or ``inf / inf``, and ``alpha = 0`` gives
    ``1 / s`` exactly (the pseudo-inverse). ``s`` holds the retained singular values, all
    ``> 0``.

    Args:
        s: singular values.
        alpha: one ridge constant (a real number) or a tensor of them.

    Shape:
        - s: ``(K,)``; alpha: scalar or ``(G, 1)``.
        - output: ``(K,)``, or ``(G, K)`` for ``(G, 1)`` alphas.
    """
    return 1.0 / (s + alpha * (alpha / s))


def check_decomposition(value: Any) -> str:
    """Validate a ``decomposition=`` argument (one of :data:`DECOMPOSITIONS`)."""
    if value not in DECOMPOSITIONS:
        raise ValueError(
            f"decomposition must be one of {', '.join(map(repr, DECOMPOSITIONS))}, got {value!r}."
        )
    return value


def thin_svd(
    a: Tensor, decomposition: str = "svd", rtol: float | None = None
) -> tuple[Tensor, Tensor, Tensor, int]:
    """Thin, sign-flipped, rank-truncated SVD by :func:`svd_flipped` or :func:`gram_svd_flipped`.

    Args:
        a: The matrix.
        decomposition: ``"svd"`` (LAPACK SVD, accurate to ``eps * s_max / s_i``) or ``"gram"``
            (eigendecomposition of the Gram matrix: faster for ``n >> p``, accurate to
            ``eps * (s_max / s_i)^2``, and drops components below ``s_max * sqrt(min(n, p) *
            eps)``). ``"structured"`` needs the Gram matrix, not X: the paths take it by
            ``fit_gram`` (here it falls back to ``"svd"``, as an explicit X is at hand).
        rtol: also drop the singular values at or below ``rtol * s_max``
            (:func:`retained_rank`). With ``"gram"``, an ``rtol`` below the Gram's
            resolution (see :func:`gram_route`) takes the SVD instead, with a
            :class:`StructuredRouteWarning`, so that every route keeps the same components.

    Shape:
        - a: ``(n, p)``.
        - output: ``U (n, k)``, ``s (k,)``, ``V (p, k)`` and ``k``.
    """
    if check_decomposition(decomposition) == "gram":
        u, s, v, resolved = gram_svd_flipped(a)
        if rtol is not None and gram_route(resolved, tuple(a.shape), a.dtype, rtol) == "svd":
            # The Gram may have dropped components above rtol * s_max: X is at hand.
            warnings.warn(
                f"The Gram matrix of the {tuple(a.shape)} matrix resolves {resolved} "
                f"components in {a.dtype}, fewer than rtol={rtol:g} asks for: decomposing it "
                "by its SVD instead.",
                StructuredRouteWarning,
                stacklevel=3,
            )
            u, s, v, _ = svd_flipped(a)
    else:
        u, s, v, _ = svd_flipped(a)
    k = retained_rank(s, rtol)
    return u[:, :k], s[:k], v[:, :k], k


def check_xy(x: Any, y: Any) -> tuple[Tensor, Tensor]:
    """Validate the 2-D training pair ``X (n, p)``, ``Y (n, r)`` of a regressor's ``fit``.

    Returns the pair detached from autograd: fitted buffers are constants and keep no graph
    of the inputs, even when those require grad.
    """
    check_tensor(x, "X", ndim=2)
    check_tensor(y, "Y", ndim=2)
    check_same_dtype_device(("X", x), ("Y", y))
    if x.shape[0] != y.shape[0]:
        raise ValueError(
            f"X and Y must have the same number of rows (windows), got X {tuple(x.shape)} "
            f"and Y {tuple(y.shape)}."
        )
    if x.shape[0] < 1 or x.shape[1] < 1 or y.shape[1] < 1:
        raise ValueError(f"X and Y must be non-empty, got {tuple(x.shape)}, {tuple(y.shape)}.")
    return x.detach(), y.detach()


class StructuredRouteWarning(UserWarning):
    """The Gram matrix was too ill-conditioned for its dtype (:func:`gram_route`): the
    ``"structured"`` decomposition fell back to the SVD of the window matrix."""


class LatentRankError(ValueError):
    """``n_components`` exceeds the latent variables that the fitted data offer.

    A ``ValueError`` that carries the numbers, so that a caller (a search that skips the
    cell, a refit that clamps it) need not parse the message.

    Attributes:
        n_components: the requested number of latent variables.
        bound: the number available (a numerical rank).
    """

    def __init__(self, message: str, *, n_components: int, bound: int) -> None:
        super().__init__(message)
        self.n_components = n_components
        self.bound = bound


def check_n_components(value: int, bound: int, what: str) -> None:
    """Raise :class:`LatentRankError` when ``n_components`` exceeds the available rank;
    never clip silently."""
    if value > bound:
        raise LatentRankError(
            f"n_components={value} exceeds the number of available latent variables, "
            f"{bound} ({what}); choose n_components <= {bound}.",
            n_components=value,
            bound=bound,
        )


class LinearRegressor(Params, FittedModule):
    """Base of the closed-form maps: ``forward(X) = X @ coef_``.

    Subclasses set the class attributes ``regularisation`` (the name of the hyper-parameter a
    path sweeps) and ``target`` (``"window"``: predicts whole windows that are merged;
    ``"centre"``: predicts the sample at the window centre), implement ``fit`` and name their
    path class in ``_path_class``. Hyper-parameters are read back by ``get_params`` (see
    :class:`torchrr.params.Params`).

    Shape:
        - input: ``(..., p)``.
        - output: ``(..., r)``.
    """

    regularisation: ClassVar[str]
    target: ClassVar[str] = "window"
    _fitted_buffers: ClassVar[tuple[str, ...]] = ("coef_",)
    coef_: Tensor | None

    def forward(self, X: Tensor) -> Tensor:
        """Predict ``X @ coef_``.

        Shape:
            - X: ``(..., p)``.
            - output: ``(..., r)``.
        """
        check_fitted(self, "coef_")
        check_tensor(X, "X")
        check_same_dtype_device(("coef_", self.coef_), ("X", X))
        if X.ndim < 1 or X.shape[-1] != self.coef_.shape[0]:
            raise ValueError(
                f"X must have {self.coef_.shape[0]} columns (the fitted p), got shape "
                f"{tuple(X.shape)}."
            )
        return X @ self.coef_

    def path(self) -> nn.Module:
        """An unfitted regularisation path with this regressor's other hyper-parameters.

        The path sweeps ``regularisation`` (its value here is ignored) and keeps the rest,
        e.g. ``Ridge(decomposition="gram").path()`` decomposes by ``"gram"``.
        """
        params = self.get_params(deep=False)
        params.pop(self.regularisation)
        return self._path_class()(**params)

    @classmethod
    def _path_class(cls) -> type[nn.Module]:
        raise TypeError(f"{cls.__name__} names no regularisation path class.")


class LatentRegressor(LinearRegressor):
    """Base of the regressors regularised by a number of latent variables L.

    Args:
        n_components: ``L >= 1``; checked against the available rank at ``fit`` (never
            clipped).
    """

    regularisation: ClassVar[str] = "n_components"
    target: ClassVar[str] = "window"

    def __init__(self, n_components: int = 1) -> None:
        super().__init__()
        self.n_components = check_int(n_components, "n_components", minimum=1)

    def extra_repr(self) -> str:
        return f"n_components={self.n_components}"


class LatentSVDRegressor(LatentRegressor):
    """Base of the latent-variable regressors built on thin SVDs (PCR, SBTR).

    Args:
        n_components: ``L >= 1``; checked against the available rank at ``fit``.
        decomposition: how the SVDs are computed (see :func:`thin_svd` and
            :class:`~.paths.DecompositionOption`).
        rtol: the relative singular-value cutoff (see :func:`retained_rank`).
    """

    def __init__(
        self, n_components: int = 1, decomposition: str = "svd", rtol: float | None = None
    ) -> None:
        super().__init__(n_components)
        self.decomposition = check_decomposition(decomposition)
        self.rtol = check_rtol(rtol)

    def extra_repr(self) -> str:
        extra = decomposition_repr(self.decomposition, self.rtol)
        return super().extra_repr() + (f", {extra}" if extra else "")
