"""Cross-validation scored through the rig (dissertation sections 4.2-4.4).

Every candidate is judged by its **output** error (:mod:`torchrr.scoring`). The outer loop
runs over window configurations and regressors (Fig. 4.2); the inner loop runs over the
regularisation path of one decomposition (Fig. 4.3). The search is built from small steps:
:func:`expand_candidates`, :func:`score_candidate`, :func:`choose` and :func:`refit_best`,
the one refit that :func:`grid_search` and the experiments share.
"""

from __future__ import annotations

import csv
import io
import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor, nn
from tqdm.auto import tqdm

import torchrr._checks as _checks
from torchrr.functional import WindowSpec
from torchrr.maps import has_path, map_regularisation, map_target
from torchrr.params import clone
from torchrr.reconstruct import (
    ReconstructionPath,
    ResponseReconstructor,
    as_recordings,
    check_pairs,
    resolve_regressor,
    with_rate,
)
from torchrr.rig import check_cost, check_rig
from torchrr.scoring import channel_names, score_drives
from torchrr.signals import resample, resample_to_length

__all__ = [
    "Candidate",
    "GridSearchResult",
    "SearchData",
    "SkippedCellsWarning",
    "choose",
    "expand_candidates",
    "grid_search",
    "refit_best",
    "regressor_templates",
    "regularisation_grid",
    "score_candidate",
    "template_for",
]

#: The dissertation's grids by the name of the swept hyper-parameter (eq. 5.1, section 7.1).
DEFAULT_GRIDS: dict[str, str] = {"n_components": "eq5.1", "alpha": "dissertation"}


class SkippedCellsWarning(UserWarning):
    """Explicit latent-grid values above a configuration's rank were skipped."""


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


@dataclass
class GridSearchResult:
    """What :func:`grid_search` found.

    Attributes:
        best: the winning cell: window_size, stride, merge, regressor, regularisation (name
            and value), val_mffe per sensor, cost.
        table: one row per grid cell with the validation output MFFE per sensor, the
            validation input MFFE, the cost and the latent variables available
            (``max_components``).
        model: the final model refit on training + validation (section 4.4.3), or ``None``.
        timings: wall seconds per stage.
        sensors: the rig's sensor names.
        cost: the sensors whose mean MFFE is minimised.
    """

    best: dict[str, Any]
    table: list[dict[str, Any]]
    model: nn.Module | None
    timings: dict[str, float]
    sensors: tuple[str, ...]
    cost: tuple[str, ...]
    extra: dict[str, Any] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        """Flat rows (per-sensor MFFE as ``val_<sensor>`` columns) for CSV or DataFrames."""
        return flat_rows(self.table)

    def to_csv(self) -> str:
        """The table as CSV text."""
        return rows_to_csv(self.rows())


def flat_rows(table: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Table rows with the per-sensor and per-channel MFFE as ``val_<name>`` columns."""
    flat = []
    for row in table:
        r = {k: v for k, v in row.items() if k not in ("val_mffe", "val_input_mffe")}
        r.update({f"val_{s}": v for s, v in row["val_mffe"].items()})
        r.update({f"val_{c}": v for c, v in row["val_input_mffe"].items()})
        flat.append(r)
    return flat


def rows_to_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV text of flat rows (the columns of the first row)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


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
    _checks.check_signal(u_val, "val u")
    _checks.check_signal(z_val, "val z")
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
) -> list[Candidate]:
    """Every valid window configuration for every regressor, checked before any fit.

    Merge ``"none"`` uses stride = window size, and centre-target regressors (FIR) use the
    ``"centre"`` merge, so such cells repeat across strides or merges; they appear once.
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
                        size, stride, "ada" if target == "centre" else merge, 0.0, target
                    )
                    out.setdefault((spec, id(t)), Candidate(spec, t))
    return list(out.values())


def regularisation_grid(path: Any, name: str, spec: Any, window: WindowSpec) -> list[Any]:
    """The grid values of one candidate: the dissertation's grid, or explicit values.

    ``"eq5.1"`` (latent variables) and ``"dissertation"`` (ridge constants) take the path's
    default grid. Explicit latent counts above the configuration's rank do not exist; they
    are skipped with a :class:`SkippedCellsWarning`, never clipped.
    """
    if isinstance(spec, str):
        expected = DEFAULT_GRIDS.get(name)
        if spec != expected or path is None:
            raise ValueError(
                f"The grid of {name!r} must be an explicit sequence"
                + (f" or {expected!r}" if expected else "")
                + f", got {spec!r}."
            )
        return path.default_grid()
    grid = list(spec)
    if not grid:
        raise ValueError(
            "An explicit regularisation grid must not be empty; give at least one value."
        )
    if name == "alpha":
        return [_checks.check_positive(v, "alpha_grid value", allow_zero=True) for v in grid]
    if name != "n_components":
        return grid
    values = [_checks.check_int(v, "latent_grid value", minimum=1) for v in grid]
    if path is None or path.max_components is None:
        return values
    kept = [v for v in values if v <= path.max_components]
    if len(kept) < len(values):
        warnings.warn(
            f"latent_grid values {[v for v in values if v > path.max_components]} exceed "
            f"the {path.max_components} latent variables available for window "
            f"{window.size} (stride {window.stride}); those cells are skipped.",
            SkippedCellsWarning,
            stacklevel=3,
        )
    return kept


def _candidate_drives(
    cand: Candidate, data: SearchData, grids: Mapping[str, Any], timings: dict[str, float]
) -> tuple[Tensor | None, list[Any], int | None]:
    """Validation drives ``(G, B, q, m)`` at the model rate for every grid value of ``cand``.

    Regressors with a ``path()`` are decomposed once; others are fitted once per value.
    """
    t0 = time.perf_counter()
    u_fit, z_fit = [r[None] for r in data.u_fit], [r[None] for r in data.z_fit]
    s = cand.spec
    window = dict(stride=s.stride, merge=s.merge, fill=s.fill)
    name = cand.regularisation
    if name is not None and has_path(cand.regressor):
        path = ReconstructionPath(s.size, cand.regressor, **window).fit(u_fit, z_fit)
        t1 = time.perf_counter()
        _add(timings, "fit_path", t1 - t0)
        grid = regularisation_grid(path, name, grids.get(name, DEFAULT_GRIDS.get(name)), s)
        if not grid:
            return None, [], path.max_components
        drives = path.reconstruct_path(data.z_val_model, grid)
        _add(timings, "reconstruct", time.perf_counter() - t1)
        return drives, grid, path.max_components
    if name is not None and (name not in grids or isinstance(grids[name], str)):
        raise ValueError(
            f"{cand.name} has no path(), so the dissertation's grids do not apply; give the "
            f"values of {name!r} as an explicit sequence (param_grid={{{name!r}: [...]}})."
        )
    grid = regularisation_grid(None, name, grids[name], s) if name is not None else [None]
    drives = []
    for value in grid:
        reg = clone(cand.regressor)
        if name is not None:
            reg.set_params(**{name: value})
        rec = ResponseReconstructor(s.size, reg, **window).fit(u_fit, z_fit)
        drives.append(rec(data.z_val_model))
    _add(timings, "fit_path", time.perf_counter() - t0)  # one fit per value: no split
    return torch.stack(drives), grid, None


def _add(timings: dict[str, float], key: str, seconds: float) -> None:
    timings[key] = timings.get(key, 0.0) + seconds


def score_candidate(
    rig: Any,
    cand: Candidate,
    data: SearchData,
    grids: Mapping[str, Any],
    cost: Sequence[str],
    *,
    rig_batch: int = 16,
    timings: dict[str, float] | None = None,
    limits: Any = None,
) -> list[dict[str, Any]]:
    """Fit one candidate, reconstruct the validation drives along its grid, score them.

    With ``limits`` (:class:`~torchrr.limits.DriveLimits`), drives are limited before they
    are played and each row has ``"limits"``: the worst status of its drives (``"ok"``,
    ``"scaled"``, ``"clipped"`` or ``"refused"``).

    Returns:
        One table row per grid value (empty when every explicit value was skipped).
    """
    timings = {} if timings is None else timings
    u_hat, grid, max_components = _candidate_drives(cand, data, grids, timings)
    if u_hat is None:
        return []
    t0 = time.perf_counter()
    if data.reduced:
        u_hat = resample_to_length(u_hat, data.fs_model, data.fs_rig, data.z_val.shape[-1])
    t1 = time.perf_counter()
    _add(timings, "reconstruct", t1 - t0)
    in_err, out_err, _ = score_drives(
        rig,
        u_hat,
        data.u_val,
        data.z_val,
        mask=data.val_mask,
        batch_size=rig_batch,
        limits=limits,
    )
    _add(timings, "rig_and_score", time.perf_counter() - t1)
    sensors = tuple(rig.sensors)
    cost_idx = [sensors.index(s) for s in cost]
    costs = out_err[:, cost_idx].mean(1)
    inputs = channel_names(in_err.shape[1])
    rows = []
    for g, value in enumerate(grid):
        c = float(costs[g])
        rows.append(
            {
                "window_size": cand.spec.size,
                "stride": cand.spec.stride,
                "merge": cand.spec.merge,
                "regressor": cand.name,
                "regularisation": cand.regularisation,
                "value": value,
                "max_components": max_components,
                "val_mffe": {s: float(out_err[g, i]) for i, s in enumerate(sensors)},
                "val_input_mffe": {ch: float(in_err[g, j]) for j, ch in enumerate(inputs)},
                "cost": c if math.isfinite(c) else math.inf,
            }
        )
    if limits is not None:
        for row, status in zip(rows, limit_status(limits, u_hat, data.fs_rig)):
            row["limits"] = status
    return rows


def limit_status(limits: Any, u_hat: Tensor, fs: float) -> list[str]:
    """The worst limit status of each grid value's drives ``(G, B, q, m)``."""
    order = ("ok", "scaled", "clipped", "refused")
    out = []
    for drives in u_hat:
        _, actions = limits.enforce_each(drives, fs)
        out.append(max((a.status for a in actions), key=order.index))
    return out


def choose(table: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The row of lowest cost; refuses an empty table or one where every drive diverged."""
    if not table:
        raise ValueError(
            "No grid cell could be evaluated: every explicit latent_grid value exceeds the "
            "latent variables available for these window sizes."
        )
    best = dict(min(table, key=lambda r: r["cost"]))
    if not math.isfinite(best["cost"]):
        raise RuntimeError("Every candidate's validation drive made the rig diverge.")
    return best


def refit_best(
    best: Mapping[str, Any],
    regressor: Any,
    u: Sequence[Tensor],
    z: Sequence[Tensor],
    *,
    fs_rig: float,
    fs_model: float | None = None,
) -> nn.Module:
    """The final model (section 4.4.3): the chosen cell fitted on the given recordings.

    Args:
        best: the chosen row (window_size, stride, merge, regularisation, value).
        regressor: the candidate's unfitted template (its other hyper-parameters are kept),
            or a regressor class or name.
        u: drive recordings ``(B_i, q, m_i)`` at the rig rate.
        z: response recordings ``(B_i, o, m_i)`` at the rig rate.
        fs_rig: the rig's rate in Hz.
        fs_model: the model's rate, when lower (then the model resamples, section 6.1.1).

    Returns:
        A fitted :class:`~torchrr.ResponseReconstructor`, or a
        :class:`~torchrr.reconstruct.ResampledReconstructor` around one.
    """
    reg = clone(resolve_regressor(regressor))
    if best.get("regularisation") is not None:
        reg.set_params(**{best["regularisation"]: best["value"]})
    rec = ResponseReconstructor(
        best["window_size"], reg, stride=best["stride"], merge=best["merge"]
    )
    return with_rate(rec, fs_rig, fs_model).fit(list(u), list(z))


def grid_search(
    rig: Any,
    *,
    train: tuple[Any, Any],
    val: tuple[Tensor, Tensor],
    window_sizes: Sequence[int],
    strides: Sequence[int] = (1,),
    merges: Sequence[str] = ("ada",),
    regressors: Sequence[Any] = ("ridge",),
    cost: str | Sequence[str] | None = None,
    latent_grid: str | Sequence[int] = "eq5.1",
    alpha_grid: str | Sequence[float] = "dissertation",
    param_grid: Mapping[str, Sequence[Any]] | None = None,
    val_mask: Tensor | None = None,
    fs_model: float | None = None,
    rig_batch: int = 16,
    refit: bool = True,
    verbose: bool = True,
    decomposition: str | None = None,
    limits: Any = None,
) -> GridSearchResult:
    """Choose window, merge, regressor and regularisation by validation output MFFE.

    Args:
        rig: any rig of the protocol (``fs``, ``n_inputs``, ``sensors``, callable
            ``(B, q, m) -> (B, o, m)``).
        train: ``(u, z)`` training drives ``(B, q, m)`` and responses ``(B, o, m)``, or
            sequences of recordings; windows never straddle two recordings.
        val: ``(u, z)`` validation recordings, held out before windowing (section 4.2).
        window_sizes: window lengths in samples (at ``fs_model`` when it is given).
        strides: strides to try; merge ``"none"`` always uses stride = window size.
        merges: merge methods to try.
        regressors: regressor instances (unfitted templates), classes or lower-case names
            (``"pcr"``, ``"ridge"``, ...); a user's regressor follows :mod:`torchrr.maps`.
        cost: sensor name(s) whose mean validation MFFE is minimised; default: the rig's
            ``default_cost`` (section 5.1 for the quarter car).
        latent_grid: ``"eq5.1"`` or explicit latent-variable counts.
        alpha_grid: ``"dissertation"`` (30 log-spaced values in ``[s_min 1e-5, s_max]``,
            section 7.1) or explicit ridge constants.
        param_grid: explicit values of other swept hyper-parameters, by name (for a user's
            regressor whose ``regularisation`` is neither ``n_components`` nor ``alpha``).
        val_mask: bool ``(m,)``, True on the scored validation samples (dead time excluded).
        fs_model: model at this rate (section 6.1.1); drives are upsampled to ``rig.fs``
            and scored at the rig rate.
        rig_batch: drives simulated per rig call.
        refit: refit the best cell on training + validation (section 4.4.3).
        verbose: show a progress bar.
        decomposition: ``"svd"`` or ``"gram"`` for the regressors that take a
            ``decomposition`` (PCR and Ridge); ``None``: their own setting.
        limits: drive limits (:class:`~torchrr.limits.DriveLimits`): every validation drive
            is limited by its policy before it is played, and the table's ``"limits"``
            column flags the cells whose drives broke them.

    Returns:
        A :class:`GridSearchResult`.

    Shape:
        - train: ``u`` ``(B, q, m)`` and ``z`` ``(B, o, m)``, or sequences of ``(B_i, ., m_i)``.
        - val: ``u`` ``(B_v, q, m_v)`` and ``z`` ``(B_v, o, m_v)``; val_mask ``(m_v,)``.
    """
    t_start = time.perf_counter()
    data = search_data(rig, train, val, val_mask, fs_model)
    cost_sensors = check_cost(rig, cost)
    candidates = expand_candidates(
        window_sizes, strides, merges, regressors, decomposition=decomposition
    )
    largest = max(c.spec.size for c in candidates)
    if largest > data.z_val_model.shape[-1]:
        raise ValueError(
            f"The validation set has {data.z_val_model.shape[-1]} samples (at "
            f"{data.fs_model} Hz) but the largest window is {largest}; use shorter windows "
            "or a longer validation recording."
        )
    grids = {"n_components": latent_grid, "alpha": alpha_grid, **dict(param_grid or {})}
    rig_batch = _checks.check_int(rig_batch, "rig_batch", minimum=1)
    timings = {"fit_path": 0.0, "reconstruct": 0.0, "rig_and_score": 0.0, "refit": 0.0}
    table: list[dict[str, Any]] = []
    for cand in tqdm(candidates, disable=not verbose, desc="grid_search"):
        table += score_candidate(
            rig,
            cand,
            data,
            grids,
            cost_sensors,
            rig_batch=rig_batch,
            timings=timings,
            limits=limits,
        )
    best = choose(table)
    model = None
    if refit:
        t0 = time.perf_counter()
        template = template_for(best, [c.regressor for c in candidates])
        u_all = [r[None] for r in as_recordings(train[0], "train u")] + [data.u_val]
        z_all = [r[None] for r in as_recordings(train[1], "train z")] + [data.z_val]
        model = refit_best(best, template, u_all, z_all, fs_rig=data.fs_rig, fs_model=data.fs_model)
        timings["refit"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    return GridSearchResult(
        best=best,
        table=table,
        model=model,
        timings=timings,
        sensors=tuple(rig.sensors),
        cost=cost_sensors,
    )
