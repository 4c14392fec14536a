"""The training columns of the block merges: an isolating experiment of docs/results.md.

The chapter-5 studies window the training record as recorded, without dead time (Table
5.12's window count), so its first and last samples lie in few windows. A first / middle /
last / average merge gives no prediction there (eqs. 5.6-5.9 leave those samples undefined,
and :func:`torchrr.functional.merge` fills them with zero), and ADA averages fewer windows
there than inside. The training output MFFE of the runner scores the whole record.

Each cell below is refit as the runner does (``examples/road_band.py``) and its training
drive is scored on the lab rig four ways: as merged (the runner's training column); with the
uncovered ends filled by the outermost windows' own predictions (``fill="edge"``: window 0
gives the samples before the first kept block, the last window those after the last one);
with the first and last ``s_w`` samples replaced by the true drive (an oracle for the ends);
and as merged but
scored only where every sample is predicted, from ``s_w`` in from each end (the rig's
response to the ends' errors stays in the record). If the ends carry the gap, the last two
agree with Table 5.11's and Table 5.21's training columns.

Blocks: ``merge_methods`` (the 50 Hz stride-2 cells of ``configs/merge_methods.yaml``,
Table 5.8), ``max_overlap`` (the 50 Hz cells of ``configs/max_overlap.yaml``, Table 5.11) and
``nonminimum_phase`` (the 50 Hz cells of ``configs/nonminimum_phase.yaml``, Tables 5.21 and
5.23).

Run: ``python examples/record_ends.py`` (about a minute on 2 cores), or name a block:
``python examples/record_ends.py max_overlap``.
"""

from __future__ import annotations

import sys
from dataclasses import replace

import torch
from _blocks import percents, run_blocks
from road_band import Cell, fit_cell
from window_offsets import MAX_OVERLAP_CELLS, NONMINIMUM

from torchrr.functional import merge, mffe
from torchrr.nn import SBTR

DRIVES = ("as merged", "ends from edge windows", "ends true", "scored inside")
# The chosen cells of the 50 Hz merge-method run (Table 5.8): T_w = 3.64 s at stride 2.
MERGE_METHOD_CELLS = tuple(
    Cell("configs/merge_methods.yaml", case, 50.0, 6.0, 182, SBTR(), 152, stride=2)
    for case in ("First", "Middle", "Last", "Average")
)
# The chosen cells of the 50 Hz run in docs/results.md: (case, window samples, latent).
NONMINIMUM_PHASE_CELLS = tuple(
    Cell(NONMINIMUM, case, 50.0, 6.0, size, SBTR(), latent)
    for case, size, latent in (
        ("Spring disp.: ADA", 300, 300),
        ("Spring disp.: First", 182, 182),
        ("Spring disp.: Middle", 300, 300),
        ("Spring disp.: Last", 182, 182),
        ("Sprung disp.: ADA", 300, 300),
        ("Sprung disp.: First", 64, 64),
        ("Sprung disp.: Middle", 300, 300),
        ("Sprung disp.: Last", 182, 182),
    )
)


def training_scores(cell: Cell) -> dict[str, list[float]]:
    """Training output MFFE [%] of ``cell``'s drive for each of :data:`DRIVES`."""
    fitted = fit_cell(cell)
    spec, train = fitted.model.spec, fitted.sets["train"]
    u, z = train["u"], train["z"]
    if fitted.model.drive_channels != 1 or spec.merge == "none":
        raise ValueError("the ends are written for one drive channel and overlapping merges")
    length, size = u.shape[-1], spec.size
    windows = fitted.model.predict_windows(z)
    u_hat = merge(windows, spec, channels=1, length=length)
    # fill="edge": the ends from the outermost windows' own predictions (ADA: unchanged).
    ends = merge(windows, replace(spec, fill="edge"), channels=1, length=length)
    outer = torch.zeros(length, dtype=torch.bool)
    outer[:size] = outer[-size:] = True
    true_ends = torch.where(outer, u, u_hat)
    inside = train["mask"] & ~outer
    out = {}
    for label, drive, mask in zip(
        DRIVES, (u_hat, ends, true_ends, u_hat), (train["mask"],) * 3 + (inside,)
    ):
        out[label] = mffe(z, fitted.systems.lab(drive), mask=mask)[0].tolist()
    text = " | ".join(f"{d} {percents(out[d])}" for d in DRIVES)
    print(f"{fitted.name} ({spec.merge}, {size} samples), train [%]: {text}", flush=True)
    return out


def max_overlap() -> dict[str, dict]:
    """The 50 Hz max-overlap cells (``window_offsets.MAX_OVERLAP_CELLS``)."""
    return {c.case: training_scores(c) for c in MAX_OVERLAP_CELLS}


def merge_methods() -> dict[str, dict]:
    """The 50 Hz merge-method cells at stride 2 (:data:`MERGE_METHOD_CELLS`)."""
    return {c.case: training_scores(c) for c in MERGE_METHOD_CELLS}


def nonminimum_phase() -> dict[str, dict]:
    """The 50 Hz non-minimum-phase cells (:data:`NONMINIMUM_PHASE_CELLS`)."""
    return {c.case: training_scores(c) for c in NONMINIMUM_PHASE_CELLS}


BLOCKS = {
    "merge_methods": merge_methods,
    "max_overlap": max_overlap,
    "nonminimum_phase": nonminimum_phase,
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
