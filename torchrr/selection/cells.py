"""Scoring candidates: one window configuration fitted, its validation drives along the grid
run through the rig, rig faults handled by ``error_score``; serially or on an executor."""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor
from tqdm.auto import tqdm

import torchrr._checks as _checks
from torchrr._parallel import check_picklable, portable_error, recorded_warnings
from torchrr.limits import DriveLimits, worst_status
from torchrr.maps import has_path
from torchrr.nn.regressors import LatentRankError
from torchrr.params import clone
from torchrr.reconstruct import ReconstructionPath, ResponseReconstructor, reconstruct_shared
from torchrr.scoring import RigFault, channel_names, score_drives
from torchrr.selection.errors import RigErrorWarning
from torchrr.selection.plan import (
    DEFAULT_GRIDS,
    Candidate,
    SearchData,
    check_grid_spec,
    regularisation_grid,
    skip_above,
)
from torchrr.signals import resample_to_length

__all__ = ["CandidateOutcome", "limit_status", "score_candidate", "score_search", "score_unit"]


def _unfitted_path(cand: Candidate) -> ReconstructionPath:
    s = cand.spec
    return ReconstructionPath(s.size, cand.regressor, stride=s.stride, merge=s.merge, fill=s.fill)


def share_key(cand: Candidate) -> tuple | None:
    """The decomposition a candidate's path shares with others on the same recordings
    (:attr:`~torchrr.reconstruct.ReconstructionPath.decomposition_key`), or ``None``."""
    if cand.regularisation is None or not has_path(cand.regressor):
        return None
    return _unfitted_path(cand).decomposition_key


def _groups_by_key(plan: Sequence[tuple[Candidate, Mapping[str, Any]]]) -> dict[Any, list[int]]:
    """Indices into ``plan`` by :func:`share_key`, in plan order; a candidate without a key
    is a group of its own, under ``("alone", index)``."""
    groups: dict[Any, list[int]] = {}
    for i, (cand, _) in enumerate(plan):
        key = share_key(cand)
        groups.setdefault(("alone", i) if key is None else key, []).append(i)
    return groups


def share_groups(plan: Sequence[tuple[Candidate, Mapping[str, Any]]]) -> list[list[int]]:
    """Indices into ``plan`` grouped by :func:`share_key`, each group and the groups in plan
    order; a candidate without a key is a group of its own."""
    return list(_groups_by_key(plan).values())


@dataclass
class SharedFits:
    """What the candidates of a search share (:func:`share_key`): one decomposition per key,
    and the validation drives that a candidate's first companion reconstructed for it.

    Attributes:
        members: the plan's ``(candidate, grids)`` pairs by share key.
        paths: the fitted path of each key that later candidates take.
        drives: ``(drives, grid, max_components)`` by ``id(candidate)``, for candidates whose
            drives were reconstructed jointly with an earlier one (:func:`reconstruct_shared`).
    """

    members: dict[Any, list[tuple[Candidate, Mapping[str, Any]]]]
    paths: dict[Any, ReconstructionPath] = field(default_factory=dict)
    drives: dict[int, tuple[Tensor | None, list[Any], int | None]] = field(default_factory=dict)

    @classmethod
    def of(cls, plan: Sequence[tuple[Candidate, Mapping[str, Any]]]) -> SharedFits:
        groups = _groups_by_key(plan).items()
        return cls({k: [plan[i] for i in g] for k, g in groups if k[0] != "alone"})

    def release(self, cand: Candidate) -> None:
        """Forget a decomposition once the last candidate of its key is done."""
        for key, members in self.members.items():
            if members[-1][0] is cand:
                self.paths.pop(key, None)


def _fitted_path(
    cand: Candidate, u_fit: list[Tensor], z_fit: list[Tensor], shared: SharedFits | None
) -> ReconstructionPath:
    """``cand``'s path fitted on the training recordings, or made from the decomposition of
    a path in ``shared`` with the same key (PCR and Ridge on one window: one SVD)."""
    path = _unfitted_path(cand)
    key = path.decomposition_key
    if shared is None or key is None:
        return path.fit(u_fit, z_fit)
    if key in shared.paths:
        return path.fit_like(shared.paths[key])
    shared.paths[key] = path.fit(u_fit, z_fit)
    return path


def _path_grid(path: ReconstructionPath, cand: Candidate, grids: Mapping[str, Any]) -> list:
    name = cand.regularisation
    return regularisation_grid(path, name, grids.get(name, DEFAULT_GRIDS.get(name)), cand.spec)


def _path_drives(
    cand: Candidate, path: ReconstructionPath, grid: list, z: Tensor, shared: SharedFits | None
) -> Tensor:
    """``cand``'s drives along ``grid``; with ``shared``, those of its companions (same
    decomposition and window specification, not yet scored) too, in one evaluation."""
    key = path.decomposition_key
    if shared is None or key is None:
        return path.reconstruct_path(z, grid)
    companions, paths, grid_list = [], [path], [grid]
    after = False
    for other, other_grids in shared.members.get(key, []):
        if other is cand:
            after = True
        elif after and other.spec == cand.spec and id(other) not in shared.drives:
            mate = _unfitted_path(other).fit_like(path)
            mate_grid = _path_grid(mate, other, other_grids)
            if not mate_grid:
                shared.drives[id(other)] = (None, [], mate.max_components)
                continue
            companions.append((other, mate))
            paths.append(mate)
            grid_list.append(mate_grid)
    drives = reconstruct_shared(paths, z, grid_list)
    for (other, mate), d, g in zip(companions, drives[1:], grid_list[1:]):
        shared.drives[id(other)] = (d, g, mate.max_components)
    return drives[0]


def _candidate_drives(
    cand: Candidate,
    data: SearchData,
    grids: Mapping[str, Any],
    timings: dict[str, float],
    shared: SharedFits | None = None,
) -> tuple[Tensor | None, list[Any], int | None]:
    """Validation drives ``(G, B, q, m)`` at the model rate for every grid value of ``cand``.

    Regressors with a ``path()`` are decomposed once, and with ``shared`` once for all the
    candidates of one :func:`share_key` (their drives then come from one evaluation, see
    :func:`_path_drives`); others are fitted once per value, and latent counts that their
    fit refuses (:class:`~torchrr.nn.regressors.LatentRankError`) are skipped with a
    :class:`SkippedCellsWarning`.
    """
    t0 = time.perf_counter()
    u_fit, z_fit = [r[None] for r in data.u_fit], [r[None] for r in data.z_fit]
    s = cand.spec
    window = dict(stride=s.stride, merge=s.merge, fill=s.fill)
    name = cand.regularisation
    if name is not None and has_path(cand.regressor):
        if shared is not None and id(cand) in shared.drives:
            return shared.drives.pop(id(cand))
        path = _fitted_path(cand, u_fit, z_fit, shared)
        t1 = time.perf_counter()
        _add(timings, "fit_path", t1 - t0)
        grid = _path_grid(path, cand, grids)
        if not grid:
            return None, [], path.max_components
        drives = _path_drives(cand, path, grid, data.z_val_model, shared)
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
        skip_above(kept + refused, bound, s, "latent variables available")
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
    shared: SharedFits | None = None,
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
        shared: what the search's candidates share (:class:`SharedFits`), taken and filled
            in place: a candidate whose decomposition is there does not decompose again.

    Returns:
        One table row per grid value (empty when every explicit value was skipped).
    """
    error_score = _checks.check_error_score(error_score)
    timings = {} if timings is None else timings
    u_hat, grid, max_components = _candidate_drives(cand, data, grids, timings, shared)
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
            "fill": cand.spec.fill,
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
    out = []
    for drives in u_hat:
        _, actions = limits.enforce_each(drives, fs)
        out.append(worst_status(a.status for a in actions))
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
    shared: SharedFits | None = None,
) -> CandidateOutcome:
    """The work unit of a search: :func:`score_candidate` with its warnings recorded.

    Run in the caller's process, or in a worker of an executor. In a worker process (its
    process id differs from ``parent``), torch first gets ``worker_threads`` threads.

    Args:
        rig, cand, data, grids, cost, rig_batch, error_score, limits: as
            :func:`score_candidate`.
        parent: the process id of the search's caller.
        worker_threads: torch threads in a worker process; ``None`` leaves them alone.
        shared: as :func:`score_candidate`.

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
            shared=shared,
        )
    error = faults[-1].error if faults else None
    drives = len(rows) * data.u_val.shape[0]
    return CandidateOutcome(rows, len(faults), drives, error, caught, timings)


def _remote_group(
    rig: Any,
    items: Sequence[tuple[Candidate, Mapping[str, Any]]],
    data: SearchData,
    cost: Sequence[str],
    **kwargs: Any,
) -> list[CandidateOutcome]:
    """:func:`score_unit` for candidates that share one decomposition, in order, with their
    rig exceptions made to survive the way back from a worker process."""
    shared = SharedFits.of(items)
    outs = []
    for cand, grids in items:
        out = score_unit(rig, cand, data, grids, cost, shared=shared, **kwargs)
        out.error = portable_error(out.error)
        outs.append(out)
    return outs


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
    shared = SharedFits.of(plan)
    for cand, grids in tqdm(plan, disable=not verbose, desc="grid_search"):
        out = score_unit(rig, cand, data, grids, cost, shared=shared, **kw)
        answered = _take(out, answered, timings)
        table += out.rows
        shared.release(cand)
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
    """:func:`score_search` on an executor: one work unit per group of candidates that share a
    decomposition (:func:`share_groups`; one per candidate otherwise), taken as they finish.

    Warnings are re-issued in the order of ``plan`` (each candidate once those before it have
    finished), so the caller sees what a serial search shows. Work not yet started is
    cancelled when the search stops early.
    """
    regressors = {f"regressor {c.name}": c.regressor for c, _ in plan}
    check_picklable(executor, {"rig": rig, **regressors})
    kw = dict(kw, parent=os.getpid(), worker_threads=worker_threads)
    futures = {
        executor.submit(_remote_group, rig, [plan[i] for i in group], data, list(cost), **kw): group
        # The longest windows first: the last task to start is then a short one.
        for group in sorted(share_groups(plan), key=lambda g: -plan[g[0]][0].spec.size)
    }
    outcomes: list[CandidateOutcome | None] = [None] * len(plan)
    done = 0  # candidates whose warnings are re-issued, in plan order
    answered = False
    try:
        with tqdm(total=len(plan), disable=not verbose, desc="grid_search") as bar:
            for future in as_completed(futures):
                group_outs = future.result()
                bar.update(len(group_outs))
                for i, out in zip(futures[future], group_outs):
                    if not answered and 0 < out.faults == out.drives:
                        _take(out, False, timings)  # a broken rig: raises
                    answered = answered or out.faults < out.drives
                    outcomes[i] = out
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
