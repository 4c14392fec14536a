"""``grid_search``: the cross-validation of chapter 4 from its small steps."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from typing import Any

from torch import Tensor

import torchrr._checks as _checks
from torchrr.limits import DriveLimits
from torchrr.reconstruct import (
    as_recordings,
)
from torchrr.rig import check_cost
from torchrr.scoring import check_scorable
from torchrr.selection.cells import score_search
from torchrr.selection.plan import plan_search, template_for
from torchrr.selection.results import GridSearchResult, choose, refit_best

__all__ = ["grid_search"]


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
    fill: float | str = 0.0,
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
        fill: value of the drive samples that no window's merge rule gives, for every
            candidate, or ``"edge"`` (from the nearest prediction,
            :func:`~torchrr.functional.fill_edges`); the table's ``fill`` column and the
            refit model keep it.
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
            (PCR, Ridge, SBTR and FIR); ``None``: their own setting.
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
            that scores one window configuration per task, the longest windows first: its
            path fitted on the training data, the validation drives reconstructed along
            its grid and run through the rig, for every regressor that shares the
            configuration's decomposition (PCR and Ridge: one SVD, one reconstruction; a
            serial search shares them too). The table, its order, the chosen cell and the
            refit model are those of the serial search; the progress bar advances as
            candidates finish, and the warnings of each candidate (:class:`RigErrorWarning`
            included) are re-issued here in the serial order. Except for a thread pool,
            the rig and the regressors must pickle (a :class:`~torchrr.rig.FunctionRig`
            around a module-level function does, one around a lambda does not); the
            executor is not shut down. With an executor, ``timings`` sum the workers'
            seconds.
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
        fill=fill,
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
