"""The offset and ramp of each drive window: an isolating experiment of docs/results.md.

On the linear quarter car, a drive window's constant offset and linear ramp leave that
window's sprung acceleration and spring deflection unchanged: from the matching initial
state, the car moves with the road as one rigid body. So the response windows of a
``s_w``-sample window span ``s_w + 2`` directions (the state's 4 less those 2; PCR's
``L_max = s_w + 2``), and every predicted drive window holds a guess of its own offset and
ramp that only the training drives' statistics inform.

Each cell below is refit as the runner does (``examples/road_band.py``). On the validation
and test records, the error of every predicted window, ``E = W - U``, is split into its
least-squares offset-and-ramp part ``E P`` and the rest, and four drives are merged and
played on the lab rig: the model's, the model's with ``E P`` removed from every window (an
oracle that corrects only the two undetermined components), the true windows plus ``E P``
alone, and the true windows without their own offset and ramp (every guess zero). The output
MFFE of these says how much of a merge's error is those guesses, and whether the map's
guesses beat guessing nothing.

Blocks: ``merges`` (the 50 Hz cells of ``configs/max_overlap.yaml``, Tables 5.10-5.11:
First, Middle, Last, Average and ADA), ``stride`` (the 250 Hz strided ADA cells of the
``configs/ada_stride.yaml`` side run, Table 5.15), ``at_1khz`` (Table 5.11's Middle cell
at 1 kHz, from ``configs/max_overlap.yaml --full``; about 7 minutes and 6 GB alone),
``strided_1khz`` (the four cells of ``configs/merge_methods.yaml --full``, Table 5.8),
``strided_latent`` (its 1 kHz strided Middle cell along its latent path, refit and fitted
on training alone), ``strided_latent_draws`` (that cell at every L on the 40 redraws of
``joint_draws_strided``), ``solver_strided`` (that cell on a variable-step rig at
Simulink's tolerance),
``integration`` (the noise-free ADA cells of ``configs/integration.yaml``, Table 5.18),
``integration_250hz`` and ``integration_1khz`` (its velocity cell at 250 Hz and 1 kHz),
``raw_acceleration_1khz`` (its raw-acceleration cell at 1 kHz),
``stride_1khz`` (strided ADA at 32 and 64 ms, Table 5.16's cells and ours, at 1 kHz),
``short_stride_1khz`` (linear strided ADA at 2, 4 and 8 ms, 1 kHz, Table 5.15),
``short_stride_1khz_search`` (its 2 and 4 ms cells fitted on training alone, the search's
fit),
``first_1khz`` (the spring-deflection *First* cells at 1 kHz, ours and Table 5.22's),
``first_250hz`` (those cells at 250 Hz, at Table 5.22's window and the shipped draw's),
``nonlinear_stride_1khz`` (nonlinear strided ADA at 4 and 8 ms, 1 kHz, Table 5.15),
``nonlinear_stride_full`` (the cells of ``ada_stride_nonlinear --full`` at 8 to 64 ms),
``nonlinear_stride_4ms_full`` (its 4 ms cell, refit as the runner does),
``middle_spring_1khz`` (the spring-deflection *Middle* cell at 1 kHz, Table 5.21),
``training_length`` (the 50 Hz Middle cell fitted on 26.3 s and on 263 s of training APRBS),
``training_draws`` (that cell refit on 20 other training draws), ``joint_draws`` (the
50 Hz max-overlap cells, ADA among them as a control, and First and Last at Table 5.12's
6 s window, refit on 80 redraws of all three records, beside Table 5.11's validation and
test),
``joint_draws_nonminimum`` (the same for the 50 Hz spring-deflection block merges of
Table 5.21, and First at Table 5.22's 6 s window), ``joint_draws_first_250hz`` (the two 250 Hz
*First* cells of ``first_250hz`` on 80 redraws), ``joint_draws_strided`` (40 redraws of
Table 5.8's strided Middle cell at 1 kHz), ``draws_1khz_merges`` (Table 5.11's First,
Middle, Last and Average at 1 kHz on Table 5.12's window, the ``at_1khz`` cell at the
validation's L, one fit per draw, and at 50 Hz, on the first 8 redraws; about 31 minutes
and 5 GB),
``selection_draws`` and
``selection_draws_nonminimum`` (the whole 50 Hz block-merge cases of Tables 5.11 and 5.21,
search and refit as the runner runs them, on the same 80 redraws: which window validation
chooses, and the chosen cell beside the dissertation's row, with the final model's validation
and with the search's),
``selection_draws_first_250hz`` (the spring-deflection *First* case at 250 Hz, 40
redraws), ``selection_draws_stride_1khz`` (the linear 32 and 64 ms ADA cases of
``configs/ada_stride.yaml --full``, Table 5.15 at 1 kHz on Table 5.14's 25 windows, 8
redraws on two workers; about 73 minutes and 6 GB), ``selection_split_stride_1khz``
(those searches again, each redraw's chosen cell then refit and split),
``selection_draws_ada`` (the 50 Hz
stride-1 ADA cases of Tables 5.11, 5.15, 5.21 and 5.23, 80 redraws),
``reading_draws_1khz`` (the ADA cells of Tables 5.21 and 5.23 at 1 kHz on 8 redraws, each
refit as the final model and fitted on training alone),
``reading_draws_ada_1khz`` (the same for Table 5.11's ADA cell at 1 kHz, 4 redraws),
``solver`` (the 50 Hz block-merge cells on a variable-step rig at Simulink's
tolerance), ``concatenated``
(those cells refit on training and validation joined into one record) and
``training_padding`` (those cells with the training record padded by dead time) and
``validation_padding`` (Table 5.8's strided Middle at 1 kHz and Table 5.11's Middle at
50 Hz refit with the validation record windowed as recorded).

Run: ``python examples/window_offsets.py`` (about 410 minutes on 2 cores), or name a block:
``python examples/window_offsets.py merges``.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import sys
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor

import numpy as np
import torch
from _blocks import percents, print_draws, run_blocks
from road_band import (
    ADA_50HZ,
    CELLS,
    MERGE_CELLS,
    Cell,
    FittedCell,
    config_at_rate,
    fit_cell,
    reconstructor_at,
)

from torchrr import ReconstructionPath
from torchrr.experiments.config import load_config, window_lengths
from torchrr.experiments.runner import run_case
from torchrr.functional import merge, mffe, unfold
from torchrr.nn import PCR, SBTR

MAX_OVERLAP = "configs/max_overlap.yaml"
SETS = ("val", "test")
ALL_SETS = ("train", *SETS)  # the training record split too
DRIVES = ("model", "offset and ramp corrected", "offset and ramp error only", "guessed zero")
# The 50 Hz max-overlap cells (MERGE_CELLS) and the ADA cell of the same run.
MAX_OVERLAP_CELLS = (*(c for c in MERGE_CELLS if c.rate == 50.0), ADA_50HZ)
STRUCTURED_SBTR = SBTR(decomposition="structured", rtol=1e-5)
NONMINIMUM = "configs/nonminimum_phase.yaml"
ADA_STRIDE = "configs/ada_stride.yaml"
MIDDLE_1KHZ = Cell(MAX_OVERLAP, "Middle", None, 6.0, 6000, STRUCTURED_SBTR, 1189)


def offset_ramp_projector(size: int, dtype: torch.dtype, degree: int = 1) -> torch.Tensor:
    """``P`` ``(size, size)``: least-squares projection of a window onto offset and ramp
    (``degree=1``) or onto the offset alone (``degree=0``)."""
    if degree not in (0, 1):
        raise ValueError(f"degree must be 0 (offset) or 1 (offset and ramp), got {degree}")
    t = torch.arange(size, dtype=dtype)
    basis = torch.stack([torch.ones_like(t), t - t.mean()][: degree + 1], dim=1)
    return basis @ torch.linalg.pinv(basis)


def split_scores(
    cell: Cell,
    values: tuple = (),
    edit: Callable[[dict], None] | None = None,
    sets: tuple[str, ...] = SETS,
    degree: int = 1,
    signal_seed_offset: int = 0,
    fitted: FittedCell | None = None,
) -> dict[tuple, list[float]]:
    """Output MFFE ``[z_A'', dz]`` [%] of the drives of the module docstring, per set.

    Args:
        cell: the cell, refit as the runner does.
        values: further grid values (latent variables) of the same fitted path to split.
        edit: a change to the cell's config (see ``road_band.fit_cell``).
        sets: the records to split (``"train"`` too: the training record itself).
        degree: 1 splits off each window's offset and ramp, 0 its offset alone (then
            :data:`DRIVES`' "offset and ramp" reads "offset").
        signal_seed_offset: the records' redraw (see ``road_band.fit_cell``).
        fitted: ``fit_cell(cell)``, already computed, so that a large cell that another
            experiment scores too is fitted once; then ``edit`` and ``signal_seed_offset``
            must be left out.

    Returns:
        ``{(value, set, drive): [sprung_acc, spring_defl]}`` with ``drive`` one of
        :data:`DRIVES`, for ``cell.value`` and each of ``values``.

    Raises:
        ValueError: for ``fitted`` with ``edit`` or ``signal_seed_offset``, or a ``fitted``
            of another window or stride than ``cell``'s.
    """
    if fitted is None:
        fitted = fit_cell(cell, edit, signal_seed_offset)
    elif edit is not None or signal_seed_offset:
        raise ValueError("fitted is fit_cell(cell) itself: give edit and the redraw to it")
    elif (fitted.path.window_size, fitted.path.stride) != (cell.size, cell.stride):
        raise ValueError(
            f"fitted has {fitted.path.window_size} samples at stride {fitted.path.stride}, "
            f"the cell {cell.size} at stride {cell.stride}"
        )
    spec = fitted.model.spec
    if fitted.model.drive_channels != 1:
        raise ValueError("the split is written for the single-drive quarter car")
    P = offset_ramp_projector(spec.size, torch.float64, degree)
    out = {}
    for value in (cell.value, *values):
        model = reconstructor_at(fitted.path, value)
        for name in sets:
            data = fitted.sets[name]
            W = model.predict_windows(data["z"])
            U = unfold(data["u"], spec.size, spec.stride)
            error_part = (W - U) @ P  # P is symmetric: each window's error projected
            drives = (W, W - error_part, U + error_part, U - U @ P)
            for label, windows in zip(DRIVES, drives):
                u_hat = merge(windows, spec, channels=1, length=data["u"].shape[-1])
                z_hat = fitted.systems.lab(u_hat)
                out[value, name, label] = mffe(data["z"], z_hat, mask=data["mask"])[0].tolist()
            del W, U, error_part, drives
        part = "offset and ramp" if degree else "offset only"
        fit = "train+val" if cell.refit else "train"
        print(
            f"{fitted.name} ({spec.merge}, {spec.size} samples, stride {spec.stride}, {value}; "
            f"{part}; {fit} fit):"
        )
        for name in sets:
            scores = [out[value, name, d] for d in DRIVES]
            text = " | ".join(f"{d} {percents(vs)}" for d, vs in zip(DRIVES, scores))
            print(f"  {name} {' / '.join(fitted.systems.sensors)} [%]: {text}", flush=True)
    return out


def merges(cells: tuple[Cell, ...] = MAX_OVERLAP_CELLS) -> dict[str, dict]:
    """The 50 Hz max-overlap cells (:data:`MAX_OVERLAP_CELLS`)."""
    return {c.case: split_scores(c) for c in cells}


def stride() -> dict[str, dict]:
    """The 250 Hz strided ADA cells of ``examples/road_band.py`` (:data:`CELLS`)."""
    return {c.case: split_scores(c) for c in CELLS}


def at_1khz() -> dict:
    """Table 5.11's Middle cell at its own rate: 1 kHz, T_w = 6 s, SBTR by the structured
    route (the full section's rtol = 1e-5), L = 1189 (the dissertation's) and 4365 (the
    validation's choice of ``configs/max_overlap.yaml --full`` on this window)."""
    return split_scores(MIDDLE_1KHZ, values=(4365,))


def strided_latent() -> dict[bool, dict]:
    """Table 5.8's strided Middle cell at 1 kHz (:data:`STRIDED_MIDDLE_1KHZ`) split along its
    latent path, refit on training + validation as the runner does (``True``; L_max 977)
    and fitted on training alone as the search scored it (``False``; L_max 512): what the
    latent truncation adds to the guessed offsets and ramps."""
    latent = {True: (50, 100, 200, 400, 600, 800, 977), False: (200, 400, 450, 512)}
    return {
        refit: split_scores(STRIDED_MIDDLE_1KHZ._replace(refit=refit), values=values)
        for refit, values in latent.items()
    }


def strided_latent_draws(
    draws: int = 40, latent: tuple[int, ...] = (100, 200, 302, 400, 500, 600, 700, 800, 977)
) -> torch.Tensor:
    """Table 5.8's strided Middle cell at 1 kHz on the redraws of ``joint_draws_strided``,
    scored on the road at every latent count of ``latent`` (clamped to each refit's own):
    whether any draw at any L, an oracle choice of L on the road itself, gives Table 5.8's
    road errors.

    Returns:
        ``(draws, len(latent), C)``: test output MFFE [%].
    """
    table, numbers = DISSERTATION["configs/merge_methods.yaml", "Middle"]
    road = torch.tensor(numbers[2:], dtype=torch.float64)
    found = []
    for k in range(draws):
        fitted = fit_cell(STRIDED_MIDDLE_1KHZ, functools.partial(_redraw, seed=_draw_seed(k)))
        found.append([_scores(fitted, reconstructor_at(fitted.path, v)) for v in latent])
        del fitted
    found = torch.tensor(found, dtype=torch.float64)
    worst = (found / road).amax(-1)  # (draws, L): the larger of the two outputs' ratios
    best = worst.argmin(1)
    k = int(worst.amin(1).argmin())
    print(
        f"{table}'s strided Middle at 1 kHz, {draws} draws, test at L = {latent}: the least "
        f"road error over L and draws {percents(found.amin((0, 1)))} % against "
        f"{percents(road)}; the best draw and L (seeds {_draw_seed(k)} on, L = "
        f"{latent[int(best[k])]}): {percents(found[k, best[k]])} % "
        f"({float(worst[k, best[k]]):.2f} times {table} at most)"
    )
    median = found.median(0).values
    print(
        "  median over the draws per L: "
        + "; ".join(f"{v} {percents(m)}" for v, m in zip(latent, median))
    )
    if STRIDED_MIDDLE_1KHZ.value in latent:
        chosen = median[latent.index(STRIDED_MIDDLE_1KHZ.value)]
        print(f"  at the chosen L = {STRIDED_MIDDLE_1KHZ.value}, median {percents(chosen)}")
    return found


def strided_1khz() -> dict[str, dict]:
    """The strided cells of ``configs/merge_methods.yaml --full`` (Table 5.8 at 1 kHz)."""
    return {c.case: split_scores(c) for c in MERGE_CELLS if c.rate is None}


# The 50 Hz noise-free ADA cells of configs/integration.yaml (Table 5.18) on the quarter
# car's integrated velocities and raw accelerations (neither sees a drive offset), and the
# raw-acceleration cell by PCR with all s_w + 2 latent variables (SBTR keeps s_w).
INTEGRATION_CELLS = tuple(
    Cell("configs/integration.yaml", case, 50.0, 6.0, size, SBTR(), size)
    for case, size in (("Velocity: ADA", 241), ("Raw Acceleration: ADA", 300))
) + (Cell("configs/integration.yaml", "Raw Acceleration: ADA", 50.0, 6.0, 300, PCR(), 302),)


# The noise-free ADA velocity cells of the 250 Hz and 1 kHz side runs of
# configs/integration.yaml --full (T_w = 5.75 s; at 1 kHz validation chose L = 4358, which
# the refit clamps to its 4323).
INTEGRATION_250HZ_CELL = Cell(
    "configs/integration.yaml", "Velocity: ADA", 250.0, 6.0, 1439, STRUCTURED_SBTR, 1434
)
INTEGRATION_1KHZ_CELL = Cell(
    "configs/integration.yaml", "Velocity: ADA", None, 6.0, 5754, STRUCTURED_SBTR, 4323
)
# The raw-acceleration cell of the same 1 kHz side run (T_w = 6 s, L = s_w = 6000).
RAW_ACCELERATION_1KHZ_CELL = Cell(
    "configs/integration.yaml", "Raw Acceleration: ADA", None, 6.0, 6000, STRUCTURED_SBTR, 6000
)


def integration() -> dict[tuple[str, str, int], dict]:
    """The noise-free ADA cells of Table 5.18 (:data:`INTEGRATION_CELLS`), on all three
    records, split by offset and ramp and by offset alone."""
    return {
        (c.case, type(c.regressor).__name__, degree): split_scores(c, sets=ALL_SETS, degree=degree)
        for c in INTEGRATION_CELLS
        for degree in (1, 0)
    }


def integration_250hz() -> dict:
    """:data:`INTEGRATION_250HZ_CELL` on all three records, split by its offset alone."""
    return split_scores(INTEGRATION_250HZ_CELL, sets=ALL_SETS, degree=0)


def raw_acceleration_1khz() -> dict:
    """:data:`RAW_ACCELERATION_1KHZ_CELL` on all three records, split by offset and ramp
    (about 10 minutes and 14 GB)."""
    return split_scores(RAW_ACCELERATION_1KHZ_CELL, sets=ALL_SETS)


def integration_1khz() -> dict:
    """:data:`INTEGRATION_1KHZ_CELL` on all three records, split by its offset alone (about
    10 minutes and 13 GB)."""
    return split_scores(INTEGRATION_1KHZ_CELL, sets=ALL_SETS, degree=0)


# Table 5.16's linear cells at strides of 32 and 64 ms beside the ones the 1 kHz side run of
# configs/ada_stride.yaml chose on its 25-window grid (examples/dissertation_cells.py stride).
STRIDE_1KHZ_CELLS = tuple(
    Cell(
        "configs/ada_stride.yaml", f"linear s={step}", None, 6.0, size, SBTR(), latent, stride=step
    )
    for step, size, latent in ((32, 5754, 527), (32, 4525, 487), (64, 3296, 267), (64, 2067, 330))
)
# The linear strided ADA cells at 2, 4 and 8 ms that the 1 kHz side run of
# configs/ada_stride.yaml --full chose on the grid's top three windows (all 5.51 s).
SHORT_STRIDE_1KHZ_CELLS = tuple(
    Cell(
        "configs/ada_stride.yaml",
        f"linear s={step}",
        None,
        6.0,
        5508,
        STRUCTURED_SBTR,
        latent,
        stride=step,
    )
    for step, latent in ((2, 1636), (4, 1313), (8, 1067))
)
# The spring-deflection First cells at 1 kHz: the one configs/nonminimum_phase.yaml --full
# chose (3.54 s, L = 1071, which the refit clamps to 1063) and Table 5.22's (6 s, L = 5580,
# fitted by the SVD).
FIRST_1KHZ_CELLS = tuple(
    Cell(NONMINIMUM, "Spring disp.: First", None, 6.0, size, reg, latent)
    for size, reg, latent in ((3542, STRUCTURED_SBTR, 1063), (6000, SBTR(), 5580))
)


# Nonlinear strided ADA at 1 kHz (Table 5.15's nonlinear half): 4 ms, the SVD side run's
# cell on the default signals at 1 kHz; 8 ms, the --full section's signals on T_w = 4.67 s.
NONLINEAR_STRIDE_1KHZ_CELLS = tuple(
    Cell("configs/ada_stride_nonlinear.yaml", case, rate, longest, 4670, SBTR(), value, stride=step)
    for case, rate, longest, value, step in (
        ("nonlinear s=4 ms", 1000.0, 5.51, 3590, 4),
        ("nonlinear s=8 ms", None, 4.67, 1594, 8),
    )
)
# The spring-deflection Middle cell of configs/nonminimum_phase.yaml --full (Table 5.21).
MIDDLE_SPRING_1KHZ = Cell(
    NONMINIMUM, "Spring disp.: Middle", None, 6.0, 6000, STRUCTURED_SBTR, 1715
)


def nonlinear_stride_1khz() -> dict[str, dict]:
    """:data:`NONLINEAR_STRIDE_1KHZ_CELLS` on all three records (about 20 minutes)."""
    return {c.case: split_scores(c, sets=ALL_SETS) for c in NONLINEAR_STRIDE_1KHZ_CELLS}


# The cells that configs/ada_stride_nonlinear.yaml --full chose at strides of 8 to 64 ms.
NONLINEAR_STRIDE_FULL_CELLS = tuple(
    Cell("configs/ada_stride_nonlinear.yaml", case, None, longest, size, SBTR(), value, stride=step)
    for case, longest, size, value, step in (
        ("nonlinear s=8 ms", 6.0, 5017, 1637, 8),
        ("nonlinear s=16 ms", 6.0, 3788, 1155, 16),
        ("nonlinear s=32 ms", 6.0, 2067, 447, 32),
        ("nonlinear s=64 ms", 6.0, 1575, 305, 64),
    )
)


# The cell that ada_stride_nonlinear --full chose at 4 ms (the whole grid, SVD).
NONLINEAR_STRIDE_4MS_FULL_CELL = Cell(
    "configs/ada_stride_nonlinear.yaml", "nonlinear s=4 ms", None, 6.0, 5017, SBTR(), 3088, stride=4
)


# The cell that ada_stride_nonlinear --full's 2 ms case chose on the grid's windows of 5.02,
# 5.26 and 5.51 s (a side run; the dead time follows its longest window, 5.51 s).
NONLINEAR_STRIDE_2MS_SIDE_CELL = Cell(
    "configs/ada_stride_nonlinear.yaml",
    "nonlinear s=2 ms",
    None,
    window_lengths({"start": 0.1, "stop": 6.0, "num": 25})[22],
    5017,
    SBTR(),
    2702,
    stride=2,
)


def nonlinear_stride_4ms_full() -> dict:
    """:data:`NONLINEAR_STRIDE_4MS_FULL_CELL` on all three records, refit as the runner does
    (about 9 minutes and 7 GB)."""
    return split_scores(NONLINEAR_STRIDE_4MS_FULL_CELL, sets=ALL_SETS)


def nonlinear_stride_full() -> dict[tuple[str, bool], dict]:
    """:data:`NONLINEAR_STRIDE_FULL_CELLS` on all three records, refit as the runner does and
    fitted on the training record alone, the search's fit (about 9 minutes)."""
    return {
        (c.case, refit): split_scores(c._replace(refit=refit), sets=ALL_SETS)
        for c in NONLINEAR_STRIDE_FULL_CELLS
        for refit in (True, False)
    }


def middle_spring_1khz() -> dict:
    """:data:`MIDDLE_SPRING_1KHZ` (about 5 minutes and 6 GB)."""
    return split_scores(MIDDLE_SPRING_1KHZ)


def stride_1khz() -> dict[tuple[int, int], dict]:
    """The strided ADA cells of :data:`STRIDE_1KHZ_CELLS` (about 6 minutes)."""
    return {(c.stride, c.size): split_scores(c) for c in STRIDE_1KHZ_CELLS}


def short_stride_1khz() -> dict[int, dict]:
    """:data:`SHORT_STRIDE_1KHZ_CELLS` on all three records (about 15 minutes and 7 GB)."""
    return {c.stride: split_scores(c, sets=ALL_SETS) for c in SHORT_STRIDE_1KHZ_CELLS}


def short_stride_1khz_search() -> dict[int, dict]:
    """The 2 and 4 ms cells of :data:`SHORT_STRIDE_1KHZ_CELLS` fitted on the training record
    alone, the search's fit, on all three records (about 8 minutes)."""
    return {
        c.stride: split_scores(c._replace(refit=False), sets=ALL_SETS)
        for c in SHORT_STRIDE_1KHZ_CELLS
        if c.stride in (2, 4)
    }


def first_1khz() -> dict[int, dict]:
    """:data:`FIRST_1KHZ_CELLS` (about 20 minutes and 12 GB, most of it the SVD of Table
    5.22's 6000-column window)."""
    return {c.size: split_scores(c) for c in FIRST_1KHZ_CELLS}


def first_250hz() -> dict[int, dict]:
    """:data:`FIRST_SPRING_250HZ_CELLS` split (about 20 seconds)."""
    return {c.size: split_scores(c) for c in FIRST_SPRING_250HZ_CELLS}


def training_length(durations=(26.3, 263.0), seeds=(0, 5)) -> dict[tuple, dict]:
    """The 50 Hz Middle cell (L = s_w) fitted on training APRBS of each duration and seed
    alone: how the guesses improve with more training levels."""
    middle = next(c for c in MAX_OVERLAP_CELLS if c.case == "Middle")
    middle = middle._replace(refit=False)
    found = {}
    for duration in durations:
        for seed in seeds:

            def edit(spec, duration=duration, seed=seed):
                spec["signals"]["train"].update(duration=duration, seed=seed)

            print(f"training APRBS {duration:g} s, seed {seed}:")
            found[duration, seed] = split_scores(middle, edit=edit)
    return found


def training_draws(seeds=range(100, 120)) -> torch.Tensor:
    """The 50 Hz Middle cell refit on training APRBS of 20 other seeds (validation and road
    fixed): the spread of its test output MFFE from the training draw alone.

    Returns:
        ``(len(seeds), 2)``: test ``[z_A'', dz]`` [%] per seed.
    """
    middle = next(c for c in MAX_OVERLAP_CELLS if c.case == "Middle")
    scores = []
    for seed in seeds:
        fitted = fit_cell(
            middle, lambda spec, seed=seed: spec["signals"]["train"].update(seed=seed)
        )
        scores.append(torch.tensor(_scores(fitted, fitted.model), dtype=torch.float64))
    found = torch.stack(scores)
    for label, row in zip(("mean", "std", "min", "max"), _summary(found)):
        print(
            f"  {label} over {len(found)} training draws, test z_A'' / dz [%]: "
            f"{row[0]:.2f} / {row[1]:.2f}"
        )
    return found


# The dissertation's validation then test output MFFE [%] of block merges: Tables 5.11 and
# 5.8 ([z_A'', dz]) and Table 5.21 (spring deflection alone).
DISSERTATION = {
    (MAX_OVERLAP, "First"): ("Table 5.11", (8.20, 7.03, 14.39, 12.43)),
    (MAX_OVERLAP, "Middle"): ("Table 5.11", (2.71, 1.97, 4.94, 3.75)),
    (MAX_OVERLAP, "Last"): ("Table 5.11", (9.82, 8.92, 17.05, 13.20)),
    (MAX_OVERLAP, "Average"): ("Table 5.11", (2.68, 2.15, 4.91, 3.75)),
    (MAX_OVERLAP, "Sigmoidal"): ("Table 5.11", (2.71, 1.97, 4.91, 3.75)),
    (MAX_OVERLAP, "ADA"): ("Table 5.11", (0.11, 0.46, 0.46, 1.41)),
    ("configs/merge_methods.yaml", "Middle"): ("Table 5.8", (12.97, 6.05, 10.43, 4.92)),
    (NONMINIMUM, "Spring disp.: First"): ("Table 5.21", (7.03, 11.20)),
    (NONMINIMUM, "Spring disp.: Middle"): ("Table 5.21", (1.96, 3.93)),
    (NONMINIMUM, "Spring disp.: Last"): ("Table 5.21", (8.53, 17.16)),
    (NONMINIMUM, "Spring disp.: ADA"): ("Table 5.21", (0.46, 2.05)),
    (NONMINIMUM, "Sprung disp.: ADA"): ("Table 5.23", (0.84, 0.95)),
    (ADA_STRIDE, "linear s=1"): ("Table 5.15", (0.11, 0.46, 0.86, 2.09)),
    (ADA_STRIDE, "linear s=32"): ("Table 5.15", (2.13, 0.84, 1.96, 1.42)),
    (ADA_STRIDE, "linear s=64"): ("Table 5.15", (4.90, 2.00, 7.27, 2.55)),
}
# The 50 Hz spring-deflection block merges of configs/nonminimum_phase.yaml as chosen, and
# First at Table 5.22's window (T_w = 6 s) with every latent variable.
NONMINIMUM_DRAW_CELLS = tuple(
    Cell(NONMINIMUM, f"Spring disp.: {merge}", 50.0, 6.0, size, SBTR(), size)
    for merge, size in (("First", 182), ("Middle", 300), ("Last", 182), ("First", 300))
)

# The ADA cells of Tables 5.21 and 5.23 at 1 kHz (nonminimum_phase --full, which changes only
# the rate and the grid of the default config): the windows and latent counts it chose.
ADA_NONMINIMUM_1KHZ_CELLS = (
    Cell(NONMINIMUM, "Spring disp.: ADA", 1000.0, 6.0, 5508, STRUCTURED_SBTR, 1592),
    Cell(NONMINIMUM, "Sprung disp.: ADA", 1000.0, 6.0, 6000, STRUCTURED_SBTR, 605),
)

# Table 5.11's ADA cell at 1 kHz (max_overlap --full: T_w = 5.51 s, L = 1656).
ADA_1KHZ = Cell(MAX_OVERLAP, "ADA", 1000.0, 6.0, 5508, STRUCTURED_SBTR, 1656)

# First on the spring deflection at 250 Hz, at Table 5.22's window (T_w = 6 s) and at the
# 3.64 s that the shipped draw chooses, every latent variable: at this rate, as at 1 kHz
# and unlike 50 Hz, nearly its whole error is the guessed offsets and ramps.
FIRST_SPRING_250HZ_CELLS = tuple(
    Cell(NONMINIMUM, "Spring disp.: First", 250.0, 6.0, size, SBTR(), size) for size in (1500, 910)
)

# Table 5.8's Middle cell of configs/merge_methods.yaml --full (1 kHz, T_w 4.28 s, stride
# 43), as a cell at a rate so that its records can be redrawn.
STRIDED_MIDDLE_1KHZ = Cell(
    "configs/merge_methods.yaml", "Middle", 1000.0, 6.0, 4279, SBTR(), 302, stride=43
)
# Table 5.11's Middle cell at 1 kHz (max_overlap --full, whose only change to the default
# config is the rate and the grid) as a cell at a rate, so that its records can be redrawn;
# L = 4365, the validation's choice on this window.
MIDDLE_1KHZ_AT_RATE = MIDDLE_1KHZ._replace(rate=1000.0, value=4365)
# First and Last at Table 5.12's window (T_w = 6 s) with every latent variable: at 50 Hz
# these give the 1 kHz cells of that window ("Maximum overlap", item 3) to within a tenth.
WINDOW_6S_CELLS = tuple(
    Cell(MAX_OVERLAP, case, 50.0, 6.0, 300, SBTR(), 300) for case in ("First", "Last")
)


def joint_draws(
    cells: tuple[Cell, ...] = MAX_OVERLAP_CELLS + WINDOW_6S_CELLS,
    draws: int = 80,
    near: float = 1.25,
) -> dict[str, torch.Tensor]:
    """Block-merge cells refit as the runner does on ``draws`` redraws of all three records
    (training and validation APRBS and the road, seeds ``200 + 3 k`` on), beside the
    dissertation's table: whether the road adds more to the error than the validation
    record shows, and what test error our draws give where their validation is at the
    dissertation's.

    Args:
        cells: cells at a rate, of a merge in :data:`DISSERTATION`; by default the max-overlap
            study's own (ADA among them, as a control) and First and Last at Table 5.12's
            window (:data:`WINDOW_6S_CELLS`).
        draws: redraws per cell.
        near: the draws whose validation is within ``near`` times the dissertation's on
            every output are summarised apart.

    Returns:
        ``{"<case> (<size> samples)": (draws, 2 C)}``: validation then test output MFFE
        [%] of the ``C`` sensors, per draw.
    """
    if draws < 2:
        raise ValueError(f"draws must be at least 2 (a fit of test on validation), got {draws}")
    found, ratios = {}, {}  # ratios: {window samples: {case: draws' ratios to the table}}
    for cell in cells:
        table, numbers = DISSERTATION[cell.config, cell.case]
        reference = torch.tensor(numbers, dtype=torch.float64)
        rows = []
        for k in range(draws):
            fitted = fit_cell(cell, functools.partial(_redraw, seed=_draw_seed(k)))
            rows.append(_scores(fitted, fitted.model, "val") + _scores(fitted, fitted.model))
        label = f"{cell.case} ({cell.size} samples)"
        found[label] = torch.tensor(rows, dtype=torch.float64)
        sensors = " / ".join(fitted.systems.sensors)
        print_draws(label, sensors, found[label], table, reference, near)
        ratios.setdefault(cell.size, {})[cell.case] = found[label] / reference
    # One draw serves every merge of a table: can one of ours give all its rows at once?
    for size, by_case in ratios.items():
        if len(by_case) > 1:
            rows = {case: found[f"{case} ({size} samples)"] for case in by_case}
            _print_one_draw_for_all(f"{size}-sample cell", rows, by_case)
    return found


# The latent counts validation chose for Table 5.11's block merges on Table 5.12's window
# at 1 kHz (max_overlap --full on that window alone; Sigmoidal gives Average's numbers).
LATENT_6S_1KHZ = {"First": 1008, "Middle": 4365, "Last": 4365, "Average": 4365}


def draws_1khz_merges(draws: int = 8) -> dict[str, torch.Tensor]:
    """Table 5.11's First, Middle, Last and Average on Table 5.12's window (T_w = 6 s) at
    1 kHz (:data:`LATENT_6S_1KHZ`, :data:`MIDDLE_1KHZ_AT_RATE`'s fit) and at 50 Hz, side
    by side per draw (:func:`joint_draws`' first 8 redraws): whether the 50 Hz redraws of
    every block merge stand for its 1 kHz row. At 1 kHz the four merges share one fit per
    draw (``ReconstructionPath.fit_like``); about 31 minutes and 5 GB.

    Returns:
        ``{"<case> (<size> samples)": (draws, 2 C)}`` at 50 Hz, as :func:`joint_draws`, and
        ``{"<case> at 1000 Hz (<size> samples)": ...}``.
    """
    if draws < 2:
        raise ValueError(f"draws must be at least 2 (a fit of test on validation), got {draws}")
    at_50hz = {c.case: c for c in (*MAX_OVERLAP_CELLS, *WINDOW_6S_CELLS) if c.size == 300}
    found = joint_draws(tuple(at_50hz[case] for case in LATENT_6S_1KHZ), draws=draws)
    runs = config_at_rate(MAX_OVERLAP, MIDDLE_1KHZ_AT_RATE.rate)["runs"]
    rows = {case: [] for case in LATENT_6S_1KHZ}
    for k in range(draws):
        fitted = fit_cell(MIDDLE_1KHZ_AT_RATE, functools.partial(_redraw, seed=_draw_seed(k)))
        spec = fitted.model.spec
        for case, latent in LATENT_6S_1KHZ.items():
            path = ReconstructionPath(
                spec.size,
                copy.deepcopy(fitted.path.regressor),
                stride=spec.stride,
                merge=runs[case]["grid"]["merges"][0],
            ).fit_like(fitted.path)
            model = reconstructor_at(path, latent)
            rows[case].append(_scores(fitted, model, "val") + _scores(fitted, model))
            del path, model
        print(f"  1 kHz, seeds {_draw_seed(k)} on: done", flush=True)
        sensors = " / ".join(fitted.systems.sensors)
        del fitted
    high, ratios = {}, {}
    for case, scores in rows.items():
        table, numbers = DISSERTATION[MAX_OVERLAP, case]
        reference = torch.tensor(numbers, dtype=torch.float64)
        label = f"{case} at {MIDDLE_1KHZ_AT_RATE.rate:g} Hz ({MIDDLE_1KHZ_AT_RATE.size} samples)"
        found[label] = high[case] = torch.tensor(scores, dtype=torch.float64)
        print_draws(label, sensors, high[case], table, reference, near=1.25)
        _print_rates(case, found[f"{case} ({at_50hz[case].size} samples)"], high[case])
        ratios[case] = high[case] / reference
    _print_one_draw_for_all(f"{MIDDLE_1KHZ_AT_RATE.size}-sample cell", high, ratios)
    return found


def reading_draws(
    cells: tuple[Cell, ...] = ADA_NONMINIMUM_1KHZ_CELLS, draws: int = 8
) -> dict[str, dict[str, torch.Tensor]]:
    """Fixed cells on ``draws`` redraws of all three records (seeds ``200 + 3 k`` on), each
    fitted twice: refit on training + validation as the runner's final model is, and on
    training alone as the search scored the cell. Where the dissertation's validation and
    its road-to-validation gap lie among the draws under each reading (note (g) of
    docs/results.md), at the cells' own rate.

    Returns:
        ``{case: {"final": (draws, 2 C), "search": (draws, 2 C)}}``: validation then test
        output MFFE [%]; the test is the final model's in both.
    """
    if draws < 2:
        raise ValueError(f"draws must be at least 2 (a fit of test on validation), got {draws}")
    found = {}
    for cell in cells:
        table, numbers = DISSERTATION[cell.config, cell.case]
        reference = torch.tensor(numbers, dtype=torch.float64)
        final_rows, search_rows = [], []
        for k in range(draws):
            edit = functools.partial(_redraw, seed=_draw_seed(k))
            final = fit_cell(cell, edit)
            test = _scores(final, final.model)
            final_rows.append(_scores(final, final.model, "val") + test)
            del final
            search = fit_cell(cell._replace(refit=False), edit)
            search_rows.append(_scores(search, search.model, "val") + test)
            sensors = " / ".join(search.systems.sensors)
            del search
            print(f"  {cell.case}, seeds {_draw_seed(k)} on: done", flush=True)
        rows = {
            "final": torch.tensor(final_rows, dtype=torch.float64),
            "search": torch.tensor(search_rows, dtype=torch.float64),
        }
        label = f"{cell.case} at {cell.rate:g} Hz ({cell.size} samples)"
        print_draws(label, sensors, rows["final"], table, reference, near=1.25)
        print_draws(
            f"{label}, val fitted on training alone",
            sensors,
            rows["search"],
            table,
            reference,
            near=1.25,
        )
        found[cell.case] = rows
    return found


def _print_rates(case: str, low: torch.Tensor, high: torch.Tensor) -> None:
    """One case's redraws at 50 Hz (``low``) and 1 kHz (``high``), ``(draws, 2 C)``, side
    by side per draw, with the median ratio and the correlation of the logs."""
    print(f"{case} per draw, val then test z_A'' / dz [%]: 50 Hz | 1 kHz")
    for k in range(len(low)):
        print(f"  seeds {_draw_seed(k)} on: {percents(low[k])} | {percents(high[k])}")
    r = [float(np.corrcoef(low[:, i].log(), high[:, i].log())[0, 1]) for i in range(low.shape[1])]
    ratio = (high / low).median(0).values
    print(f"  1 kHz / 50 Hz, median of the draws: {percents(ratio)}; r of the logs {percents(r)}")


def _print_one_draw_for_all(
    what: str, scores: dict[str, torch.Tensor], ratios: dict[str, torch.Tensor]
) -> None:
    """How many draws (seeds ``200 + 3 k``) give every case within 1.5 times the
    dissertation at once, and the best such draw's rows."""
    every = torch.cat(list(ratios.values()), dim=1).amax(1)
    best = int(every.argmin())
    print(
        f"draws on which every {what} ({', '.join(ratios)}) is within 1.5 times the "
        f"dissertation on validation and road: {int(every.le(1.5).sum())} of {len(every)}; "
        f"the best, seeds {_draw_seed(best)} on, at most {float(every[best]):.2f} times:"
    )
    for case, found in scores.items():
        half = found.shape[1] // 2
        print(f"  {case}: val {percents(found[best, :half])}, test {percents(found[best, half:])}")


BLOCK_MERGES = ("First", "Middle", "Last", "Average", "Sigmoidal")


def selection_draws(
    config: str = MAX_OVERLAP,
    cases: tuple[str, ...] = BLOCK_MERGES,
    draws: int = 80,
    rate: float | None = None,
    full: bool = False,
    workers: int | None = None,
) -> dict[str, dict[str, torch.Tensor]]:
    """Whole cases of a study at its config's rate (or ``rate``), search and refit as the
    runner does (:func:`~torchrr.experiments.runner.run_case`), on ``draws`` redraws of all
    three records (seeds ``200 + 3 k`` on, those of :func:`joint_draws`): which window the
    validation chooses from draw to draw, and the chosen cell's validation and road errors
    beside the dissertation's, whatever window was chosen.

    Args:
        config: a study whose cases are in :data:`DISSERTATION`.
        cases: its cases.
        draws: redraws per case.
        rate: the rig's rate [Hz] instead of the config's (a side run's set-up).
        full: the config's ``full:`` section (the dissertation's rate and grid) instead of
            its default; not with ``rate``.
        workers: processes that score each search's window configurations, as the
            runner's ``--workers`` does (the results are the serial run's); ``None``: here.

    Each draw is summarised twice: with the validation MFFE of the final model, refit on
    training + validation (the runner's ``mffe``, as the tables of docs/results.md list it),
    and with the validation MFFE the search scored the chosen cell at, its model fitted on
    training alone (the cost that chose it, section 4.4.2). The dissertation does not say
    which of the two its tables list.

    Returns:
        ``{case: {"window": (draws,) chosen T_w [s], "cell": (draws, 2) its window samples
        and latent variables, "scores": (draws, 2 C) validation then test output MFFE
        [%], "search": (draws, 2 C) the same with the search's validation}}``; the shipped
        draw's case (seed offset 0) is printed beside.
    """
    if draws < 2:
        raise ValueError(f"draws must be at least 2 (a fit of test on validation), got {draws}")
    if full and rate is not None:
        raise ValueError("full takes the full section's rate; give full or rate, not both")
    runs = (load_config(config, full=True) if full else config_at_rate(config, rate))["runs"]
    with contextlib.nullcontext() if workers is None else ProcessPoolExecutor(workers) as pool:
        return _selection_draws(config, runs, cases, draws, pool)


def _selection_draws(
    config: str, runs: dict, cases: tuple[str, ...], draws: int, pool: Executor | None
) -> dict[str, dict[str, torch.Tensor]]:
    found, ratios, search_ratios = {}, {}, {}
    for case in cases:
        table, numbers = DISSERTATION[config, case]
        reference = torch.tensor(numbers, dtype=torch.float64)
        windows, rows, searched, cells = [], [], [], []
        shipped, *redrawn = (
            run_case(runs[case], signal_seed_offset=offset, executor=pool)
            for offset in (0, *map(_draw_seed, range(draws)))
        )
        for out in redrawn:
            windows.append(out["best"]["window_length_s"])
            cells.append([out["best"]["window_size"], out["best"]["value"]])
            rows.append([v for name in SETS for v in _mffe(out, name)])
            searched.append(_search_val(out) + _mffe(out, "test"))
        window = torch.tensor(windows, dtype=torch.float64)
        scores = torch.tensor(rows, dtype=torch.float64)
        search = torch.tensor(searched, dtype=torch.float64)
        found[case] = {
            "window": window,
            "cell": torch.tensor(cells),
            "scores": scores,
            "search": search,
        }
        ratios[case] = scores / reference
        search_ratios[case] = search / reference
        counts = ", ".join(
            f"{float(t):.2f} s x{int(n)}" for t, n in zip(*window.unique(return_counts=True))
        )
        half = scores.shape[1] // 2
        print(
            f"{case}, chosen T_w over {draws} draws: {counts}; the shipped draw chooses "
            f"{shipped['best']['window_length_s']:.2f} s (val {percents(_mffe(shipped, 'val'))}, "
            f"in the search {percents(_search_val(shipped))}, test "
            f"{percents(_mffe(shipped, 'test'))})"
        )
        longest = max(window_lengths(runs[case]["grid"]["window_lengths"]))
        for label, same in (("=", window >= longest - 1e-9), ("<", window < longest - 1e-9)):
            if same.any():
                print(
                    f"  draws choosing T_w {label} {longest:.2f} s: {int(same.sum())}, median val "
                    f"{percents(scores[same, :half].median(0).values)}, test "
                    f"{percents(scores[same, half:].median(0).values)}"
                )
        # Each draw's cell, so that a later split (e.g. ``split_scores``) can refit it.
        for k, (t_w, (size, value), row, searched_row) in enumerate(
            zip(windows, cells, rows, searched)
        ):
            print(
                f"  seeds {_draw_seed(k)} on: T_w {t_w:.2f} s ({size} samples), "
                f"latent {value:g}; val {percents(row[:half])} (in the search "
                f"{percents(searched_row[:half])}), test {percents(row[half:])}"
            )
        sensors = " / ".join(shipped["sensors"])
        print_draws(case, sensors, scores, table, reference, 1.25)
        print_draws(f"{case}, val as searched", sensors, search, table, reference, 1.25)
    if len(cases) > 1:
        for label, key, against in (
            ("chosen cell", "scores", ratios),
            ("chosen cell, val as searched", "search", search_ratios),
        ):
            _print_one_draw_for_all(label, {case: found[case][key] for case in cases}, against)
    return found


def selection_split_stride_1khz(
    cases: tuple[str, ...] = ("linear s=32", "linear s=64"), draws: int = 8
) -> dict[str, dict[str, torch.Tensor]]:
    """The linear strided ADA cases of ``ada_stride --full`` searched on ``draws`` redraws
    (``selection_draws_stride_1khz``), then each draw's chosen cell refit as the runner does
    and split (:func:`split_scores`): how much of every redraw's road error, not only the
    shipped draw's, is each window's guessed offset and ramp. About 75 minutes and 11 GB.

    Returns:
        ``{case: {"model": (draws, 2 C), "corrected": (draws, 2 C)}}``: validation then test
        output MFFE [%] of the model's drive and of the drive with only the guesses
        corrected, per draw.
    """
    found = {}
    for case in cases:
        chosen = selection_draws(ADA_STRIDE, (case,), draws=draws, full=True, workers=2)[case]
        stride = int(case.split("=")[1])
        model, corrected = [], []
        for k, row in enumerate(chosen["cell"]):
            size, value = (int(v) for v in row)
            cell = Cell(ADA_STRIDE, case, None, 6.0, size, STRUCTURED_SBTR, value, stride=stride)
            split = split_scores(cell, signal_seed_offset=_draw_seed(k))
            model.append([v for name in SETS for v in split[value, name, DRIVES[0]]])
            corrected.append([v for name in SETS for v in split[value, name, DRIVES[1]]])
        found[case] = {
            "model": torch.tensor(model, dtype=torch.float64),
            "corrected": torch.tensor(corrected, dtype=torch.float64),
        }
        _print_split_draws(case, chosen["scores"], **found[case])
    return found


def _print_split_draws(
    case: str, final: torch.Tensor, model: torch.Tensor, corrected: torch.Tensor
) -> None:
    """The redraws' split beside the dissertation's row: how far the split's refit is from
    the runner's final model (``final``, the same rows), and the corrected drive's road
    error at the draws' median and at the dissertation's validation level."""
    table, numbers = DISSERTATION[ADA_STRIDE, case]
    reference = torch.tensor(numbers, dtype=torch.float64)
    c = reference.numel() // 2
    print(
        f"{case}, {len(model)} redraws split: refit against the runner's final model, largest "
        f"difference {float((model - final).abs().max()):.2g} points"
    )
    for label, rows in (("model", model), ("offset and ramp corrected", corrected)):
        median = rows.median(0).values
        print(
            f"  {label}: median val {percents(median[:c])}, test {percents(median[c:])} "
            f"({percents(median[c:] / reference[c:])} times {table}'s test), test "
            f"{percents(rows[:, c:].min(0).values)} to {percents(rows[:, c:].max(0).values)}"
        )
    level = (model[:, :c] <= 1.25 * reference[:c]).all(1)
    if level.any():
        median = corrected[level, c:].median(0).values
        print(
            f"  {int(level.sum())} draws with val within 1.25 times {table}'s: corrected test "
            f"median {percents(median)} ({percents(median / reference[c:])} times)"
        )


def _search_val(out: dict) -> list[float]:
    """The validation output MFFE [%] at which the search scored the chosen cell."""
    return [out["best"]["val_mffe"][s] for s in out["sensors"]]


def _mffe(out: dict, name: str) -> list[float]:
    return [out["mffe"][name][s] for s in out["sensors"]]


def _draw_seed(k: int) -> int:
    """The training seed of redraw ``k`` (validation and road: the next two)."""
    return 200 + 3 * k


def _redraw(spec: dict, seed: int) -> None:
    for offset, name in enumerate(("train", "val", "test")):
        spec["signals"][name]["seed"] = seed + offset


def solver(cells: tuple[Cell, ...] = MAX_OVERLAP_CELLS[:4]) -> dict[str, dict]:
    """The 50 Hz block-merge cells recorded, refit and scored on a variable-step rig at
    Simulink's default tolerance (``rig.method: rk45``, rtol 1e-3, interpolated at the
    samples), as chapter 2 ran the car: whether its simulation error informs the guesses."""
    return {c.case: split_scores(c, edit=_variable_step) for c in cells}


def _variable_step(spec: dict) -> None:
    spec["rig"]["method"] = "rk45"


def concatenated(cells: tuple[Cell, ...] = MAX_OVERLAP_CELLS[:4]) -> dict[str, dict]:
    """The 50 Hz block-merge cells refit on training and validation joined into one record
    and then windowed (section 4.4.3 read literally), in both orders, beside the runner's
    refit on the two records apart; test ``[z_A'', dz]`` [%] per cell and refit."""
    found = {}
    for cell in cells:
        fitted = fit_cell(cell)
        train, val = fitted.sets["train"], fitted.sets["val"]
        models = {"two records": fitted.model}
        for label, first, second in (("train+val", train, val), ("val+train", val, train)):
            u, z = (torch.cat([first[k], second[k]], dim=-1) for k in ("u", "z"))
            path = ReconstructionPath(
                cell.size,
                copy.deepcopy(cell.regressor),
                stride=cell.stride,
                merge=fitted.model.spec.merge,
            )
            models[label] = path.fit([u], [z]).reconstructor(cell.value)
        found[cell.case] = {label: _scores(fitted, m) for label, m in models.items()}
        _print_scores(fitted.name, found[cell.case])
    return found


def training_padding(cells: tuple[Cell, ...] = MAX_OVERLAP_CELLS[:4]) -> dict[str, dict]:
    """The 50 Hz block-merge cells with the training record padded by dead time as the
    validation and test records are (``padded: [train, val, test]``), beside the shipped
    record windowed as recorded; test ``[z_A'', dz]`` [%] per cell."""
    return _edited_scores(cells, (("as recorded", None), ("padded", _pad_every_record)))


def _edited_scores(
    cells: tuple[Cell, ...], edits: tuple[tuple[str, Callable[[dict], None] | None], ...]
) -> dict[str, dict[str, list[float]]]:
    """Test ``[z_A'', dz]`` [%] of each cell refit under each labelled config edit."""
    found = {}
    for cell in cells:
        scores = {}
        for label, edit in edits:
            fitted = fit_cell(cell, edit)
            scores[label] = _scores(fitted, fitted.model)
        found[cell.case] = scores
        _print_scores(fitted.name, scores)
    return found


def _pad_every_record(spec: dict) -> None:
    spec["signals"]["padded"] = ["train", "val", "test"]


def validation_padding(cells: tuple[Cell, ...] | None = None) -> dict[str, dict]:
    """Block-merge cells (by default Table 5.8's strided Middle at 1 kHz and Table 5.11's
    Middle at 50 Hz) refit with the validation record windowed as recorded instead of
    padded by dead time, beside the shipped padding: whether the dead-time windows that
    the refit takes from the validation record shape the guesses; test ``[z_A'', dz]`` [%]
    per cell."""
    if cells is None:
        cells = (STRIDED_MIDDLE_1KHZ, next(c for c in MAX_OVERLAP_CELLS if c.case == "Middle"))
    return _edited_scores(cells, (("padded", None), ("validation as recorded", _pad_test_only)))


def _pad_test_only(spec: dict) -> None:
    spec["signals"]["padded"] = ["test"]


def _scores(fitted, model, name: str = "test") -> list[float]:
    """Output MFFE [%] per sensor of ``model``'s drive for record ``name`` (the road by
    default), played on the lab rig."""
    data = fitted.sets[name]
    z_hat = fitted.systems.lab(model(data["z"]))
    return mffe(data["z"], z_hat, mask=data["mask"])[0].tolist()


def _print_scores(name: str, scores: dict[str, list[float]]) -> None:
    text = " | ".join(f"{label} {percents(v)}" for label, v in scores.items())
    print(f"  {name}, test z_A'' / dz [%]: {text}", flush=True)


def _summary(found: torch.Tensor) -> list[list[float]]:
    return [v.tolist() for v in (found.mean(0), found.std(0), found.min(0)[0], found.max(0)[0])]


BLOCKS = {
    "merges": merges,
    "stride": stride,
    "at_1khz": at_1khz,
    "strided_1khz": strided_1khz,
    "integration": integration,
    "integration_250hz": integration_250hz,
    "integration_1khz": integration_1khz,
    "raw_acceleration_1khz": raw_acceleration_1khz,
    "stride_1khz": stride_1khz,
    "short_stride_1khz": short_stride_1khz,
    "short_stride_1khz_search": short_stride_1khz_search,
    "first_1khz": first_1khz,
    "first_250hz": first_250hz,
    "nonlinear_stride_1khz": nonlinear_stride_1khz,
    "nonlinear_stride_full": nonlinear_stride_full,
    "nonlinear_stride_4ms_full": nonlinear_stride_4ms_full,
    "middle_spring_1khz": middle_spring_1khz,
    "training_length": training_length,
    "training_draws": training_draws,
    "joint_draws": joint_draws,
    "joint_draws_nonminimum": lambda: joint_draws(NONMINIMUM_DRAW_CELLS),
    "joint_draws_strided": lambda: joint_draws((STRIDED_MIDDLE_1KHZ,), draws=40),
    "draws_1khz_merges": draws_1khz_merges,
    "joint_draws_first_250hz": lambda: joint_draws(FIRST_SPRING_250HZ_CELLS),
    "selection_draws": selection_draws,
    "selection_draws_nonminimum": lambda: selection_draws(
        NONMINIMUM, tuple(f"Spring disp.: {m}" for m in ("First", "Middle", "Last"))
    ),
    "selection_draws_first_250hz": lambda: selection_draws(
        NONMINIMUM, ("Spring disp.: First",), draws=40, rate=250.0
    ),
    "strided_latent": strided_latent,
    "strided_latent_draws": strided_latent_draws,
    "validation_padding": validation_padding,
    "solver_strided": lambda: {
        rig: split_scores(STRIDED_MIDDLE_1KHZ, edit=edit)
        for rig, edit in (("exact", None), ("variable-step", _variable_step))
    },
    "reading_draws_1khz": reading_draws,
    "reading_draws_ada_1khz": lambda: reading_draws((ADA_1KHZ,), draws=4),
    "selection_draws_stride_1khz": lambda: selection_draws(
        ADA_STRIDE, ("linear s=32", "linear s=64"), draws=8, full=True, workers=2
    ),
    "selection_split_stride_1khz": selection_split_stride_1khz,
    "selection_draws_ada": lambda: {
        **selection_draws(MAX_OVERLAP, ("ADA",)),
        **selection_draws(ADA_STRIDE, ("linear s=1",)),
        **selection_draws(NONMINIMUM, ("Spring disp.: ADA", "Sprung disp.: ADA")),
    },
    "solver": solver,
    "concatenated": concatenated,
    "training_padding": training_padding,
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
