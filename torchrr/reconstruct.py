"""The reconstruction pipeline: window, scale, map, unscale, merge (dissertation ch. 4).

``ResponseReconstructor`` is the one pipeline of the library (the direct-inverse model of
sections 4.4-4.5): responses ``z`` are cut into windows, z-scored with statistics of the
training windows (eqs. 3.50-3.52), mapped to windows of the drive, unscaled and merged back
into a drive signal ``u_hat``. Its map is any ``nn.Module`` (see :mod:`torchrr.maps`): a
closed-form regressor fitted by :meth:`~ResponseReconstructor.fit`, or a trainable network
whose scalers :meth:`~ResponseReconstructor.fit_scalers` fits and which Lightning trains.

``ReconstructionPath`` is its regularisation-path counterpart: one decomposition per window
configuration, and reconstructed drives for a whole grid of latent-variable counts or ridge
constants (section 4.4.2) without decomposing again.

Every (drive, response) pair is passed drive first: ``fit(u, z)``.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import torch
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.functional import (
    EDGE,
    TriangularFactor,
    WindowSpec,
    ada_fir_taps,
    ada_path,
    ada_path_fir,
    ada_path_fir_is_cheaper,
    block_columns,
    merge,
    merge_block_columns,
    n_windows,
    unfold,
    window_moments,
    window_pairs,
    window_scores,
    window_triangular_factor,
)
from torchrr.maps import check_map, is_closed_form, map_target, path_max_components
from torchrr.nn import Standardize
from torchrr.nn.regressors import REGRESSORS, LinearRegressor, RegularisationPath
from torchrr.nn.regressors.paths import DecompositionOption
from torchrr.params import Params
from torchrr.recording import signal_data
from torchrr.signals import resample, resample_to_length

__all__ = [
    "ReconstructionPath",
    "ResampledReconstructor",
    "ResponseReconstructor",
    "as_recordings",
    "check_pairs",
    "resolve_regressor",
]

Recordings = Tensor | Sequence[Tensor]


def resolve_regressor(regressor: Any) -> nn.Module:
    """A regressor instance from an instance, a class, a name or a config mapping.

    Accepted: an ``nn.Module`` instance (returned as it is); a class; a lower-case registry
    name (``"pcr"``, ``"ridge"``, ...); the import path of a user's class
    (``"mypackage.models.MyRegressor"``); or a mapping ``{"class_path": ..., "init_args":
    {...}}`` as LightningCLI configs write it. Classes and names give an instance with
    default hyper-parameters, or ``init_args``.
    """
    if isinstance(regressor, Mapping):
        unknown = set(regressor) - {"class_path", "init_args"}
        if "class_path" not in regressor or unknown:
            raise ValueError(
                "A regressor mapping needs class_path and optionally init_args, got keys "
                f"{sorted(regressor)}."
            )
        cls = _regressor_class(regressor["class_path"])
        return cls(**dict(regressor.get("init_args") or {}))
    if isinstance(regressor, str) or isinstance(regressor, type):
        return _regressor_class(regressor)()
    if isinstance(regressor, nn.Module):
        return regressor
    raise TypeError(
        "regressor must be a regressor instance or class, an import path, a "
        f"{{class_path, init_args}} mapping or one of the names {', '.join(REGRESSORS)}, got "
        f"{regressor!r}."
    )


def _regressor_class(spec: str | type) -> type[nn.Module]:
    if isinstance(spec, type):
        cls = spec
    elif "." in spec:
        module, _, name = spec.rpartition(".")
        try:
            cls = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError) as err:
            raise ValueError(f"Cannot import the regressor class {spec!r}: {err}.") from None
    else:
        _checks.check_choice(spec.lower(), "regressor", REGRESSORS)
        cls = REGRESSORS[spec.lower()]
    if not (isinstance(cls, type) and issubclass(cls, nn.Module)):
        raise TypeError(f"{spec!r} is not an nn.Module class.")
    return cls


def as_recordings(x: Recordings, name: str) -> list[Tensor]:
    """Split a batch ``(B, C, m)`` or a sequence of ``(B_i, C, m_i)`` into ``(C, m_i)`` items.

    Recordings may have different lengths when given as a sequence; a
    :class:`torchrr.recording.Recording` stands for its data.
    """
    x = signal_data(x)
    items = [x] if isinstance(x, Tensor) else [signal_data(item) for item in x]
    _checks.check_nonempty(items, name)
    out: list[Tensor] = []
    for i, item in enumerate(items):
        label = f"{name}[{i}]" if len(items) > 1 else name
        _checks.check_batch(_checks.check_signal(item, label), label)
        out.extend(item.unbind(0))
    channels = {r.shape[0] for r in out}
    if len(channels) != 1:
        raise ValueError(
            f"All recordings in {name} must have the same channel count, got {channels}."
        )
    return out


def check_pairs(u: list[Tensor], z: list[Tensor], u_name: str = "u", z_name: str = "z") -> None:
    """Check that drives and responses pair up recording by recording."""
    if len(z) != len(u):
        raise ValueError(
            f"{z_name} has {len(z)} recording(s) but {u_name} has {len(u)}; give one drive per "
            "response recording."
        )
    for i, (ui, zi) in enumerate(zip(u, z)):
        if zi.shape[-1] != ui.shape[-1]:
            raise ValueError(
                f"Recording {i}: {z_name} has {zi.shape[-1]} samples but {u_name} has "
                f"{ui.shape[-1]}; drives and responses must be sampled at the same instants "
                "(resample one of them)."
            )
    _checks.check_same_dtype_device(
        *((f"{z_name}[{i}]", zi) for i, zi in enumerate(z)),
        *((f"{u_name}[{i}]", ui) for i, ui in enumerate(u)),
    )


def recording_pairs(u: Recordings, z: Recordings) -> tuple[list[Tensor], list[Tensor]]:
    """Drives and responses as checked lists of ``(q, m_i)`` and ``(o, m_i)`` recordings."""
    us, zs = as_recordings(u, "u"), as_recordings(z, "z")
    check_pairs(us, zs)
    return us, zs


def _finite_recordings(x: Tensor) -> tuple[Tensor, Tensor]:
    """``x`` with its non-finite recordings zeroed, and which they were.

    Shape:
        - x: ``(B, ...)``.
        - output: ``(B, ...)`` and a bool mask broadcastable to it, ``(B, 1, ..., 1)``.
    """
    bad = ~torch.isfinite(x).flatten(1).all(1)
    bad = bad.reshape(-1, *([1] * (x.ndim - 1)))
    return torch.where(bad, torch.zeros((), dtype=x.dtype, device=x.device), x), bad


def _takes_keyword(function: Callable[..., Any], name: str) -> bool:
    """Whether ``function`` accepts the keyword ``name`` (a user's ``fit_gram`` may not)."""
    params = inspect.signature(function).parameters.values()
    return any(p.name == name or p.kind is inspect.Parameter.VAR_KEYWORD for p in params)


def _edge_windows(z: Tensor, spec: WindowSpec) -> Tensor:
    """The first and the last window of ``z`` ``(B, o, m)``, laid out as :func:`unfold`'s rows:
    ``(B, 2, o * size)``; what a block merge with ``fill="edge"`` predicts whole."""
    size, start = spec.size, (n_windows(z.shape[-1], spec.size, spec.stride) - 1) * spec.stride
    pair = torch.stack([z[..., :size], z[..., start : start + size]], dim=1)
    return pair.reshape(z.shape[0], 2, -1)


def _kept_columns(spec: WindowSpec, channels: int, device: torch.device) -> Tensor:
    """Indices of the window columns a block merge reads, every channel's (channel-major)."""
    lo, hi = block_columns(spec.merge, spec.size, spec.stride)
    kept = torch.arange(lo, hi, device=device)
    return (torch.arange(channels, device=device)[:, None] * spec.size + kept).reshape(-1)


def _as_nan(x: Tensor, bad: Tensor) -> Tensor:
    """``x`` with the recordings flagged by :func:`_finite_recordings` set to NaN."""
    return torch.where(bad, torch.full((), float("nan"), dtype=x.dtype, device=x.device), x)


class _WindowedPipeline(Params, nn.Module):
    """What both pipelines share: the window spec, the scalers and the channel counts."""

    def __init__(self, window_size: int, stride: int | None, merge: str, fill: float | str) -> None:
        super().__init__()
        self.window_size = window_size
        self.stride = stride
        self.merge = merge
        self.fill = fill
        self.x_scaler = Standardize()
        self.y_scaler = Standardize()

    def _make_spec(self, target: str) -> WindowSpec:
        return WindowSpec(self.window_size, self.stride, self.merge, self.fill, target)

    @property
    def drive_channels(self) -> int:
        """Number of drive channels ``q`` seen by the fit."""
        _checks.check_fitted(self.y_scaler, "mean_")
        return self.y_scaler.mean_.numel() // self.spec.target_width(1)

    @property
    def response_channels(self) -> int:
        """Number of response channels ``o`` seen by the fit."""
        _checks.check_fitted(self.x_scaler, "mean_")
        return self.x_scaler.mean_.numel() // self.spec.size

    def training_windows(self, u: Recordings, z: Recordings) -> tuple[Tensor, Tensor]:
        """Unscaled training windows of every recording (none straddles two).

        Shape:
            - u: ``(B, q, m)`` or a sequence of ``(B_i, q, m_i)``; z likewise with ``o``.
            - output: ``X`` ``(N, o*s)`` and ``Y`` ``(N, q*s)`` (``(N, q)`` for centre
              targets).
        """
        us, zs = recording_pairs(u, z)
        return window_pairs(zs, us, self.spec)

    def fit_scalers(self, u: Recordings, z: Recordings) -> _WindowedPipeline:
        """Fit both scalers on the training windows; returns ``self``."""
        self._scaled_training_windows(u, z)
        return self

    def _scaled_training_windows(self, u: Recordings, z: Recordings) -> tuple[Tensor, Tensor]:
        X, Y = self.training_windows(u, z)
        self.x_scaler.fit(X)
        self.y_scaler.fit(Y)
        dtype = _checks.check_dtype(self._work_dtype(X.dtype), "The map's parameter dtype")
        if dtype != X.dtype:
            self.x_scaler.to(dtype)
            self.y_scaler.to(dtype)
            X, Y = X.to(dtype), Y.to(dtype)
        return self.x_scaler(X), self.y_scaler(Y)

    def _work_dtype(self, data_dtype: torch.dtype) -> torch.dtype:
        """The dtype the pipeline runs in: the map's parameters', else the data's."""
        return data_dtype

    def _fit_structured(self, model: Any, u: Recordings, z: Recordings) -> bool:
        """Fit the scalers and ``model`` from window moments, if its decomposition is
        ``"structured"``; returns whether it was.

        The column statistics and the products ``X_s'X_s``, ``X_s'Y_s`` (and ``Y_s'Y_s`` for
        a model with ``uses_target_gram``, SBTR) come from the signals
        (:func:`~torchrr.functional.window_moments`), so no window matrix is formed: memory
        is ``O(p^2)``. For the SVD fallback (see
        :func:`~torchrr.nn.regressors.base.gram_route`) ``model.fit_gram`` gets ``factor``,
        the windows' triangular factor streamed from the signals
        (:func:`~torchrr.functional.window_triangular_factor`, still ``O(p^2)``), where it
        takes that keyword, and ``windows`` (which forms them) in any case.
        """
        structured = getattr(model, "decomposition", None) == "structured"
        if not structured or not hasattr(model, "fit_gram"):
            return False
        us, zs = recording_pairs(u, z)
        target_gram = getattr(model, "uses_target_gram", False)  # SBTR decomposes Y as well
        size = self.spec.size
        mom = window_moments(
            zs, us, size, self.spec.stride, eps=self.x_scaler.eps, target_gram=target_gram
        )
        dtype = _checks.check_dtype(self._work_dtype(zs[0].dtype), "The map's parameter dtype")
        y_mean, y_std, cross = mom.y_mean, mom.y_std, mom.cross
        extra: dict[str, Any] = {}
        if self.spec.predicts_centre:
            # The centre target of each drive channel is one column of its drive window.
            centre = torch.arange(us[0].shape[0], device=cross.device) * size + size // 2
            y_mean, y_std, cross = y_mean[centre], y_std[centre], cross[:, centre]
            extra["channels"] = zs[0].shape[0]
        self.x_scaler.mean_, self.x_scaler.std_ = mom.x_mean.to(dtype), mom.x_std.to(dtype)
        self.y_scaler.mean_, self.y_scaler.std_ = y_mean.to(dtype), y_std.to(dtype)

        def windows() -> tuple[Tensor, Tensor]:
            Xs, Ys = self._scaled_training_windows(u, z)
            return self._fit_layout(Xs.detach()), Ys.detach()

        def factor(side: str) -> TriangularFactor:
            stride, xs, ys = self.spec.stride, self.x_scaler, self.y_scaler
            if side == "y":
                return window_triangular_factor(us, size, stride, ys.mean_, ys.std_)
            return window_triangular_factor(
                zs,
                size,
                stride,
                xs.mean_,
                xs.std_,
                u=us,
                u_mean=ys.mean_,
                u_std=ys.std_,
                centre=self.spec.predicts_centre,
            )

        if target_gram:
            extra["target_gram"] = mom.target_gram.to(dtype)
        if _takes_keyword(model.fit_gram, "factor"):
            extra["factor"] = factor  # O(p^2) fallback; windows() forms X
        model.fit_gram(mom.gram.to(dtype), cross.to(dtype), mom.n, windows=windows, **extra)
        return True

    def _fit_layout(self, X: Tensor) -> Tensor:
        """Centre-target maps see the lag axis apart, ``(n, o, s)`` (see torchrr.maps)."""
        if self.spec.predicts_centre:
            return X.reshape(X.shape[0], -1, self.spec.size)
        return X

    def _check_fitted(self) -> None:
        if self.x_scaler.mean_ is None:
            raise RuntimeError(
                f"{type(self).__name__} is not fitted yet: call .fit(u, z) (closed-form maps) "
                "or .fit_scalers(u, z) and train the map."
            )

    def _check_responses(self, z: Tensor) -> Tensor:
        self._check_fitted()
        _checks.check_signal(z, "z", channels=self.response_channels)
        return z.to(self.x_scaler.mean_.dtype)

    def extra_repr(self) -> str:
        s = self.spec
        return f"window_size={s.size}, stride={s.stride}, merge={s.merge!r}"


class ResponseReconstructor(_WindowedPipeline):
    """Direct-inverse response reconstruction: ``z (B, o, m) -> u_hat (B, q, m)``.

    The pipeline of Fig. 4.4: window -> ``Standardize`` (fit on the training windows) -> map
    -> inverse ``Standardize`` -> merge. The map is any ``nn.Module`` from ``(..., o*s)`` to
    ``(..., q*s)`` (see :mod:`torchrr.maps`). Closed-form maps are fitted with their scalers
    by :meth:`fit`; for a trainable map, :meth:`fit_scalers` fits the scalers and
    :class:`torchrr.lightning.ReconstructionModule` trains ``map`` in place. Maps whose
    ``target`` is ``"centre"`` (the FIR models of section 7.5) predict the drive sample at
    each window's centre and are merged with ``"centre"``.

    Samples that no window's merge rule gives (the ends of a block merge, the tail when
    ``stride`` does not divide ``m - s``, or the edges of a centre merge) are filled with
    ``fill``, or with ``fill="edge"`` from the nearest prediction
    (:func:`torchrr.functional.fill_edges`); pad recordings with dead time
    (:func:`torchrr.signals.pad`, section 4.1.4) so that the scored region is covered.

    The pipeline runs in the dtype it was fitted in and returns drives in the dtype of its
    input. Value checks (NaN, Inf) are skipped under ``torch.compile``, where the forward
    pass compiles with ``fullgraph=True``.

    Args:
        window_size: window length ``s`` in samples.
        map: the map, e.g. ``torchrr.nn.Ridge(alpha=1.0)`` or ``torchrr.models.MLP(...)``.
        stride: window stride in samples; default 1, and ``window_size`` for merge ``"none"``.
        merge: one of ``none, first, middle, last, average, sigmoid, ada``; centre-target
            maps always use ``centre``.
        fill: value of uncovered drive samples, or ``"edge"``.

    Shape:
        - fit: ``u`` ``(B, q, m)`` and ``z`` ``(B, o, m)``, or sequences of such tensors with
          per-recording lengths ``m_i``.
        - forward: ``(B, o, m) -> (B, q, m)``.

    Example:
        >>> from torchrr.nn import Ridge
        >>> g = torch.Generator().manual_seed(0)
        >>> u = torch.randn(2, 1, 300, dtype=torch.float64, generator=g)  # 2 recordings
        >>> z = torch.cat([u, u.cumsum(-1) / 50], dim=1)  # 2 response channels
        >>> rec = ResponseReconstructor(16, Ridge(alpha=1e-3)).fit(u, z)
        >>> rec(z[:1]).shape
        torch.Size([1, 1, 300])
    """

    def __init__(
        self,
        window_size: int,
        map: nn.Module,
        *,
        stride: int | None = None,
        merge: str = "ada",
        fill: float | str = 0.0,
    ) -> None:
        super().__init__(window_size, stride, merge, fill)
        self.map = check_map(map)
        self.spec = self._make_spec(map_target(map))

    def _work_dtype(self, data_dtype: torch.dtype) -> torch.dtype:
        p = next((p for p in self.map.parameters() if p.is_floating_point()), None)
        return data_dtype if p is None else p.dtype

    def fit(self, u: Recordings, z: Recordings) -> ResponseReconstructor:
        """Fit the scalers and the closed-form map on windows of every training recording.

        Args:
            u: training drives ``(B, q, m)`` or a sequence of recordings.
            z: training responses ``(B, o, m)`` or a sequence of recordings.

        Returns:
            self
        """
        if not is_closed_form(self.map):
            raise TypeError(
                f"{type(self.map).__name__} has no closed-form fit(X, Y). Call "
                ".fit_scalers(u, z) and train the map, e.g. with "
                "torchrr.lightning.ReconstructionModule(reconstructor)."
            )
        if self._fit_structured(self.map, u, z):
            return self
        Xs, Ys = self._scaled_training_windows(u, z)
        # A fitted map is a constant of the data: no autograd graph goes into its buffers.
        self.map.fit(self._fit_layout(Xs.detach()), Ys.detach())
        return self

    def predict_windows(self, z: Tensor) -> Tensor:
        """Unscaled window predictions ``(B, n, q*s)`` (or ``(B, n, q)`` for centre targets)."""
        X = unfold(self._check_responses(z), self.spec.size, self.spec.stride)
        return self.y_scaler.inverse(self.map(self.x_scaler(X)))

    def forward(self, z: Tensor) -> Tensor:
        """Reconstruct drives ``(B, q, m)`` from responses ``(B, o, m)``.

        A recording for which the map predicts NaN or Inf (a network whose weights
        diverged) gets an all-NaN drive: every rig refuses it, and scoring
        (:func:`torchrr.scoring.evaluate`) gives it ``inf``.
        """
        if self._merges_kept_columns():
            return self._linear_blocks(z)
        Y, bad = _finite_recordings(self.predict_windows(z))
        u_hat = merge(Y, self.spec, channels=self.drive_channels, length=z.shape[-1])
        return _as_nan(u_hat, bad).to(z.dtype)

    def _merges_kept_columns(self) -> bool:
        """Whether the map is ``X @ coef_`` and the merge a block merge, so that only the
        columns the merge keeps need predicting (as :class:`ReconstructionPath` does)."""
        return (
            type(self.map).forward is LinearRegressor.forward
            and self.spec.merge != "ada"
            and not self.spec.predicts_centre
            and getattr(self.map, "coef_", None) is not None
        )

    def _linear_blocks(self, z: Tensor) -> Tensor:
        """Block-merged drives of a linear map from the kept columns of its windows only."""
        z = self._check_responses(z)
        spec, q, m = self.spec, self.drive_channels, z.shape[-1]
        coef = self.map.coef_
        _checks.check_same_dtype_device(("coef_", coef), ("z", z))
        cols = _kept_columns(spec, q, coef.device)
        if not bool(torch.isfinite(coef[:, cols]).all()):  # every recording's drive is NaN
            return z.new_full((z.shape[0], q, m), float("nan"))
        window = {"size": spec.size, "stride": spec.stride}
        Y = window_scores(
            z, coef[:, cols], mean=self.x_scaler.mean_, std=self.x_scaler.std_, **window
        )
        Y, bad = _finite_recordings(Y * self.y_scaler.std_[cols] + self.y_scaler.mean_[cols])
        ends = None
        if spec.fill == EDGE:
            ends = self.y_scaler.inverse(self.map(self.x_scaler(_edge_windows(z, spec))))
            ends, bad_ends = _finite_recordings(ends)
            bad = bad | bad_ends
        u_hat = merge_block_columns(
            Y, spec.merge, channels=q, length=m, fill=spec.fill, ends=ends, **window
        )
        return _as_nan(u_hat, bad).to(z.dtype)


class ReconstructionPath(_WindowedPipeline):
    """Reconstructed drives along a whole regularisation path, from one decomposition.

    Windows and scalers are built as in :class:`ResponseReconstructor`; the regressor's
    ``path()`` decomposes the training windows once. For ADA with a factor path
    (:class:`~torchrr.nn.regressors.RegularisationPath`) the merged drives come straight
    from the signal: window scores by FFT (:func:`~torchrr.functional.window_scores`) and
    the low-rank ADA (:func:`~torchrr.functional.ada_path`); at stride 1 on records of 12 or
    more window lengths, an FIR filter of the record inside and that exact merge at the two
    ends (:mod:`torchrr.functional.ada_fir`, equal to rounding). For the block merges
    (first, middle, last, average, sigmoid, none) of a factor path only the window columns the
    merge keeps are predicted, from the signal (:func:`~torchrr.functional.block_columns`).
    Otherwise the path's window predictions for each grid value are merged.

    Args:
        window_size: window length ``s`` in samples.
        regressor: a regressor instance (its other hyper-parameters, e.g. ``decomposition``,
            are kept), class or registry name (``"pcr"``, ``"ridge"``, ...).
        stride: window stride; default 1, and ``window_size`` for merge ``"none"``.
        merge: one of ``none, first, middle, last, average, sigmoid, ada``; centre-target
            regressors (FIR) always use ``centre``.
        fill: value of uncovered drive samples, or ``"edge"``.

    Shape:
        - fit: as :meth:`ResponseReconstructor.fit`.
        - reconstruct_path: ``(B, o, m) -> (G, B, q, m)`` for a grid of ``G`` values.
    """

    def __init__(
        self,
        window_size: int,
        regressor: Any = "ridge",
        *,
        stride: int | None = None,
        merge: str = "ada",
        fill: float | str = 0.0,
    ) -> None:
        super().__init__(window_size, stride, merge, fill)
        self.regressor = resolve_regressor(regressor)
        self.spec = self._make_spec(map_target(self.regressor))
        # Built now so that a fresh instance loads a fitted state_dict.
        self.path = self.regressor.path()

    def extra_repr(self) -> str:
        return super().extra_repr() + f", regressor={type(self.regressor).__name__}"

    @property
    def max_components(self) -> int | None:
        """Latent variables available, ``L_max`` (Table 5.16); ``None`` when the path does not
        say (see :func:`torchrr.maps.path_max_components`)."""
        self._check_fitted()
        return path_max_components(self.path)

    def fit(self, u: Recordings, z: Recordings) -> ReconstructionPath:
        """Window, scale and decompose the training recordings once.

        With ``decomposition="structured"`` (PCR, Ridge, SBTR, FIR) the path is fitted by
        ``fit_gram`` from products computed on the signals, and no window matrix is formed.
        """
        if self._fit_structured(self.path, u, z):
            return self
        Xs, Ys = self._scaled_training_windows(u, z)
        self.path.fit(self._fit_layout(Xs.detach()), Ys.detach())
        return self

    @property
    def decomposition_key(self) -> tuple | None:
        """What this path's one decomposition depends on, besides the recordings: paths with
        equal keys fitted on the same recordings hold the same decomposition, and one can
        take the other's (:meth:`fit_like`). PCR and Ridge paths hold the same thin SVD and
        share it with each other. The other factor paths of the library (SBTR, PLS-SVD, the
        FIR models) share their whole fitted state with the paths of the same regressor
        class and parameters, so that a search comparing merges on one window decomposes
        once. ``None`` for a user's path, whose fit the library cannot copy.
        """
        spec = self.spec
        path = self.path
        window = (spec.size, spec.stride, spec.predicts_centre)
        if isinstance(path, DecompositionOption):
            return (*window, path.decomposition, path.rtol)
        get_params = getattr(self.regressor, "get_params", None)
        # Only the library's own paths are known to keep their whole fit in buffers.
        own = isinstance(path, RegularisationPath) and type(path).__module__.startswith("torchrr.")
        if not own or get_params is None:
            return None
        params = tuple(sorted((k, repr(v)) for k, v in get_params(deep=False).items()))
        return ("state", type(self.regressor).__qualname__, *window, params)

    def fit_like(self, fitted: ReconstructionPath) -> ReconstructionPath:
        """Take the scalers and the decomposition of ``fitted``, a path with the same
        :attr:`decomposition_key` fitted on the recordings this one is meant for, instead of
        decomposing again (a PCR path from a Ridge path, or an SBTR path of another merge);
        returns ``self``.
        """
        fitted._check_fitted()
        key = self.decomposition_key
        if key is None or key != fitted.decomposition_key:
            raise ValueError(
                f"fit_like needs a fitted path of the same window and decomposition, got keys "
                f"{key} and {fitted.decomposition_key}."
            )
        for mine, theirs in ((self.x_scaler, fitted.x_scaler), (self.y_scaler, fitted.y_scaler)):
            mine.mean_, mine.std_ = theirs.mean_.clone(), theirs.std_.clone()
        if isinstance(self.path, DecompositionOption):
            self.path.adopt(fitted.path)
        else:  # the same class and parameters: its whole fitted state, copied
            state = {k: v.clone() for k, v in fitted.path.state_dict().items()}
            self.path.load_state_dict(state)
        return self

    def default_grid(self) -> list:
        """Eq. 5.1 latent grid, or the 30-value ridge grid of section 7.1."""
        self._check_fitted()
        return list(self.path.default_grid())

    def reconstruct_path(self, z: Tensor, grid: Sequence[Any], *, chunk: int = 8) -> Tensor:
        """Reconstruct drives for every grid value.

        Args:
            z: responses ``(B, o, m)``.
            grid: latent-variable counts or ridge constants.
            chunk: grid values evaluated at once where whole windows are predicted (paths
                without a factor decomposition; bounds memory). ADA and the block merges of a
                factor path (:class:`~torchrr.nn.regressors.RegularisationPath`) are computed
                from the signal and bound their memory themselves; centre targets (FIR), one
                sample per window, take the whole grid at once.

        Returns:
            ``(G, B, q, m)`` drives, equal to separately fitted ``ResponseReconstructor``\\ s.
        """
        z = self._check_responses(z)
        grid = list(_checks.check_nonempty(list(grid), "grid"))
        chunk = _checks.check_int(chunk, "chunk", minimum=1)
        if self.spec.merge == "ada" and isinstance(self.path, RegularisationPath):
            return self._ada_from_signal(z, self.path.filters(grid))
        if not self.spec.predicts_centre and isinstance(self.path, RegularisationPath):
            return self._blocks_from_signal(z, self.path.filters(grid))
        q, m = self.drive_channels, z.shape[-1]
        X = self.x_scaler(unfold(z, self.spec.size, self.spec.stride))
        if self.spec.predicts_centre:
            chunk = len(grid)  # one sample per window: the whole grid fits in memory
        out = []
        for start in range(0, len(grid), chunk):
            Y = self.y_scaler.inverse(self.path.predict(X, grid[start : start + chunk]))
            G, B, n, r = Y.shape
            merged = merge(Y.reshape(G * B, n, r), self.spec, channels=q, length=m)
            out.append(merged.reshape(G, B, q, m))
        return torch.cat(out, 0)

    def _ada_from_signal(self, z: Tensor, filters: Tensor) -> Tensor:
        """ADA-merged drives for the component weights ``filters`` ``(G, K)`` of the path's
        grid values. At stride 1 on long records an FIR filter inside and the exact merge at
        the ends (:mod:`torchrr.functional.ada_fir`); otherwise the low-rank ADA."""
        o, m = z.shape[1:]
        if self.spec.stride != 1 or not ada_path_fir_is_cheaper(m, self.spec.size):
            return self._ada_lowrank(z, filters)
        taps, const, level = ada_fir_taps(
            self.path.weights_,
            self.path.loadings_,
            filters,
            size=self.spec.size,
            in_channels=o,
            out_channels=self.drive_channels,
            x_mean=self.x_scaler.mean_,
            x_std=self.x_scaler.std_,
            y_scale=self.y_scaler.std_,
            y_offset=self.y_scaler.mean_,
        )
        return ada_path_fir(
            z, taps, const, level, edges=lambda part: self._ada_lowrank(part, filters)
        )

    def _blocks_from_signal(self, z: Tensor, filters: Tensor) -> Tensor:
        """Block-merged drives (first, middle, last, average, sigmoid, none) for the component
        weights ``filters`` ``(G, K)``, predicting only the window columns the merge keeps.

        A block merge reads at most ``2 * stride`` of a window's ``size`` columns
        (:func:`~torchrr.functional.block_columns`), so those columns' maps
        ``W diag(f_g) L[:, kept]`` are applied to the raw signal as filters
        (:func:`~torchrr.functional.window_scores`), a few grid values at a time with no more
        filters than ``W`` has components; where that costs more (few windows, wide blocks),
        the window scores are formed once and each grid value's kept columns follow from them.
        Neither the window matrix nor whole predicted windows are formed: at 1 kHz and
        ``T_w = 6 s`` a stride-1 middle merge reads 1 column of 6000.
        """
        spec, q = self.spec, self.drive_channels
        weights = self.path.weights_
        cols = _kept_columns(spec, q, weights.device)
        loadings = self.path.loadings_[:, cols]
        scale, offset = self.y_scaler.std_[cols], self.y_scaler.mean_[cols]
        k, c = loadings.shape
        b, m = z.shape[0], z.shape[-1]
        window = {"size": spec.size, "stride": spec.stride}
        kw = {**window, "mean": self.x_scaler.mean_, "std": self.x_scaler.std_}
        merge_kw = {**window, "channels": q, "length": m, "fill": spec.fill}
        ends = None
        if spec.fill == EDGE:  # the outermost windows whole, for every grid value
            end_scores = self.x_scaler(_edge_windows(z, spec)) @ weights  # (B, 2, k)
            ends = (end_scores * filters[:, None, None, :]) @ self.path.loadings_
            ends = ends * self.y_scaler.std_ + self.y_scaler.mean_  # (G, B, 2, q * size)

        def merged(Y: Tensor, first: int) -> Tensor:
            """Kept columns ``(g, B, n, c)`` of grid values ``first...`` -> ``(g, B, q, m)``."""
            g, n = Y.shape[0], Y.shape[2]
            Y = (Y * scale + offset).reshape(g * b, n, c)
            e = None if ends is None else ends[first : first + g].reshape(g * b, 2, -1)
            return merge_block_columns(Y, spec.merge, **merge_kw, ends=e).reshape(g, b, q, m)

        out = []
        p, g = weights.shape[0], filters.shape[0]
        n = n_windows(m, spec.size, spec.stride)
        # Operation counts of the two routes, as RegularisationPath.predict weighs them.
        if g * (p * k * c + n * p * c) < n * p * k + g * n * k * c:
            per_chunk = max(1, k // c)  # no more filters at once than W has components
            for start in range(0, g, per_chunk):
                f = filters[start : start + per_chunk]
                coef = weights @ (f.mT[:, :, None] * loadings[:, None, :]).reshape(k, -1)
                Y = window_scores(z, coef, **kw)  # (B, n, g * c)
                out.append(merged(Y.reshape(b, Y.shape[1], f.shape[0], c).movedim(2, 0), start))
        else:
            scores = window_scores(z, weights, **kw)
            out = [merged(((scores * f) @ loadings)[None], i) for i, f in enumerate(filters)]
        return torch.cat(out, 0)

    def _ada_lowrank(self, z: Tensor, filters: Tensor) -> Tensor:
        """Scores from the raw signal (by FFT when cheaper), then the low-rank ADA."""
        scores = window_scores(
            z,
            self.path.weights_,
            size=self.spec.size,
            stride=self.spec.stride,
            mean=self.x_scaler.mean_,
            std=self.x_scaler.std_,
        )
        return ada_path(
            scores,
            self.path.loadings_,
            filters,
            self.spec,
            channels=self.drive_channels,
            length=z.shape[-1],
            y_scale=self.y_scaler.std_,
            y_offset=self.y_scaler.mean_,
        )

    def forward(self, z: Tensor, grid: Sequence[Any]) -> Tensor:
        """Alias of :meth:`reconstruct_path`."""
        return self.reconstruct_path(z, grid)

    def reconstructor(self, value: Any) -> ResponseReconstructor:
        """A fitted :class:`ResponseReconstructor` for one grid value, without refitting."""
        self._check_fitted()
        rec = ResponseReconstructor(
            self.window_size,
            self.path.regressor(value),
            stride=self.stride,
            merge=self.merge,
            fill=self.fill,
        )
        rec.x_scaler.load_state_dict(self.x_scaler.state_dict())
        rec.y_scaler.load_state_dict(self.y_scaler.state_dict())
        return rec


def reconstruct_shared(
    paths: Sequence[ReconstructionPath], z: Tensor, grids: Sequence[Sequence[Any]]
) -> list[Tensor]:
    """Drives along the grids of several fitted paths that share one decomposition, in one
    evaluation.

    Paths of one window specification (size, stride, ADA merge, fill) whose
    :attr:`~ReconstructionPath.decomposition_key` agrees and that hold the same
    decomposition (made by :meth:`~ReconstructionPath.fit_like`) differ only in how they
    weigh its components: PCR's weights are ``V S^-1``, Ridge's ``V``. Their grids are then
    one grid of the first path, with each path's filters rescaled to its weights, so the
    window scores and the merge are computed once for all (PCR and Ridge on one window cost
    about one path). Any other set of paths is reconstructed one path after the other.

    Args:
        paths: fitted paths.
        z: responses ``(B, o, m)``.
        grids: one grid per path.

    Returns:
        One ``(G_i, B, q, m)`` tensor per path, as its :meth:`~ReconstructionPath.reconstruct_path`.
    """
    paths, grids = list(paths), [list(_checks.check_nonempty(list(g), "grid")) for g in grids]
    if len(paths) != len(grids):
        raise ValueError(f"Give one grid per path, got {len(paths)} paths and {len(grids)} grids.")
    base = _checks.check_nonempty(paths, "paths")[0]
    if not _joint(paths):
        return [p.reconstruct_path(z, g) for p, g in zip(paths, grids)]
    z = base._check_responses(z)
    for p in paths[1:]:
        p._check_fitted()
    scale = base.path.component_scale()
    filters = [p.path.filters(g) * (p.path.component_scale() / scale) for p, g in zip(paths, grids)]
    drives = base._ada_from_signal(z, torch.cat(filters, 0))
    return list(drives.split([len(g) for g in grids]))


def _joint(paths: Sequence[ReconstructionPath]) -> bool:
    """Whether :func:`reconstruct_shared` can evaluate ``paths`` as one path."""
    base = paths[0]
    # One thin SVD weighed by each path's filters: PCR and Ridge only.
    if base.spec.merge != "ada" or not isinstance(base.path, DecompositionOption):
        return False
    s0 = base.path.singular_values_
    for p in paths[1:]:
        s = p.path.singular_values_
        same = p.spec == base.spec and p.decomposition_key == base.decomposition_key
        if not same or s is None or s0 is None or s.shape != s0.shape or not torch.equal(s, s0):
            return False
    return True


class ResampledReconstructor(Params, nn.Module):
    """A reconstructor fitted at a lower rate than the rig runs at (section 6.1.1).

    Responses at the rig rate are downsampled (anti-aliased) to ``fs_model``, reconstructed,
    and the drive is upsampled back to the rig rate, with the input's length.

    Args:
        reconstructor: the pipeline at ``fs_model``.
        fs_rig: the rig's rate in Hz.
        fs_model: the model's rate in Hz.

    Shape:
        ``(B, o, m) -> (B, q, m)`` at the rig rate.
    """

    def __init__(self, reconstructor: nn.Module, *, fs_rig: float, fs_model: float) -> None:
        super().__init__()
        self.reconstructor = reconstructor
        self.fs_rig = _checks.check_fs(fs_rig, "fs_rig")
        self.fs_model = _checks.check_fs(fs_model, "fs_model")

    def extra_repr(self) -> str:
        return f"fs_rig={self.fs_rig}, fs_model={self.fs_model}"

    def fit(self, u: Recordings, z: Recordings) -> ResampledReconstructor:
        """Fit the inner reconstructor on the recordings resampled to ``fs_model``."""
        us, zs = recording_pairs(u, z)
        self.reconstructor.fit(self.to_model_rate(us), self.to_model_rate(zs))
        return self

    def to_model_rate(self, recordings: list[Tensor]) -> list[Tensor]:
        """Rig-rate recordings ``(C, m_i)`` as ``(1, C, m_i')`` at the model rate."""
        return [resample(r[None], self.fs_rig, self.fs_model) for r in recordings]

    def forward(self, z: Tensor) -> Tensor:
        _checks.check_signal(z, "z")
        u_model, bad = _finite_recordings(
            self.reconstructor(resample(z, self.fs_rig, self.fs_model))
        )
        u_hat = resample_to_length(u_model, self.fs_model, self.fs_rig, z.shape[-1])
        return _as_nan(u_hat, bad)


def with_rate(reconstructor: nn.Module, fs_rig: float, fs_model: float | None) -> nn.Module:
    """``reconstructor``, wrapped in a :class:`ResampledReconstructor` when the rates differ."""
    if fs_model is None or float(fs_model) == float(fs_rig):
        return reconstructor
    return ResampledReconstructor(reconstructor, fs_rig=fs_rig, fs_model=fs_model)
