"""The reconstruction pipeline: window, scale, map, unscale, merge (dissertation ch. 4).

``ResponseReconstructor`` composes the layers of :mod:`torchrr.nn` into the direct-inverse
model of sections 4.4-4.5: responses ``z`` are cut into windows, z-scored with statistics
of the training windows (eqs. 3.50-3.52), mapped to windows of the drive, unscaled and
merged back into a drive signal ``u_hat``.

``ReconstructionPath`` is its regularisation-path counterpart: one decomposition per window
configuration, and reconstructed drives for a whole grid of latent-variable counts or ridge
constants (section 4.4.2) without decomposing again.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

from torchrr import _checks
from torchrr.functional import merge as merge_windows
from torchrr.functional import unfold
from torchrr.nn import Standardize
from torchrr.nn.regressors import REGRESSORS

Recordings = Tensor | Sequence[Tensor]

_MERGES = ("none", "first", "middle", "last", "average", "sigmoid", "ada", "centre")


def resolve_regressor(regressor: Any) -> type[nn.Module]:
    """Return a regressor class from a class or its lower-case registry name."""
    if isinstance(regressor, str):
        _checks.check_choice(regressor.lower(), "regressor", REGRESSORS)
        return REGRESSORS[regressor.lower()]
    if isinstance(regressor, type) and issubclass(regressor, nn.Module):
        return regressor
    raise TypeError(
        "regressor must be a regressor class or one of the names "
        f"{', '.join(REGRESSORS)}, got {regressor!r}."
    )


def as_recordings(x: Recordings, name: str) -> list[Tensor]:
    """Split a batch ``(B, C, m)`` or a sequence of ``(B_i, C, m_i)`` into ``(C, m_i)`` items.

    Recordings may have different lengths when given as a sequence.
    """
    items = [x] if isinstance(x, Tensor) else list(x)
    _checks.check_nonempty(items, name)
    out: list[Tensor] = []
    for i, item in enumerate(items):
        _checks.check_signal(item, f"{name}[{i}]" if len(items) > 1 else name)
        out.extend(item.unbind(0))
    channels = {r.shape[0] for r in out}
    if len(channels) != 1:
        raise ValueError(
            f"All recordings in {name} must have the same channel count, got {channels}."
        )
    return out


def check_pairs(z: list[Tensor], u: list[Tensor], z_name: str = "z", u_name: str = "u") -> None:
    """Check that drives and responses pair up recording by recording."""
    if len(z) != len(u):
        raise ValueError(
            f"{z_name} has {len(z)} recording(s) but {u_name} has {len(u)}; give one drive per "
            "response recording."
        )
    for i, (zi, ui) in enumerate(zip(z, u)):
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


def resolve_merge(merge: str, target: str) -> str:
    """Centre-target regressors (FIR) are always merged by placing centre samples."""
    _checks.check_choice(merge, "merge", _MERGES)
    if target == "centre":
        return "centre"
    if merge == "centre":
        raise ValueError(
            "merge='centre' needs a regressor that predicts window centres (an FIR model); "
            "use 'ada' or another window merge."
        )
    return merge


def resolve_stride(window_size: int, stride: int | None, merge: str) -> int:
    """Merge ``"none"`` always uses non-overlapping windows (section 1.7)."""
    if merge == "none":
        if stride not in (None, window_size):
            raise ValueError(
                f"merge='none' needs stride == window_size ({window_size}), got stride={stride}; "
                "leave stride unset or use an overlapping merge."
            )
        return window_size
    return 1 if stride is None else _checks.check_int(stride, "stride", minimum=1)


def window_pairs(
    z: list[Tensor], u: list[Tensor] | None, size: int, stride: int, target: str
) -> tuple[Tensor, Tensor | None]:
    """Window every recording on its own, so no window straddles two recordings.

    Returns:
        ``X`` of shape ``(N, o*size)`` and ``Y`` of shape ``(N, q*size)`` (or ``(N, q)`` for
        the ``"centre"`` target of FIR models), ``N`` summed over recordings.
    """
    xs, ys = [], []
    for i, zi in enumerate(z):
        if zi.shape[-1] < size:
            raise ValueError(
                f"Recording {i} has {zi.shape[-1]} samples, fewer than the window size {size}; "
                "use a shorter window or a longer recording."
            )
        xs.append(unfold(zi[None], size, stride)[0])
        if u is not None:
            ui = u[i][None]
            if target == "centre":
                n = xs[-1].shape[0]
                centre = ui[..., size // 2 :: stride][..., :n]
                ys.append(centre[0].transpose(0, 1))
            else:
                ys.append(unfold(ui, size, stride)[0])
    return torch.cat(xs, 0), (torch.cat(ys, 0) if u is not None else None)


class _WindowedPipeline(nn.Module):
    """What both pipelines share: window configuration, scalers and channel counts."""

    def __init__(
        self, window_size: int, stride: int | None, merge: str, target: str, fill: float
    ) -> None:
        super().__init__()
        self.window_size = _checks.check_int(window_size, "window_size", minimum=1)
        self.target = target
        self.merge = resolve_merge(merge, target)
        self.stride = resolve_stride(self.window_size, stride, self.merge)
        self.fill = _checks.check_real(fill, "fill")
        self.x_scaler = Standardize()
        self.y_scaler = Standardize()

    @property
    def n_inputs(self) -> int:
        """Number of drive channels ``q`` seen by ``fit``."""
        _checks.check_fitted(self.y_scaler, "mean_")
        width = self.y_scaler.mean_.numel()
        return width if self.target == "centre" else width // self.window_size

    @property
    def n_outputs(self) -> int:
        """Number of response channels ``o`` seen by ``fit``."""
        _checks.check_fitted(self.x_scaler, "mean_")
        return self.x_scaler.mean_.numel() // self.window_size

    def _scaled_training_windows(self, z: Recordings, u: Recordings) -> tuple[Tensor, Tensor]:
        """Window every recording, fit both scalers, return the scaled ``X`` and ``Y``."""
        zs, us = as_recordings(z, "z"), as_recordings(u, "u")
        check_pairs(zs, us)
        X, Y = window_pairs(zs, us, self.window_size, self.stride, self.target)
        return self.x_scaler.fit(X)(X), self.y_scaler.fit(Y)(Y)


class ResponseReconstructor(_WindowedPipeline):
    """Direct-inverse response reconstruction: ``z (B, o, m) -> u_hat (B, q, m)``.

    The pipeline of Fig. 4.4: ``Window`` -> ``Standardize`` (fit on the training windows) ->
    regressor -> inverse ``Standardize`` -> ``Merge``. The regressor is any ``nn.Module``
    from ``(..., o*s)`` to ``(..., q*s)``; closed-form regressors are fitted by :meth:`fit`.
    Regressors whose ``target`` attribute is ``"centre"`` (the FIR models of section 7.5)
    predict the drive sample at each window's centre, and are merged with ``"centre"``.

    Samples that no window covers (the tail when ``stride`` does not divide ``m - s``, or the
    edges of a centre merge) are filled with ``fill``; pad recordings with dead time
    (:func:`torchrr.signals.pad`, section 4.1.4) so that the scored region is covered.

    Args:
        window_size: window length ``s`` in samples.
        stride: window stride in samples; default 1, and ``window_size`` for merge ``"none"``.
        merge: one of ``none, first, middle, last, average, sigmoid, ada``; FIR models
            always use ``centre``.
        regressor: the map, e.g. ``torchrr.nn.Ridge(alpha=1.0)``.
        fill: value of uncovered drive samples.

    Shape:
        - fit: ``z`` ``(B, o, m)`` and ``u`` ``(B, q, m)``, or sequences of such tensors with
          per-recording lengths ``m_i``.
        - forward: ``(B, o, m) -> (B, q, m)``.

    Example:
        >>> from torchrr.nn import Ridge
        >>> g = torch.Generator().manual_seed(0)
        >>> u = torch.randn(2, 1, 300, dtype=torch.float64, generator=g)  # 2 recordings
        >>> z = torch.cat([u, u.cumsum(-1) / 50], dim=1)  # 2 response channels
        >>> rec = ResponseReconstructor(16, regressor=Ridge(alpha=1e-3)).fit(z, u)
        >>> rec(z[:1]).shape
        torch.Size([1, 1, 300])
    """

    def __init__(
        self,
        window_size: int,
        *,
        stride: int | None = None,
        merge: str = "ada",
        regressor: nn.Module,
        fill: float = 0.0,
    ) -> None:
        if not isinstance(regressor, nn.Module):
            raise TypeError(f"regressor must be an nn.Module, got {type(regressor).__name__}.")
        super().__init__(window_size, stride, merge, getattr(regressor, "target", "window"), fill)
        self.regressor = regressor

    def extra_repr(self) -> str:
        return f"window_size={self.window_size}, stride={self.stride}, merge={self.merge!r}"

    def fit(self, z: Recordings, u: Recordings) -> ResponseReconstructor:
        """Fit scalers and the regressor on windows of every training recording.

        Args:
            z: training responses ``(B, o, m)`` or a sequence of recordings.
            u: training drives ``(B, q, m)`` or a sequence of recordings.

        Returns:
            self
        """
        Xs, Ys = self._scaled_training_windows(z, u)
        channels = getattr(self.regressor, "channels", None)
        if self.target == "centre" and channels != self.n_outputs:
            raise ValueError(
                f"{type(self.regressor).__name__} was built for {channels} response channel(s) "
                f"but z has {self.n_outputs}; pass channels={self.n_outputs}."
            )
        if not hasattr(self.regressor, "fit"):
            raise TypeError(
                f"{type(self.regressor).__name__} has no closed-form fit; train it with "
                "torchrr.lightning.ReconstructionModule instead."
            )
        self.regressor.fit(Xs, Ys)
        return self

    def predict_windows(self, z: Tensor) -> Tensor:
        """Unscaled window predictions ``(B, n, q*s)`` (or ``(B, n, q)`` for centre targets)."""
        _checks.check_signal(z, "z", channels=self.n_outputs)
        X = unfold(z, self.window_size, self.stride)
        return self.y_scaler.inverse(self.regressor(self.x_scaler(X)))

    def forward(self, z: Tensor) -> Tensor:
        """Reconstruct drives ``(B, q, m)`` from responses ``(B, o, m)``."""
        Y = self.predict_windows(z)
        return merge_windows(
            Y,
            self.merge,
            size=self.window_size,
            stride=self.stride,
            channels=self.n_inputs,
            length=z.shape[-1],
            fill=self.fill,
        )


class ReconstructionPath(_WindowedPipeline):
    """Reconstructed drives along a whole regularisation path, from one decomposition.

    Windows and scalers are built as in :class:`ResponseReconstructor`; the regressor's path
    object (``cls.path()``) decomposes the training windows once. ADA uses the low-rank merged
    path (normalized convolutions of per-component signals); the other merges evaluate the
    path's window predictions for each grid value and merge them.

    Args:
        window_size: window length ``s`` in samples.
        stride: window stride; default 1, and ``window_size`` for merge ``"none"``.
        merge: one of ``none, first, middle, last, average, sigmoid, ada``; FIR models
            always use ``centre``.
        regressor: a regressor class or its registry name (``"pcr"``, ``"ridge"``, ...).
        fill: value of uncovered drive samples.
        decomposition: ``"svd"`` or ``"gram"`` (eigendecomposition of ``X'X``: faster when
            windows far outnumber columns, less accurate for tiny singular values); PCR and
            Ridge only. ``None`` keeps the regressor's default.

    Shape:
        - fit: as :meth:`ResponseReconstructor.fit`.
        - reconstruct_path: ``(B, o, m) -> (G, B, q, m)`` for a grid of ``G`` values.
    """

    def __init__(
        self,
        window_size: int,
        *,
        stride: int | None = None,
        merge: str = "ada",
        regressor: Any = "ridge",
        fill: float = 0.0,
        decomposition: str | None = None,
    ) -> None:
        regressor_cls = resolve_regressor(regressor)
        super().__init__(
            window_size, stride, merge, getattr(regressor_cls, "target", "window"), fill
        )
        self.regressor_cls = regressor_cls
        self.decomposition = decomposition
        # Built now so that a fresh instance loads a fitted state_dict; fit rebuilds it with
        # the response channel count that FIR penalties need.
        self.path = self._new_path(channels=1)

    def extra_repr(self) -> str:
        return (
            f"window_size={self.window_size}, stride={self.stride}, merge={self.merge!r}, "
            f"regressor={self.regressor_cls.__name__}"
        )

    def _new_path(self, channels: int) -> nn.Module:
        kwargs: dict[str, Any] = {}
        if self.target == "centre":
            kwargs["channels"] = channels
        if self.decomposition is not None:
            kwargs["decomposition"] = self.decomposition
        try:
            return self.regressor_cls.path(**kwargs)
        except TypeError as err:
            raise TypeError(
                f"{self.regressor_cls.__name__}'s path does not accept {sorted(kwargs)}: "
                f"{err}. The 'gram' decomposition is offered by PCR and Ridge."
            ) from None

    def _fitted_path(self) -> nn.Module:
        if self.x_scaler.mean_ is None:
            raise RuntimeError("ReconstructionPath is not fitted yet: call .fit(z, u) first.")
        return self.path

    @property
    def max_components(self) -> int:
        """Latent variables available, ``L_max`` (Table 5.16)."""
        return int(self._fitted_path().max_components_)

    def fit(self, z: Recordings, u: Recordings) -> ReconstructionPath:
        """Window, scale and decompose the training recordings once."""
        Xs, Ys = self._scaled_training_windows(z, u)
        # FIR penalties act per response channel, so their path needs the channel count.
        self.path = self._new_path(channels=self.n_outputs)
        self.path.fit(Xs, Ys)
        return self

    def default_grid(self) -> list:
        """Eq. 5.1 latent grid, or the 30-value ridge grid of section 7.1."""
        return list(self._fitted_path().default_grid())

    def reconstruct_path(self, z: Tensor, grid: Sequence[Any], *, chunk: int = 8) -> Tensor:
        """Reconstruct drives for every grid value.

        Args:
            z: responses ``(B, o, m)``.
            grid: latent-variable counts or ridge constants.
            chunk: grid values evaluated at once by non-ADA merges (bounds memory).

        Returns:
            ``(G, B, q, m)`` drives, equal to separately fitted ``ResponseReconstructor``\\ s.
        """
        path = self._fitted_path()
        _checks.check_signal(z, "z", channels=self.n_outputs)
        grid = list(_checks.check_nonempty(list(grid), "grid"))
        chunk = _checks.check_int(chunk, "chunk", minimum=1)
        q, m = self.n_inputs, z.shape[-1]
        if self.merge == "ada":
            # Scores straight from the signal (by FFT when cheaper): no window matrix.
            return path.predict_merged_signal(
                z,
                grid,
                x_mean=self.x_scaler.mean_,
                x_std=self.x_scaler.std_,
                size=self.window_size,
                stride=self.stride,
                channels=q,
                length=m,
                y_scale=self.y_scaler.std_,
                y_offset=self.y_scaler.mean_,
                fill=self.fill,
            )
        X = self.x_scaler(unfold(z, self.window_size, self.stride))
        out = []
        for start in range(0, len(grid), chunk):
            Y = self.y_scaler.inverse(path.predict(X, grid[start : start + chunk]))
            G, B, n, r = Y.shape
            merged = merge_windows(
                Y.reshape(G * B, n, r),
                self.merge,
                size=self.window_size,
                stride=self.stride,
                channels=q,
                length=m,
                fill=self.fill,
            )
            out.append(merged.reshape(G, B, q, m))
        return torch.cat(out, 0)

    def forward(self, z: Tensor, grid: Sequence[Any]) -> Tensor:
        """Alias of :meth:`reconstruct_path`."""
        return self.reconstruct_path(z, grid)

    def reconstructor(self, value: Any) -> ResponseReconstructor:
        """A fitted :class:`ResponseReconstructor` for one grid value, without refitting."""
        _checks.check_fitted(self.x_scaler, "mean_")
        rec = ResponseReconstructor(
            self.window_size,
            stride=self.stride,
            merge=self.merge,
            regressor=self._fitted_path().regressor(value),
            fill=self.fill,
        )
        rec.x_scaler.load_state_dict(self.x_scaler.state_dict())
        rec.y_scaler.load_state_dict(self.y_scaler.state_dict())
        return rec
