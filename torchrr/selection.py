"""Cross-validation scored through the rig (dissertation sections 4.2-4.4).

Every candidate is judged by its **output** error (:mod:`torchrr.scoring`). The outer loop
runs over window configurations and regressors (Fig. 4.2); the inner loop runs over the
regularisation path of one decomposition (Fig. 4.3). The search is built from small steps:
:func:`expand_candidates` and :func:`check_search` (everything knowable is checked before the
first fit), :func:`score_candidate`, :func:`choose` and :func:`refit_best`, the one refit that
:func:`grid_search` and the experiments share. A drive that makes the rig diverge scores
``inf``; any other exception from the rig follows ``error_score`` (scikit-learn's
convention), so that one rig fault does not lose the table. Given an executor,
:func:`grid_search` runs one work unit per window configuration (:func:`score_unit`) on it
and reassembles the table in the serial order.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor, nn
from tqdm.auto import tqdm

import torchrr._checks as _checks
from torchrr._parallel import check_picklable, portable_error, recorded_warnings
from torchrr.functional import WindowSpec, n_windows
from torchrr.limits import DriveLimits
from torchrr.maps import has_path, map_regularisation, map_target
from torchrr.nn.regressors import LatentRankError
from torchrr.nn.regressors.base import LatentRegressor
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
from torchrr.scoring import RigFault, channel_names, check_scorable, score_drives
from torchrr.signals import resample, resample_to_length

__all__ = [
    "Candidate",
    "CandidateOutcome",
    "GridSearchResult",
    "RefitRankWarning",
    "RigErrorWarning",
    "SearchData",
    "SkippedCellsWarning",
    "check_grid_spec",
    "check_search",
    "choose",
    "expand_candidates",
    "grid_search",
    "plan_search",
    "refit_best",
    "regressor_templates",
    "regularisation_grid",
    "score_candidate",
    "score_search",
    "score_unit",
    "template_for",
]

#: The dissertation's grids by the name of the swept hyper-parameter (eq. 5.1, section 7.1).
DEFAULT_GRIDS: dict[str, str] = {"n_components": "eq5.1", "alpha": "dissertation"}


class SkippedCellsWarning(UserWarning):
    """Explicit latent-grid values above a configuration's rank were skipped."""


class RigErrorWarning(UserWarning):
    """The rig raised on a grid cell's validation drive; the cell scored ``error_score``.

    Issued by :func:`grid_search` for any exception from the rig other than
    :class:`~torchrr.rig.RigDivergedError` (a lost connection, a bug in a user's rig), once
    per cell, naming the exception and the cell.
    """


class RefitRankWarning(UserWarning):
    """The refit data offer fewer latent variables than the chosen cell; the refit clamps.

    See :func:`refit_best`.
    """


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
            validation input MFFE, the cost, the latent variables available
            (``max_components``) and ``rig_error``: ``None``, or the exception the rig raised
            on the cell's drives as ``"Type: message"`` (the cell scored ``error_score``).
        model: the final model refit on training + validation (section 4.4.3), or ``None``.
        timings: wall seconds per stage (summed over the workers, with an executor).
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
    return _skip_above(spec, path.max_components, window, "latent variables available")


def _skip_above(values: list[int], bound: int, window: WindowSpec, what: str) -> list[int]:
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
                spec = _skip_above(spec, bound, cand.spec, "windows or columns")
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


def _candidate_drives(
    cand: Candidate, data: SearchData, grids: Mapping[str, Any], timings: dict[str, float]
) -> tuple[Tensor | None, list[Any], int | None]:
    """Validation drives ``(G, B, q, m)`` at the model rate for every grid value of ``cand``.

    Regressors with a ``path()`` are decomposed once; others are fitted once per value, and
    latent counts that their fit refuses (:class:`~torchrr.nn.regressors.LatentRankError`)
    are skipped with a :class:`SkippedCellsWarning`.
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
    grid = [None]
    if name is not None:
        grid = check_grid_spec(name, grids.get(name), owner=cand.name, has_path=False)
    drives, kept, refused = [], [], []
    for value in grid:
        reg = clone(cand.regressor)
        if name is not None:
            reg.set_params(**{name: value})
        try:
            rec = ResponseReconstructor(s.size, reg, **window).fit(u_fit, z_fit)
        except LatentRankError as err:
            refused.append(value)
            bound = err.bound
            continue
        drives.append(rec(data.z_val_model))
        kept.append(value)
    _add(timings, "fit_path", time.perf_counter() - t0)  # one fit per value: no split
    if refused:
        _skip_above(kept + refused, bound, s, "latent variables available")
    return (torch.stack(drives) if drives else None), kept, None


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
    error_score: float | str = math.inf,
    faults: list[RigFault] | None = None,
    limits: DriveLimits | None = None,
) -> list[dict[str, Any]]:
    """Fit one candidate, reconstruct the validation drives along its grid, score them.

    Args:
        rig, cand, data, grids, cost: the rig, the candidate, the recordings, the grids by
            hyper-parameter name and the cost sensors.
        rig_batch: drives simulated per rig call.
        timings: wall seconds per stage, accumulated in place.
        error_score: what a cell scores when the rig raises on one of its drives anything
            but :class:`~torchrr.rig.RigDivergedError`: a number (default ``inf``), with a
            :class:`RigErrorWarning` naming the exception and the cell; or ``"raise"`` to
            re-raise the exception. Diverged drives always score ``inf``.
        faults: a list that collects the rig's faults (indices into the ``G * B_v``
            validation drives of this candidate).
        limits: drive limits (:class:`~torchrr.limits.DriveLimits`): drives are limited
            before they are played, and each row has ``"limits"``, the worst status of its
            drives (``"ok"``, ``"scaled"``, ``"clipped"`` or ``"refused"``).

    Returns:
        One table row per grid value (empty when every explicit value was skipped).
    """
    error_score = _checks.check_error_score(error_score)
    timings = {} if timings is None else timings
    u_hat, grid, max_components = _candidate_drives(cand, data, grids, timings)
    if u_hat is None:
        return []
    t0 = time.perf_counter()
    if data.reduced:
        u_hat = resample_to_length(u_hat, data.fs_model, data.fs_rig, data.z_val.shape[-1])
    t1 = time.perf_counter()
    _add(timings, "reconstruct", t1 - t0)
    found: list[RigFault] | None = None if error_score == "raise" else []
    in_err, out_err, _ = score_drives(
        rig,
        u_hat,
        data.u_val,
        data.z_val,
        mask=data.val_mask,
        batch_size=rig_batch,
        faults=found,
        limits=limits,
    )
    _add(timings, "rig_and_score", time.perf_counter() - t1)
    sensors = tuple(rig.sensors)
    costs = out_err[:, [sensors.index(s) for s in cost]].mean(1)
    inputs = channel_names(in_err.shape[1])
    by_cell = _faults_by_cell(found or [], data.u_val.shape[0])
    rows = []
    for g, value in enumerate(grid):
        c = float(costs[g])
        row = {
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
            "rig_error": None,
        }
        if g in by_cell:
            _score_fault(row, by_cell[g], data.u_val.shape[0], float(error_score))
        rows.append(row)
    if limits is not None:
        for row, status in zip(rows, limit_status(limits, u_hat, data.fs_rig)):
            row["limits"] = status
    if faults is not None:
        faults.extend(found or [])
    return rows


def limit_status(limits: DriveLimits, u_hat: Tensor, fs: float) -> list[str]:
    """The worst limit status of each grid value's drives ``(G, B, q, m)``."""
    order = ("ok", "scaled", "clipped", "refused")
    out = []
    for drives in u_hat:
        _, actions = limits.enforce_each(drives, fs)
        out.append(max((a.status for a in actions), key=order.index))
    return out


def _faults_by_cell(faults: Sequence[RigFault], b: int) -> dict[int, list[RigFault]]:
    """The faults of each grid index, from indices into the ``G * B`` drives."""
    out: dict[int, list[RigFault]] = {}
    for f in faults:
        out.setdefault(f.index // b, []).append(f)
    return out


def _cell_label(row: Mapping[str, Any]) -> str:
    """A grid cell in words: window, stride, merge, regressor and its swept value."""
    value = "" if row["regularisation"] is None else f" {row['regularisation']}={row['value']}"
    return (
        f"window {row['window_size']}, stride {row['stride']}, merge {row['merge']!r}, "
        f"{row['regressor']}{value}"
    )


def _score_fault(
    row: dict[str, Any], faults: Sequence[RigFault], b: int, error_score: float
) -> None:
    """Score a cell on whose drives the rig raised ``error_score``, with a warning."""
    err = faults[-1].error
    row["val_mffe"] = dict.fromkeys(row["val_mffe"], error_score)
    row["val_input_mffe"] = dict.fromkeys(row["val_input_mffe"], error_score)
    row["cost"] = error_score
    row["rig_error"] = f"{type(err).__name__}: {err}"
    warnings.warn(
        f"The rig raised {type(err).__name__}: {err} on {len(faults)} of the {b} validation "
        f"drive(s) of the cell {_cell_label(row)}; the cell scores {error_score} "
        "(error_score). Pass error_score='raise' to stop at the exception instead.",
        RigErrorWarning,
        stacklevel=3,
    )


def choose(table: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The row of lowest cost; refuses an empty table or one where every cell scored inf.

    The error for an all-``inf`` table says whether the rig raised on some cells (their
    ``rig_error``) or diverged on every one.
    """
    if not table:
        raise ValueError(
            "No grid cell could be evaluated: every explicit latent_grid value exceeds the "
            "latent variables available for these window sizes."
        )
    best = dict(min(table, key=lambda r: r["cost"]))
    if not math.isfinite(best["cost"]):
        faulted = [r["rig_error"] for r in table if r.get("rig_error")]
        if faulted:
            raise RuntimeError(
                f"Every grid cell scored inf: the rig raised on {len(faulted)} cell(s) "
                f"(last: {faulted[-1]}; see the RigErrorWarning messages) and the validation "
                "drives of the others made it diverge."
            )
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

    A latent count chosen on the training windows can exceed the numerical rank of the
    refit windows, because the rank cutoff ``s_max * max(n, p) * eps``
    (:func:`~torchrr.nn.regressors.base.matrix_rank_tol`) grows with the number of windows
    ``n``. The refit then **clamps** ``n_components`` to the rank of the refit data, with a
    :class:`RefitRankWarning`, instead of failing after a successful search; the fitted
    regressor's ``n_components`` says what was used.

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
    name = best.get("regularisation")
    value = best.get("value")
    try:
        return _refit(best, regressor, name, value, u, z, fs_rig, fs_model)
    except LatentRankError as err:
        if name != "n_components":
            raise
        warnings.warn(
            f"The chosen n_components={value} exceeds the {err.bound} latent variables of the "
            "refit data (the numerical-rank cutoff s_max * max(n, p) * eps grows with the "
            f"number of windows); the final model uses n_components={err.bound}.",
            RefitRankWarning,
            stacklevel=2,
        )
        return _refit(best, regressor, name, err.bound, u, z, fs_rig, fs_model)


def _refit(
    best: Mapping[str, Any],
    regressor: Any,
    name: str | None,
    value: Any,
    u: Sequence[Tensor],
    z: Sequence[Tensor],
    fs_rig: float,
    fs_model: float | None,
) -> nn.Module:
    reg = clone(resolve_regressor(regressor))
    if name is not None:
        reg.set_params(**{name: value})
    rec = ResponseReconstructor(
        best["window_size"], reg, stride=best["stride"], merge=best["merge"]
    )
    return with_rate(rec, fs_rig, fs_model).fit(list(u), list(z))


@dataclass
class CandidateOutcome:
    """What one work unit of a search returns (:func:`score_unit`); it pickles.

    Attributes:
        rows: the candidate's table rows.
        faults: validation drives on which the rig raised (see ``error_score``).
        drives: validation drives of the candidate (rows times recordings).
        error: the exception of the last fault, or ``None``.
        caught: the warnings issued, as ``(category, text, filename, lineno)``.
        timings: wall seconds per stage.
    """

    rows: list[dict[str, Any]]
    faults: int
    drives: int
    error: BaseException | None
    caught: list[tuple[type[Warning], str, str, int]]
    timings: dict[str, float]


def score_unit(
    rig: Any,
    cand: Candidate,
    data: SearchData,
    grids: Mapping[str, Any],
    cost: Sequence[str],
    *,
    rig_batch: int,
    error_score: float | str,
    limits: DriveLimits | None = None,
    parent: int | None = None,
    worker_threads: int | None = None,
) -> CandidateOutcome:
    """The work unit of a search: :func:`score_candidate` with its warnings recorded.

    Run in the caller's process, or in a worker of an executor. In a worker process (its
    process id differs from ``parent``), torch first gets ``worker_threads`` threads.

    Args:
        rig, cand, data, grids, cost, rig_batch, error_score, limits: as
            :func:`score_candidate`.
        parent: the process id of the search's caller.
        worker_threads: torch threads in a worker process; ``None`` leaves them alone.

    Returns:
        A :class:`CandidateOutcome`.
    """
    if worker_threads is not None and parent is not None and os.getpid() != parent:
        if torch.get_num_threads() != worker_threads:
            torch.set_num_threads(worker_threads)
    faults: list[RigFault] = []
    timings: dict[str, float] = {}
    with recorded_warnings() as caught:
        rows = score_candidate(
            rig,
            cand,
            data,
            grids,
            cost,
            rig_batch=rig_batch,
            timings=timings,
            error_score=error_score,
            faults=faults,
            limits=limits,
        )
    error = faults[-1].error if faults else None
    drives = len(rows) * data.u_val.shape[0]
    return CandidateOutcome(rows, len(faults), drives, error, caught, timings)


def _remote_unit(*args: Any, **kwargs: Any) -> CandidateOutcome:
    """:func:`score_unit` whose rig exception survives the way back from a worker process."""
    out = score_unit(*args, **kwargs)
    out.error = portable_error(out.error)
    return out


def _take(out: CandidateOutcome, answered: bool, timings: dict[str, float]) -> bool:
    """Re-issue a finished candidate's warnings and add its timings; stop for a broken rig.

    A rig that raised on every drive of a candidate before it ever returned a response
    (``answered``) is broken: its exception is raised, with a note, and the candidate's
    :class:`RigErrorWarning` messages are dropped.

    Returns:
        Whether the rig has now returned a response.
    """
    stop = not answered and 0 < out.faults == out.drives
    for category, text, filename, lineno in out.caught:
        if not (stop and issubclass(category, RigErrorWarning)):
            warnings.warn_explicit(text, category, filename, lineno)
    if stop:
        _stop_search(out.error, out.faults, out.rows[0])
    for key, value in out.timings.items():
        _add(timings, key, value)
    return answered or out.faults < out.drives


def score_search(
    rig: Any,
    plan: Sequence[tuple[Candidate, Mapping[str, Any]]],
    data: SearchData,
    cost: Sequence[str],
    *,
    rig_batch: int,
    timings: dict[str, float],
    error_score: float | str,
    verbose: bool,
    limits: DriveLimits | None = None,
    executor: Executor | None = None,
    worker_threads: int | None = 1,
) -> list[dict[str, Any]]:
    """Score every checked candidate (:func:`check_search`) into one table.

    A rig that raises on every drive of the first candidate it finishes, before it ever
    returned a response, is broken rather than challenged by a candidate: the search stops
    with that exception (a note says why) instead of scoring every cell ``error_score``.

    Args:
        rig, plan, data, cost: the rig, the checked candidates, the recordings, the cost.
        rig_batch, error_score, verbose: as :func:`grid_search`.
        timings: wall seconds per stage, accumulated in place.
        executor: ``None`` (one candidate after the other here) or an executor that runs
            one :func:`score_unit` per candidate (see :func:`grid_search`).
        worker_threads: torch threads in the executor's worker processes.

    Returns:
        The table rows, in the order of ``plan``.
    """
    kw = dict(rig_batch=rig_batch, error_score=error_score, limits=limits)
    if executor is not None:
        return _score_on(executor, rig, plan, data, cost, kw, timings, verbose, worker_threads)
    table: list[dict[str, Any]] = []
    answered = False  # has the rig returned a response (finite or diverged) yet
    for cand, grids in tqdm(plan, disable=not verbose, desc="grid_search"):
        out = score_unit(rig, cand, data, grids, cost, **kw)
        answered = _take(out, answered, timings)
        table += out.rows
    return table


def _score_on(
    executor: Executor,
    rig: Any,
    plan: Sequence[tuple[Candidate, Mapping[str, Any]]],
    data: SearchData,
    cost: Sequence[str],
    kw: dict[str, Any],
    timings: dict[str, float],
    verbose: bool,
    worker_threads: int | None,
) -> list[dict[str, Any]]:
    """:func:`score_search` on an executor: one work unit per candidate, taken as they finish.

    Warnings are re-issued in the order of ``plan`` (each candidate once those before it have
    finished), so the caller sees what a serial search shows. Work not yet started is
    cancelled when the search stops early.
    """
    regressors = {f"regressor {c.name}": c.regressor for c, _ in plan}
    check_picklable(executor, {"rig": rig, **regressors})
    kw = dict(kw, parent=os.getpid(), worker_threads=worker_threads)
    futures = {
        executor.submit(_remote_unit, rig, cand, data, grids, list(cost), **kw): i
        for i, (cand, grids) in enumerate(plan)
    }
    outcomes: list[CandidateOutcome | None] = [None] * len(plan)
    done = 0  # candidates whose warnings are re-issued, in plan order
    answered = False
    try:
        with tqdm(total=len(plan), disable=not verbose, desc="grid_search") as bar:
            for future in as_completed(futures):
                out = future.result()
                bar.update(1)
                if not answered and 0 < out.faults == out.drives:
                    _take(out, False, timings)  # a broken rig: raises
                answered = answered or out.faults < out.drives
                outcomes[futures[future]] = out
                while done < len(plan) and outcomes[done] is not None:
                    _take(outcomes[done], True, timings)
                    done += 1
    finally:
        for future in futures:
            future.cancel()
    return [row for out in outcomes for row in out.rows]


def _stop_search(err: Exception, n: int, row: Mapping[str, Any]) -> None:
    """Re-raise the exception of a rig that has failed on every drive so far, with a note."""
    err.add_note(
        f"grid_search stopped: the rig raised on all {n} validation drives of the first "
        f"candidate ({_cell_label(row)}) and has not returned a response yet, so the rig "
        "itself fails. Fix the rig; raise torchrr.rig.RigDivergedError only for drives that "
        "make it diverge."
    )
    raise err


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
        window_sizes, strides, merges, regressors, decomposition=decomposition
    )
    grids = {"n_components": latent_grid, "alpha": alpha_grid, **dict(param_grid or {})}
    return data, check_search(candidates, grids, data)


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
    error_score: float | str = math.inf,
    limits: DriveLimits | None = None,
    executor: Executor | None = None,
    worker_threads: int | None = 1,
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
        decomposition: ``"svd"``, ``"gram"`` or ``"structured"`` (products from the
            signals, no window matrix) for the regressors that take a ``decomposition``
            (PCR and Ridge); ``None``: their own setting.
        error_score: what a cell scores when the rig raises anything but
            :class:`~torchrr.rig.RigDivergedError` on one of its validation drives
            (scikit-learn's convention): a number, by default ``inf``, with a
            :class:`RigErrorWarning` naming the exception and the cell, so that one fault
            does not lose the table; or ``"raise"`` to re-raise the exception. A rig that
            raises on every drive of the first candidate, before it ever returned a
            response, stops the search with its exception. Diverged drives always score
            ``inf``.
        limits: drive limits (:class:`~torchrr.limits.DriveLimits`): every validation drive
            is limited by its policy before it is played, and the table's ``"limits"``
            column flags the cells whose drives broke them.
        executor: ``None`` to score the window configurations one after the other, or any
            :class:`concurrent.futures.Executor` (a ``ProcessPoolExecutor``, a
            ``ThreadPoolExecutor``, a Dask cluster's ``distributed.Client.get_executor()``)
            that scores one configuration (candidate) per task: its path fitted on the
            training data, the validation drives reconstructed along its grid and run
            through the rig. The table, its order, the chosen cell and the refit model are
            those of the serial search; the progress bar advances as candidates finish, and
            the warnings of each candidate (:class:`RigErrorWarning` included) are re-issued
            here in the serial order. Except for a thread pool, the rig and the regressors
            must pickle (a :class:`~torchrr.rig.FunctionRig` around a module-level function
            does, one around a lambda does not); the executor is not shut down. With an
            executor, ``timings`` sum the workers' seconds.
        worker_threads: torch threads (``torch.set_num_threads``) in each worker process,
            set before its first candidate: 1 by default, so that a pool of one worker per
            core does not oversubscribe the cores; ``None`` leaves the workers' setting
            (e.g. made by the pool's initializer). Threads of the caller's own process (a
            thread pool) are never changed. torch's CPU kernels round differently at
            different thread counts (about 1e-10 relative in the costs), so a process pool
            reproduces bit for bit a serial search run at ``worker_threads`` threads. More
            than one thread needs a ``"spawn"`` or ``"forkserver"`` pool: the OpenMP
            threads of a process that has used them do not survive ``fork``, and a forked
            worker with several threads can hang.

    Returns:
        A :class:`GridSearchResult`; the ``rig_error`` of a row names the exception the rig
        raised on that cell, if any.

    Raises:
        ValueError, TypeError: for invalid arguments, found before the first fit (see
            :func:`plan_search`).

    Shape:
        - train: ``u`` ``(B, q, m)`` and ``z`` ``(B, o, m)``, or sequences of ``(B_i, ., m_i)``.
        - val: ``u`` ``(B_v, q, m_v)`` and ``z`` ``(B_v, o, m_v)``; val_mask ``(m_v,)``.
    """
    t_start = time.perf_counter()
    data, plan = plan_search(
        rig,
        train=train,
        val=val,
        window_sizes=window_sizes,
        strides=strides,
        merges=merges,
        regressors=regressors,
        latent_grid=latent_grid,
        alpha_grid=alpha_grid,
        param_grid=param_grid,
        val_mask=val_mask,
        fs_model=fs_model,
        decomposition=decomposition,
    )
    cost_sensors = check_cost(rig, cost)
    check_scorable(data.z_val, rig.sensors, cost_sensors, data.val_mask)
    rig_batch = _checks.check_int(rig_batch, "rig_batch", minimum=1)
    error_score = _checks.check_error_score(error_score)
    if executor is not None and not isinstance(executor, Executor):
        raise TypeError(
            "executor must be None or a concurrent.futures.Executor (e.g. a "
            "ProcessPoolExecutor, or distributed.Client(...).get_executor()), got "
            f"{type(executor).__name__}."
        )
    if worker_threads is not None:
        worker_threads = _checks.check_int(worker_threads, "worker_threads", minimum=1)
    timings = {"fit_path": 0.0, "reconstruct": 0.0, "rig_and_score": 0.0, "refit": 0.0}
    table = score_search(
        rig,
        plan,
        data,
        cost_sensors,
        rig_batch=rig_batch,
        timings=timings,
        error_score=error_score,
        verbose=verbose,
        limits=limits,
        executor=executor,
        worker_threads=worker_threads,
    )
    best = choose(table)
    model = None
    if refit:
        t0 = time.perf_counter()
        template = template_for(best, [c.regressor for c, _ in plan])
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
