"""Our chosen cells against the dissertation's, on the same data: is a row's gap the selection?

For each open row of docs/results.md whose hyper-parameters the dissertation prints (Tables
7.10, 7.13 and 7.15), the cell our validation chose and the dissertation's cell (its window
length and its α, read both as squared units, ours = sqrt(theirs), and as the singular-value
units of eqs. 3.23 and 7.15, ours = theirs) are fitted on the same recordings as the runner
does and scored on the same validation set and test road, every other setting unchanged.
If the dissertation's cell reproduces its row here, the gap is which cell the validation
picked; if not, it is not the selection.

Nonlinear rows are also scored on the road scaled by k = 4 (note (a) of docs/results.md: our
road deflects the spring by a sixth of the training drive).

The ``fir_draws`` block asks the complementary question for the open FIR rows of Tables 7.12
and 7.15: their chosen cells refit on 8 redraws of all three records, is the gap the draw?

``fir_route`` fits linear FIR-DT's two cells by both decompositions.

Run: ``python examples/dissertation_cells.py`` (about 23 minutes on 2 cores), or name blocks:
``python examples/dissertation_cells.py fir mismatch``. The ``stride`` block compares Table
5.16's linear cells at 32 and 64 ms (1 kHz); ``max_overlap`` scores the First and Last cells
that the full grid of Table 5.10 chose at 1 kHz (Table 5.12's own need more latent variables
than the structured route's cutoff leaves).
"""

from __future__ import annotations

import math
import sys
from typing import NamedTuple

import torch
from _blocks import print_draws, run_blocks

from torchrr import ReconstructionPath
from torchrr.experiments import load_config
from torchrr.experiments.runner import build_systems, record_set, simulate_sets
from torchrr.nn import SBTR, FIRDifferenceTriangular, FIRRidge, FIRTriangular, Ridge
from torchrr.scoring import evaluate

FIR_DEAD = 12.0  # the FIR study's longest window: its dead time ("auto")


def on_grid(window: float, start: float = 0.1, stop: float = 12.0, num: int = 50) -> float:
    """The value of Table 7.11's window grid (50 values in [0.1, 12] s) nearest to a printed
    window length, so that the cell has the study's sample count."""
    step = (stop - start) / (num - 1)
    return start + round((window - start) / step) * step


def theirs(window: float, regressor: torch.nn.Module, alpha: float) -> list[tuple]:
    """The dissertation's cell with its α read both ways: squared units (ours = sqrt(theirs),
    the conversion of docs/results.md's α grids) and the singular-value units that eqs. 3.23
    and 7.15 print (``Gamma = alpha I``, ``D = s / (s^2 + alpha^2)``: ours = theirs)."""
    return [
        ("diss.", window, regressor, math.sqrt(alpha)),
        ("diss., eq. 3.23 units", window, regressor, alpha),
    ]


def recordings(
    config: str,
    case: str,
    longest: float,
    padded: list[str] | None = None,
    scales: tuple[float, ...] = (1.0,),
    signal_seed_offset: int = 0,
) -> tuple[dict, object, dict, dict[float, tuple[torch.Tensor, torch.Tensor]]]:
    """One case of a ``--full`` config recorded as the runner records it (dead time: the
    longest window plus two samples; ``padded`` overrides ``signals.padded``; drive seeds
    shifted by ``signal_seed_offset``, as ``run_case``'s), and its test road scaled by each of
    ``scales``: ``(run, systems, sets, {k: (u, z)})``."""
    run = dict(load_config(config, full=True)["runs"][case])
    if padded is not None:
        run["signals"] = dict(run["signals"], padded=padded)
    systems = build_systems(run)
    dead = longest + 2.0 / float(run["rig"]["fs"])
    sets = simulate_sets(run, systems, dead, 0, signal_seed_offset)
    test = sets["test"]
    roads = {}
    for k in scales:
        u = k * test["u"]
        roads[k] = (u, record_set(run, systems, "test", u)[0] if k != 1.0 else test["z"])
    return run, systems, sets, roads


def output_scores(systems, model, u, z, mask) -> list[float]:
    """z̈_A / Δz MFFE [%] of ``model``'s drive for ``z`` played on the lab rig."""
    out = evaluate(systems.lab, model, u, z, mask=mask)["output"]
    return [out["sprung_acc"], out["spring_defl"]]


def compare(
    config: str,
    case: str,
    cells: list[tuple[str, float, torch.nn.Module, float]],
    *,
    longest: float,
    padded: list[str] | None = None,
    refit: bool = True,
    scales: tuple[float, ...] = (1.0,),
    stride: int = 1,
    signal_seed_offset: int = 0,
) -> dict[str, dict[str, list[float]]]:
    """Score each ``(label, T_w [s], regressor, value)`` cell of one case of a ``--full`` config.

    Args:
        config: the study's config file.
        case: the case name.
        cells: the cells to compare, fitted on the case's recordings.
        longest: the case grid's longest window [s]; dead time is that plus two samples.
        padded: override of ``signals.padded`` (``None``: the config's).
        refit: fit on training + validation (the runner's ``refit: train+val``) or on the
            training set alone (``refit: train``).
        scales: test road scales k.
        stride: the window stride in samples (ADA merges strided windows).
        signal_seed_offset: redraws all three records (see :func:`recordings`).

    Each cell is merged as its case's grid merges (its first merge).

    Returns:
        ``{label: {"val": [z_A'', dz], "test k=..": [z_A'', dz]}}`` in percent; the
        validation score is out of sample only with ``refit=False``.
    """
    run, systems, sets, roads = recordings(
        config, case, longest, padded, scales, signal_seed_offset
    )
    fs, merge = float(run["rig"]["fs"]), run["grid"]["merges"][0]
    train, val, test = sets["train"], sets["val"], sets["test"]
    u_fit = [train["u"], val["u"]] if refit else [train["u"]]
    z_fit = [train["z"], val["z"]] if refit else [train["z"]]
    results = {}
    for label, window, regressor, value in cells:
        path = ReconstructionPath(round(window * fs), regressor, stride=stride, merge=merge)
        path.fit(u_fit, z_fit)
        model = path.reconstructor(value)
        scores = {"val": output_scores(systems, model, val["u"], val["z"], val["mask"])}
        for k, (u, z) in roads.items():
            scores[f"test k={k:g}"] = output_scores(systems, model, u, z, test["mask"])
        results[label] = scores
        text = " | ".join(f"{key} {a:.2f} / {b:.2f}" for key, (a, b) in scores.items())
        print(f"{case} [{label}: T_w {window:.3g} s, {value:.4g}] z_A'' / dz [%]: {text}")
    return results


class OpenFIRCell(NamedTuple):
    """An open FIR row at the cell our validation chose, beside the dissertation's row."""

    config: str
    window: float  # T_w [s]
    regressor: type[torch.nn.Module]
    alpha: float
    table: str
    reference: tuple[float, ...]  # its validation then test [z_A'', dz] [%]
    padded: list[str] | None = None  # None: the config's
    scales: tuple[float, ...] = (1.0,)  # road amplitudes k
    refit: bool = True  # on train + val, else on the (lab) training set alone


# Table 7.12's open FIR rows (the linear ones with the padded training record, as in fir())
# and Table 7.15's FIR-DT on the full grid's cell.
FIR, PADDED, NONLINEAR = "configs/fir_comparison.yaml", ["train", "val", "test"], (1.0, 4.0)
FIR_OPEN_CELLS = {
    "linear FIR-RR": OpenFIRCell(
        FIR, 10.78, FIRRidge, 11.3, "Table 7.12", (1.63, 0.35, 0.91, 1.13), PADDED
    ),
    "linear FIR-DT": OpenFIRCell(
        FIR, 12.0, FIRDifferenceTriangular, 11.3, "Table 7.12", (1.48, 1.81, 3.08, 3.16), PADDED
    ),
    "nonlinear FIR-T": OpenFIRCell(
        FIR, 4.47, FIRTriangular, 0.0757, "Table 7.12", (2.34, 1.60, 17.56, 13.44), None, NONLINEAR
    ),
    "nonlinear FIR-DT": OpenFIRCell(
        FIR,
        5.20,
        FIRDifferenceTriangular,
        25.9,
        "Table 7.12",
        (4.71, 3.60, 5.41, 4.89),
        None,
        NONLINEAR,
    ),
    "FIR-DT": OpenFIRCell(
        "configs/illustrative_case.yaml",
        1.80,
        FIRDifferenceTriangular,
        25.9,
        "Table 7.15",
        (14.91, 11.58, 15.53, 14.41),
        None,
        NONLINEAR,
        refit=False,
    ),
}


# Table 7.13's cells (T_w [s], alpha as printed) of the open FIR rows.
TABLE_7_13 = {
    "linear FIR-RR": (12.0, 11.80),
    "linear FIR-DT": (8.11, 1.04e-9),
    "nonlinear FIR-T": (4.47, 0.480),
    "nonlinear FIR-DT": (7.63, 4.79e-2),
}


def fir() -> None:
    # Table 7.13's cells beside ours (configs/fir_comparison.yaml --full). The linear cases
    # with the padded training record of docs/results.md's side run, where only FIR-RR's
    # z_A'' and FIR-DT stay open.
    for case, (window, alpha) in TABLE_7_13.items():
        ours = FIR_OPEN_CELLS[case]
        regressor = ours.regressor(decomposition="structured")
        cells = [
            ("ours", on_grid(ours.window), regressor, ours.alpha),
            *theirs(on_grid(window), regressor, alpha),
        ]
        compare(ours.config, case, cells, longest=FIR_DEAD, padded=ours.padded, scales=ours.scales)


def fir_draws(
    cases: tuple[str, ...] = tuple(FIR_OPEN_CELLS), draws: int = 8
) -> dict[str, dict[float, torch.Tensor]]:
    """Each open FIR row's chosen cell (:data:`FIR_OPEN_CELLS`) refit as the runner does on
    ``draws`` redraws of all three records (signal seeds ``200 + 3 k`` on, those of
    ``window_offsets.py``'s redraws), the nonlinear ones scored on the road at k = 1 and 4
    (note (a) of docs/results.md): is the row's gap the draw? About 10 minutes.

    Returns:
        ``{case: {k: (draws, 4)}}``: validation then test ``[z_A'', dz]`` [%] per draw.
    """
    found = {}
    for case in cases:
        cell = FIR_OPEN_CELLS[case]
        rows = {k: [] for k in cell.scales}
        for j in range(draws):
            seed = 200 + 3 * j
            fresh = cell.regressor(decomposition="structured")
            (scores,) = compare(
                cell.config,
                case,
                [(f"seeds {seed} on", on_grid(cell.window), fresh, cell.alpha)],
                longest=FIR_DEAD,
                padded=cell.padded,
                refit=cell.refit,
                scales=cell.scales,
                signal_seed_offset=seed,
            ).values()
            for k in cell.scales:
                rows[k].append(scores["val"] + scores[f"test k={k:g}"])
        reference = torch.tensor(cell.reference, dtype=torch.float64)
        found[case] = {k: torch.tensor(r, dtype=torch.float64) for k, r in rows.items()}
        for k, scores in found[case].items():
            label = case if len(cell.scales) == 1 else f"{case}, road at k = {k:g}"
            print_draws(label, "sprung_acc / spring_defl", scores, cell.table, reference, 1.25)
    return found


def fir_route() -> None:
    # Linear FIR-DT (padded) at our cell and at Table 7.13's, decomposed by the structured
    # route (eigh of the standard form's Gram) and by the SVD of the standard-form windows:
    # is its validation error the decomposition's accuracy at the smallest alpha?
    case = "linear FIR-DT"
    ours, (window, alpha) = FIR_OPEN_CELLS[case], TABLE_7_13[case]
    pairs = (("ours", ours.window, ours.alpha), ("diss.", window, math.sqrt(alpha)))
    cells = [
        (f"{label}, {route}", on_grid(at), FIRDifferenceTriangular(decomposition=route), value)
        for label, at, value in pairs
        for route in ("structured", "svd")
    ]
    compare(ours.config, case, cells, longest=FIR_DEAD, padded=ours.padded)


def mismatch() -> None:
    # Table 7.10's nonlinear m = 20 Real. RR constant beside ours (configs/mismatch.yaml
    # --full, T_w = 5.5 s), refit on the lab training set alone as the runner does.
    ridge = Ridge(decomposition="structured")
    cells = [("ours", 5.5, ridge, 48.932470424482176), *theirs(5.5, ridge, 6.7e-18)]
    compare(
        "configs/mismatch.yaml",
        "nonlinear m=20 Real. RR",
        cells,
        longest=5.5,
        refit=False,
        scales=(1.0, 4.0),
    )


def illustrative() -> None:
    # Table 7.15's ADA-RR cell beside the one docs/results.md's 350 Hz side run chose, and
    # Table 7.16's FIR-DT cell beside the one the full 50-window grid chose.
    ridge = Ridge(decomposition="gram")
    difference = FIRDifferenceTriangular(decomposition="structured")
    rows = {
        "ADA-RR": [("ours", 2.0, ridge, 32.736612627442646), *theirs(7.04, ridge, 6.81e-5)],
        "FIR-DT": [("ours", 1.8, difference, 25.9), *theirs(on_grid(9.52), difference, 469.42)],
    }
    for case, cells in rows.items():
        compare(
            "configs/illustrative_case.yaml",
            case,
            cells,
            longest=FIR_DEAD,
            refit=False,
            scales=(1.0, 4.0),
        )


def stride() -> None:
    # Table 5.16's linear cells at strides of 32 and 64 ms beside the ones the 1 kHz side run
    # of docs/results.md chose on the 25-window grid (configs/ada_stride.yaml at 1 kHz). Each
    # pair twice: refit on train + val as the runner does (the test rows), and fitted on the
    # training set alone, whose validation score is the one selection sees.
    config, grid = "configs/ada_stride.yaml", {"stop": 6.0, "num": 25}
    pairs = {
        "linear s=32": (32, (5.75, 527), (4.52, 487)),
        "linear s=64": (64, (3.30, 267), (2.07, 330)),
    }
    for case, (step, ours, theirs) in pairs.items():
        cells = [
            ("ours", on_grid(ours[0], **grid), SBTR(), ours[1]),
            ("diss.", on_grid(theirs[0], **grid), SBTR(), theirs[1]),
        ]
        for refit in (True, False):
            compare(config, case, cells, longest=6.0, stride=step, refit=refit)


def max_overlap() -> None:
    # First and Last of Table 5.11 on the full 25-window grid at 1 kHz (one search over the
    # five block merges of configs/max_overlap.yaml --full, docs/results.md): the cells its
    # validation chose, refit on train + val as the runner does. Middle, Average and
    # Sigmoidal chose T_w = 6 s with L = 4365, the cell of the single-window runs there.
    sbtr, grid = SBTR(decomposition="structured", rtol=1e-5), {"stop": 6.0, "num": 25}
    for case, window, latent in (("First", 3.54, 823), ("Last", 4.28, 902)):
        cells = [("ours, full grid", on_grid(window, **grid), sbtr, latent)]
        compare("configs/max_overlap.yaml", case, cells, longest=6.0)


BLOCKS = {
    "fir": fir,
    "fir_draws": fir_draws,
    "fir_route": fir_route,
    "mismatch": mismatch,
    "illustrative": illustrative,
    "stride": stride,
    "max_overlap": max_overlap,
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
