"""Planning a search: recordings at the model rate, candidates and their grids, all checked
before the first fit."""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.functional import WindowSpec, n_windows
from torchrr.maps import has_path, map_regularisation, map_target
from torchrr.nn.regressors.base import LatentRegressor
from torchrr.params import clone
from torchrr.reconstruct import (
    as_recordings,
    check_pairs,
    resolve_regressor,
)
from torchrr.rig import check_rig
from torchrr.selection.errors import SkippedCellsWarning
from torchrr.signals import resample

__all__ = [
    "Candidate",
    "DEFAULT_GRIDS",
    "SearchData",
    "check_grid_spec",
    "check_search",
    "expand_candidates",
    "plan_search",
    "regressor_label",
    "regressor_templates",
    "regularisation_grid",
    "search_data",
    "template_for",
]

#: The dissertation's grids by the name of the swept hyper-parameter (eq. 5.1, section 7.1).
DEFAULT_GRIDS: dict[str, str] = {"n_components": "eq5.1", "alpha": "dissertation"}


@dataclass(frozen=True)
class Candidate:
    """One window configuration with one regressor (an unfitted template)."""

    spec: WindowSpec
    regressor: nn.Module

    @property
    def name(self) -> str:
        """The regressor's label in result tables (its class name)."""
        return regressor_label(self.regressor)

    @property
    def regularisation(self) -> str | None:
        """The hyper-parameter swept for this candidate, or ``None`` (one cell)."""
        return map_regularisation(self.regressor)


def regressor_label(regressor: nn.Module) -> str:
    """The label of a regressor in result tables: its class name."""
    return type(regressor).__name__


def template_for(best: Mapping[str, Any], templates: Sequence[nn.Module]) -> nn.Module:
    """The unfitted template of the regressor that a table row names."""
    return next(t for t in templates if regressor_label(t) == best["regressor"])


@dataclass
class SearchData:
    """Training and validation recordings, at the model rate where the model needs them.

    Attributes:
        u_fit, z_fit: training recordings ``(q, m_i)`` / ``(o, m_i)`` at ``fs_model``.
        u_val, z_val: validation targets ``(B_v, q, m_v)`` / ``(B_v, o, m_v)`` at the rig rate.
        z_val_model: validation responses at ``fs_model``.
        val_mask: bool ``(m_v,)`` of the scored samples, or ``None``.
        fs_rig, fs_model: rates in Hz.
    """

    u_fit: list[Tensor]
    z_fit: list[Tensor]
    u_val: Tensor
    z_val: Tensor
    z_val_model: Tensor
    val_mask: Tensor | None
    fs_rig: float
    fs_model: float

    @property
    def reduced(self) -> bool:
        """True when the model runs below the rig rate (section 6.1.1)."""
        return self.fs_model != self.fs_rig


def search_data(
    rig: Any,
    train: tuple[Any, Any],
    val: tuple[Tensor, Tensor],
    val_mask: Tensor | None,
    fs_model: float | None,
) -> SearchData:
    """Check the recordings against each other and the rig, and bring them to ``fs_model``."""
    u_tr, z_tr = as_recordings(train[0], "train u"), as_recordings(train[1], "train z")
    check_pairs(u_tr, z_tr, "train u", "train z")
    u_val, z_val = val
    _checks.check_batch(_checks.check_signal(u_val, "val u"), "val u")
    _checks.check_batch(_checks.check_signal(z_val, "val z"), "val z")
    check_pairs(list(u_val.unbind(0)), list(z_val.unbind(0)), "val u", "val z")
    q, o = u_tr[0].shape[0], z_tr[0].shape[0]
    if u_val.shape[1] != q or z_val.shape[1] != o:
        raise ValueError(
            f"Validation channels (q={u_val.shape[1]}, o={z_val.shape[1]}) differ from "
            f"training (q={q}, o={o})."
        )
    check_rig(rig, n_inputs=q)
    if len(rig.sensors) != o:
        raise ValueError(
            f"The rig measures {len(rig.sensors)} sensors {tuple(rig.sensors)} but the "
            f"responses have {o} channels."
        )
    m_val = z_val.shape[-1]
    if val_mask is not None and (val_mask.dtype != torch.bool or val_mask.shape != (m_val,)):
        raise ValueError(
            f"val_mask must be a bool tensor of shape ({m_val},), got "
            f"{val_mask.dtype} {tuple(val_mask.shape)}."
        )
    fs_rig = float(rig.fs)
    fs_model = fs_rig if fs_model is None else _checks.check_fs(fs_model, "fs_model")
    if fs_model != fs_rig:
        u_tr = [resample(r[None], fs_rig, fs_model)[0] for r in u_tr]
        z_tr = [resample(r[None], fs_rig, fs_model)[0] for r in z_tr]
        z_val_model = resample(z_val, fs_rig, fs_model)
    else:
        z_val_model = z_val
    return SearchData(u_tr, z_tr, u_val, z_val, z_val_model, val_mask, fs_rig, fs_model)


def regressor_templates(
    regressors: Sequence[Any], decomposition: str | None = None
) -> list[nn.Module]:
    """Unfitted regressors from names, classes or instances, with ``decomposition`` applied
    to those that take one."""
    _checks.check_nonempty(list(regressors), "regressors")
    templates = []
    for r in regressors:
        t = resolve_regressor(r)
        if decomposition is not None and "decomposition" in t.get_params(deep=False):
            t = clone(t).set_params(decomposition=decomposition)
        templates.append(t)
    names = [regressor_label(t) for t in templates]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(
            f"regressors name the class {', '.join(dupes)} more than once; result tables "
            "label cells by class, so give each class once."
        )
    return templates


def expand_candidates(
    window_sizes: Sequence[int],
    strides: Sequence[int],
    merges: Sequence[str],
    regressors: Sequence[Any],
    *,
    decomposition: str | None = None,
    fill: float | str = 0.0,
) -> list[Candidate]:
    """Every valid window configuration for every regressor, checked before any fit.

    Merge ``"none"`` uses stride = window size, and centre-target regressors (FIR) use the
    ``"centre"`` merge, so such cells repeat across strides or merges; they appear once.
    Every configuration fills the samples its merge leaves as ``fill`` says
    (:class:`~torchrr.functional.WindowSpec`).
    """
    for name, seq in (("window_sizes", window_sizes), ("strides", strides), ("merges", merges)):
        _checks.check_nonempty(list(seq), name)
    templates = regressor_templates(regressors, decomposition)
    out: dict[tuple, Candidate] = {}
    for size in window_sizes:
        size = _checks.check_int(size, "window size", minimum=1)
        for merge in merges:
            for stride in (size,) if merge == "none" else strides:
                for t in templates:
                    target = map_target(t)
                    spec = WindowSpec(
                        size, stride, "ada" if target == "centre" else merge, fill, target
                    )
                    out.setdefault((spec, id(t)), Candidate(spec, t))
    return list(out.values())


def check_grid_spec(
    name: str, spec: Any, *, owner: str = "The regressor", has_path: bool = True
) -> str | list[Any]:
    """Check the grid of the swept hyper-parameter ``name``, before any fit.

    Args:
        name: the hyper-parameter (``"n_components"``, ``"alpha"`` or a user's name).
        spec: ``"eq5.1"`` / ``"dissertation"`` (the path's default grid), or explicit values:
            integers ``>= 1`` for ``n_components``, reals ``>= 0`` for ``alpha``.
        owner: the regressor's label, for messages.
        has_path: whether the regressor has a ``path()`` (only then is there a default).

    Returns:
        The default grid's name, or the list of checked values.

    Raises:
        ValueError: for a missing, unknown or empty grid, or a value out of range.
        TypeError: for a grid that is not a sequence, or a value of the wrong type.
    """
    expected = DEFAULT_GRIDS.get(name)
    where = {"n_components": "latent_grid", "alpha": "alpha_grid"}.get(name, "param_grid")
    if spec is None:
        raise ValueError(
            f"{owner} sweeps {name!r}, but no grid gives its values; give them in {where}."
        )
    if isinstance(spec, str):
        if spec != expected:
            raise ValueError(
                f"The grid of {name!r} must be an explicit sequence"
                + (f" or {expected!r}" if expected else "")
                + f", got {spec!r}."
            )
        if not has_path:
            raise ValueError(
                f"{owner} has no path(), so {name!r} has no default grid {spec!r}; give the "
                f"values of {name!r} in {where}."
            )
        return spec
    if not isinstance(spec, Iterable) or isinstance(spec, Mapping):
        raise TypeError(
            f"The grid of {name!r} ({where}) must be a sequence of values"
            + (f" or {expected!r}" if expected else "")
            + f", got {type(spec).__name__}."
        )
    grid = list(spec)
    if not grid:
        raise ValueError(
            "An explicit regularisation grid must not be empty; give at least one value."
        )
    if name == "alpha":
        return [_checks.check_positive(v, "alpha_grid value", allow_zero=True) for v in grid]
    if name == "n_components":
        return [_checks.check_int(v, "latent_grid value", minimum=1) for v in grid]
    return grid


def regularisation_grid(path: Any, name: str, spec: Any, window: WindowSpec) -> list[Any]:
    """The grid values of one candidate: the dissertation's grid, or explicit values.

    ``"eq5.1"`` (latent variables) and ``"dissertation"`` (ridge constants) take the path's
    default grid. Explicit latent counts above the configuration's rank do not exist; they
    are skipped with a :class:`SkippedCellsWarning`, never clipped.
    """
    spec = check_grid_spec(name, spec, has_path=path is not None)
    if isinstance(spec, str):
        return path.default_grid()
    if name != "n_components" or path is None or path.max_components is None:
        return spec
    return skip_above(spec, path.max_components, window, "latent variables available")


def skip_above(values: list[int], bound: int, window: WindowSpec, what: str) -> list[int]:
    """Latent counts up to ``bound``; the others are skipped with a SkippedCellsWarning."""
    kept = [v for v in values if v <= bound]
    if len(kept) < len(values):
        warnings.warn(
            f"latent_grid values {[v for v in values if v > bound]} exceed the {bound} {what} "
            f"for window {window.size} (stride {window.stride}); those cells are skipped.",
            SkippedCellsWarning,
            stacklevel=4,
        )
    return kept


def check_search(
    candidates: Sequence[Candidate], grids: Mapping[str, Any], data: SearchData
) -> list[tuple[Candidate, dict[str, Any]]]:
    """Every candidate with its checked grid, so that nothing knowable fails half-way.

    Before any fit: every window fits the validation recording and each training recording;
    each swept hyper-parameter has a valid grid (:func:`check_grid_spec`); explicit latent
    counts of the library's latent regressors above ``min(N, o*s)`` (windows, columns), an
    upper bound of the rank of the window matrix, are skipped with a
    :class:`SkippedCellsWarning`. The exact numerical rank is known only after the
    decomposition; :func:`regularisation_grid` skips the counts above it then.

    Returns:
        ``(candidate, {name: grid})`` pairs; candidates left with no value are dropped.

    Raises:
        ValueError: when a window is too long, a grid is invalid, or no cell remains.
        TypeError: for grid values of the wrong type.
    """
    m_val = data.z_val_model.shape[-1]
    largest = max(c.spec.size for c in candidates)
    if largest > m_val:
        raise ValueError(
            f"The validation set has {m_val} samples (at {data.fs_model} Hz) but the largest "
            f"window is {largest}; use shorter windows or a longer validation recording."
        )
    checked = []
    for cand in candidates:
        windows = _training_windows(cand.spec, data)
        name = cand.regularisation
        if name is None:
            checked.append((cand, {}))
            continue
        spec = check_grid_spec(
            name, grids.get(name), owner=cand.name, has_path=has_path(cand.regressor)
        )
        if name == "n_components" and isinstance(cand.regressor, LatentRegressor):
            if not isinstance(spec, str):
                bound = min(windows, data.z_fit[0].shape[0] * cand.spec.size)
                spec = skip_above(spec, bound, cand.spec, "windows or columns")
        if spec:
            checked.append((cand, {name: spec}))
    if not checked:
        raise ValueError(
            "No grid cell can be evaluated: every explicit latent_grid value exceeds the "
            "windows or columns of its window configuration; use smaller latent_grid values."
        )
    return checked


def _training_windows(spec: WindowSpec, data: SearchData) -> int:
    """Training windows of one configuration; refuses a recording shorter than a window."""
    for i, z in enumerate(data.z_fit):
        if z.shape[-1] < spec.size:
            raise ValueError(
                f"Training recording {i} has {z.shape[-1]} samples (at {data.fs_model} Hz), "
                f"fewer than the window size {spec.size}; use shorter windows or longer "
                "recordings."
            )
    return sum(n_windows(z.shape[-1], spec.size, spec.stride) for z in data.z_fit)


def plan_search(
    rig: Any,
    *,
    train: tuple[Any, Any],
    val: tuple[Tensor, Tensor],
    window_sizes: Sequence[int],
    strides: Sequence[int] = (1,),
    merges: Sequence[str] = ("ada",),
    regressors: Sequence[Any] = ("ridge",),
    latent_grid: str | Sequence[int] = "eq5.1",
    alpha_grid: str | Sequence[float] = "dissertation",
    param_grid: Mapping[str, Sequence[Any]] | None = None,
    val_mask: Tensor | None = None,
    fs_model: float | None = None,
    decomposition: str | None = None,
    fill: float | str = 0.0,
) -> tuple[SearchData, list[tuple[Candidate, dict[str, Any]]]]:
    """Everything of a search that can be checked before the first fit.

    The recordings against each other and the rig (at ``fs_model``), the candidates
    (:func:`expand_candidates`) and their grids (:func:`check_search`). :func:`grid_search`
    starts with it; a caller that runs several searches (the experiment runner) calls it
    for all of them first. The arguments are :func:`grid_search`'s.

    Returns:
        The search data and the checked ``(candidate, grids)`` pairs.
    """
    data = search_data(rig, train, val, val_mask, fs_model)
    candidates = expand_candidates(
        window_sizes, strides, merges, regressors, decomposition=decomposition, fill=fill
    )
    grids = {"n_components": latent_grid, "alpha": alpha_grid, **dict(param_grid or {})}
    return data, check_search(candidates, grids, data)
