"""Table 7.12's open FIR rows: do eqs. 7.12-7.14's penalties act per response channel, or
along all o*s_w columns of the design matrix at once?

Eq. 7.9's design matrix holds the windows of both responses side by side (z̈_A, then Δz:
p = 2 s_w columns), and eq. 7.12 writes the triangular weights W for one lag axis. torchrr
applies W and the first difference A of eq. 7.13 to each channel's lags (block-diagonal,
``torchrr.nn.regressors.fir``). Built instead for all p columns as one axis (``stacked``),
W is smallest at the boundary between the two channels, so it penalises the acceleration's
past lags and the deflection's future lags most and leaves the acceleration's future and
the deflection's past almost free, and A couples the last acceleration lag with the first
deflection lag. FIR-RR (Gamma = alpha I) is the same either way, so its open row cannot
move; it is the control.

For each open row, each layout and each window (ours and Table 7.13's, on Table 7.11's grid),
the FIR path is fitted on the training record, alpha is chosen on validation Δz from the
study's grid, unrounded (as the runner does), the cell is refit on training + validation and scored
on the test road (also at k = 4 for the nonlinear car, note (a) of docs/results.md). The
dissertation's own alpha (both readings, as ``examples/dissertation_cells.py``) is scored
beside it.

Run: ``python examples/fir_penalty_layout.py [block ...]`` with blocks ``nonlinear``,
``linear``.
"""

from __future__ import annotations

import math
import sys

import torch
from _blocks import percents, run_blocks
from dissertation_cells import FIR_DEAD, on_grid, output_scores, recordings

from torchrr import ReconstructionPath
from torchrr.nn import FIRDifferenceTriangular, FIRRidge, FIRTriangular
from torchrr.nn.regressors.fir import FIRPath, lag_blocks

CONFIG = "configs/fir_comparison.yaml"
# The FIR study's grid (configs/fir_comparison.yaml lists it rounded to three digits).
ALPHAS = torch.logspace(-8.0, 2.5, 30, dtype=torch.float64).tolist()


# The open nonlinear rows and their windows: Table 7.13's cells, FIR-T 4.47 s (ours chose it
# too) and FIR-DT 7.63 s (ours 5.20 s); (case, regressor, windows, the dissertation's alpha).
NONLINEAR_ROWS = (
    ("nonlinear FIR-T", FIRTriangular, {"ours, diss.": on_grid(4.47)}, 0.480),
    (
        "nonlinear FIR-DT",
        FIRDifferenceTriangular,
        {"ours": on_grid(5.20), "diss.": on_grid(7.63)},
        4.79e-2,
    ),
)
ROAD_SCALES = (1.0, 4.0)  # note (a): the road at our amplitude and at four times it


class StackedFIRPath(FIRPath):
    """:class:`FIRPath` with the penalty built for all ``o*s`` columns as one lag axis."""

    def fit(self, X: torch.Tensor, Y: torch.Tensor) -> StackedFIRPath:
        return super().fit(lag_blocks(X)[0], Y)

    def fit_gram(self, gram, cross, n, *, channels=1, windows=None, factor=None) -> StackedFIRPath:
        return super().fit_gram(gram, cross, n, channels=1, windows=windows, factor=factor)


def stacked(base: type) -> type:
    """A subclass of one of the FIR regressors whose path is :class:`StackedFIRPath`."""

    def path(self) -> StackedFIRPath:
        return StackedFIRPath(self.fixed_penalty, self.decomposition, self.rtol)

    def fit(self, X: torch.Tensor, Y: torch.Tensor):
        return base.fit(self, lag_blocks(X)[0], Y)

    return type(f"Stacked{base.__name__}", (base,), {"path": path, "fit": fit})


def choose_alpha(
    cls: type, size: int, systems, train: dict, val: dict, alphas: list[float] = ALPHAS
) -> tuple[float, float, ReconstructionPath]:
    """Fit ``cls`` on the training record, choose alpha on validation Δz over ``alphas``
    (unrounded, as the runner does) and refit on training + validation.

    Returns:
        ``(alpha, its validation Δz [%], the refit path)``.
    """
    path = ReconstructionPath(size, cls(decomposition="structured"))
    path.fit([train["u"]], [train["z"]])
    val_dz = [
        output_scores(systems, path.reconstructor(a), val["u"], val["z"], val["mask"])[1]
        for a in alphas
    ]
    best = min(range(len(alphas)), key=val_dz.__getitem__)
    refit = ReconstructionPath(size, cls(decomposition="structured"))
    refit.fit([train["u"], val["u"]], [train["z"], val["z"]])
    return alphas[best], val_dz[best], refit


def row(
    case: str,
    base: type,
    windows: dict[str, float],
    theirs: float,
    padded: list[str] | None = None,
    scales: tuple[float, ...] = (1.0,),
) -> None:
    """Both layouts of ``base`` at each labelled window of ``case``; prints val / test."""
    run, systems, sets, roads = recordings(CONFIG, case, FIR_DEAD, padded, scales)
    fs = float(run["rig"]["fs"])
    train, val, test = sets["train"], sets["val"], sets["test"]
    for layout, cls in (("per channel", base), ("stacked", stacked(base))):
        for label, window in windows.items():
            best, val_dz, refit = choose_alpha(cls, round(window * fs), systems, train, val)
            for name, alpha in (("val-chosen", best), ("diss. sqrt", math.sqrt(theirs))):
                model = refit.reconstructor(alpha)
                text = " | ".join(
                    f"test k={k:g} " + percents(output_scores(systems, model, u, z, test["mask"]))
                    for k, (u, z) in roads.items()
                )
                if name == "val-chosen":
                    text = f"val dz {val_dz:.2f} | " + text
                cell = f"T_w {window:.2f} s ({label}), {name} alpha {alpha:.3g}"
                print(f"  {case}, {layout}, {cell}: {text}")


def nonlinear() -> None:
    for case, base, windows, theirs in NONLINEAR_ROWS:
        row(case, base, windows, theirs, scales=ROAD_SCALES)


def linear() -> None:
    padded = ["train", "val", "test"]  # the side run that explains the other linear rows
    row(
        "linear FIR-DT",
        FIRDifferenceTriangular,
        {"ours": on_grid(12.0), "diss.": on_grid(8.11)},
        1.04e-9,
        padded,
    )
    row("linear FIR-RR", FIRRidge, {"ours": on_grid(10.78)}, 11.80, padded)


BLOCKS = {"nonlinear": nonlinear, "linear": linear}


if __name__ == "__main__":
    run_blocks(BLOCKS, sys.argv[1:])
