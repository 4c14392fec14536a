"""The Last merge's missing look-ahead and the First merge's missing look-behind: isolating
experiments of docs/results.md.

A *Last* merge (eq. 5.7) takes each window's final drive sample, the one its response
window has seen least of: on the quarter car the road reaches the sprung displacement only
through three integrations (relative degree 3), so the drive at a window's last sample has
barely moved the responses of that window. Here each chosen *Last* cell is refit as the
runner does (``examples/road_band.py``), and its predicted windows are merged from the
column ``lag`` samples before the last one instead (``lag = 0`` is the *Last* merge; the
predicted drive sample then has ``lag`` response samples after it). Beside the model, the
same window and column are fitted on the scored record itself by least squares (PCR with
every latent variable: each column is then the best linear map of its window on that
record, for the drive). No linear map of this window can beat it on the drive at that lag;
on the output it is a reference, not a bound (on the non-minimum-phase spring deflection
the model scores better on the road than this drive fit does).

A *First* merge (eq. 5.6) is the mirror image: each window's first drive sample has no
response sample before it, and the stable inverse of an output with zeros in the left half
plane needs those past samples. ``first_at_50hz`` and ``first_at_1khz`` merge the *First*
cells from the column ``lag`` samples after the first (``lag`` response samples before
the predicted drive sample), with the same fit on the scored record beside them.

Blocks: ``at_50hz`` (the *Last* cells of the 50 Hz ``configs/nonminimum_phase.yaml`` run,
Tables 5.21 and 5.23, and of ``configs/max_overlap.yaml``, Table 5.11) and ``at_1khz`` (the
sprung-displacement *Last* cell of its ``--full`` run, Table 5.23 at 1 kHz), and
``without_cutoff`` (that cell fitted by the SVD, without the structured route's cutoff);
``first_at_50hz`` and ``first_at_1khz`` (the *First* cells of Tables 5.21-5.24).

Run: ``python examples/causal_lookahead.py`` (about an hour on 2 cores, most of it the
SVDs of ``without_cutoff`` at 5.51 s and ``first_without_cutoff`` at 6 s), or name a block:
``python examples/causal_lookahead.py at_50hz``.
"""

from __future__ import annotations

import sys

import torch
from _blocks import percents, run_blocks
from record_ends import NONMINIMUM_PHASE_CELLS
from road_band import Cell, fit_cell
from window_offsets import FIRST_1KHZ_CELLS, MAX_OVERLAP_CELLS, NONMINIMUM, STRUCTURED_SBTR

from torchrr import ReconstructionPath
from torchrr.functional import mffe
from torchrr.nn import PCR, SBTR

SETS = ("val", "test")
LAGS = (0, 1, 2, 3, 5, 10, 25, 50)
# configs/nonminimum_phase.yaml --full: validation chose T_w = 1.08 s, L = 121 of 121.
LAST_1KHZ = Cell(NONMINIMUM, "Sprung disp.: Last", None, 6.0, 1083, STRUCTURED_SBTR, 121)
LAGS_1KHZ = (0, 1, 2, 5, 10, 20, 40, 100)
FIRST_LAGS_1KHZ = (*LAGS_1KHZ, 250, 500, 1000)  # the past a First window lacks: up to 1 s
LAST_CELLS = tuple(c for c in NONMINIMUM_PHASE_CELLS if c.case.endswith("Last")) + tuple(
    c for c in MAX_OVERLAP_CELLS if c.case == "Last"
)
FIRST_CELLS = tuple(c for c in NONMINIMUM_PHASE_CELLS if c.case.endswith("First"))
# configs/nonminimum_phase.yaml --full: validation chose T_w = 3.54 s, L = 1071 of 1071,
# which the refit on train + val clamps to its 1063 (selection.refit_best).
FIRST_1KHZ = FIRST_1KHZ_CELLS[0]


def column_drive(windows: torch.Tensor, column: int, length: int) -> torch.Tensor:
    """The drive that takes column ``column`` of every stride-1 window: window ``i`` gives
    sample ``i + column``; samples no window gives are zero (as ``merge`` fills them).

    Shape:
        - windows: ``(B, n, size)`` (one drive channel).
        - output: ``(B, 1, length)``.
    """
    drive = windows.new_zeros(windows.shape[0], 1, length)
    drive[:, 0, column : column + windows.shape[1]] = windows[:, :, column]
    return drive


def lookahead_scores(
    cell: Cell, lags: tuple[int, ...] = LAGS, merge: str = "last"
) -> dict[tuple, list[float]]:
    """Output MFFE [%] of ``cell``'s windows merged from the column ``lag`` before the last
    (``merge="last"``) or after the first (``merge="first"``).

    Returns:
        ``{(set, lag, "model" | "fit on the set"): [per output]}``.
    """
    if merge not in ("first", "last"):
        raise ValueError(f"merge must be 'first' or 'last', got {merge!r}")
    fitted = fit_cell(cell)
    spec = fitted.model.spec
    if spec.stride != 1 or fitted.model.drive_channels != 1:
        raise ValueError("the look-ahead is written for stride 1 and one drive channel")
    out = {}
    for name in SETS:
        data = fitted.sets[name]
        length = data["u"].shape[-1]
        bound = ReconstructionPath(spec.size, PCR(), stride=1, merge=merge)
        bound.fit([data["u"]], [data["z"]])
        maps = {
            "model": fitted.model,
            "fit on the set": bound.reconstructor(bound.max_components),
        }
        for label, model in maps.items():
            windows = model.predict_windows(data["z"])
            for lag in lags:
                column = lag if merge == "first" else spec.size - 1 - lag
                drive = column_drive(windows, column, length)
                z_hat = fitted.systems.lab(drive)
                out[name, lag, label] = mffe(data["z"], z_hat, mask=data["mask"])[0].tolist()
        for label in maps:
            text = " | ".join(f"{lag}: {percents(out[name, lag, label], '.3g')}" for lag in lags)
            print(f"{fitted.name} {name}, {label}, by {merge} lag [samples]: {text}", flush=True)
    return out


def at_50hz() -> dict[str, dict]:
    """The 50 Hz *Last* cells (:data:`LAST_CELLS`)."""
    return {f"{c.config} {c.case}": lookahead_scores(c) for c in LAST_CELLS}


def at_1khz() -> dict:
    """The sprung-displacement *Last* cell of ``configs/nonminimum_phase.yaml --full``
    (:data:`LAST_1KHZ`), by lags of up to 0.1 s."""
    return lookahead_scores(LAST_1KHZ, LAGS_1KHZ)


def svd_scores(
    cell: Cell, sizes: tuple[int, ...], extra: dict[int, int]
) -> dict[tuple, list[float]]:
    """``cell`` fitted by the SVD of the window matrix, without the structured route's
    rtol = 1e-5 cutoff, at each window size along a few latent counts (``extra[size]``
    added: the dissertation's L at its window).

    Returns:
        ``{(window samples, latent variables, set): [per output]}``, output MFFE [%].
    """
    out = {}
    for size in sizes:
        fitted = fit_cell(cell._replace(size=size, regressor=SBTR()))
        top = fitted.path.max_components
        values = {round(cell.value), top // 4, top // 2, 9 * top // 10, top}
        if size in extra:
            values.add(extra[size])
        values = sorted(v for v in values if v <= top)
        for value in values:
            model = fitted.path.reconstructor(value)
            for name in SETS:
                data = fitted.sets[name]
                z_hat = fitted.systems.lab(model(data["z"]))
                out[size, value, name] = mffe(data["z"], z_hat, mask=data["mask"])[0].tolist()
            scores = " | ".join(f"{n} {out[size, value, n][0]:.3g}" for n in SETS)
            print(f"{fitted.name} by the SVD, {size} samples, L = {value} of {top}: {scores}")
    return out


def without_cutoff() -> dict[tuple, list[float]]:
    """:data:`LAST_1KHZ` by the SVD (the cutoff keeps 121 of its 1083 directions), at its
    window and at Table 5.24's (5.51 s, L = 5048)."""
    return svd_scores(LAST_1KHZ, (1083, 5508), {5508: 5048})


def first_without_cutoff() -> dict[tuple, list[float]]:
    """:data:`FIRST_1KHZ` by the SVD, at its window and at Table 5.22's (6.00 s,
    L = 5580)."""
    return svd_scores(FIRST_1KHZ, (3542, 6000), {6000: 5580})


def first_at_50hz() -> dict[str, dict]:
    """The 50 Hz *First* cells (:data:`FIRST_CELLS`), merged from ``lag`` samples after
    each window's first."""
    return {c.case: lookahead_scores(c, merge="first") for c in FIRST_CELLS}


def first_at_1khz() -> dict:
    """The spring-deflection *First* cell of ``configs/nonminimum_phase.yaml --full``
    (:data:`FIRST_1KHZ`), by lags of up to 1 s."""
    return lookahead_scores(FIRST_1KHZ, FIRST_LAGS_1KHZ, merge="first")


BLOCKS = {
    "at_50hz": at_50hz,
    "at_1khz": at_1khz,
    "without_cutoff": without_cutoff,
    "first_at_50hz": first_at_50hz,
    "first_at_1khz": first_at_1khz,
    "first_without_cutoff": first_without_cutoff,
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
