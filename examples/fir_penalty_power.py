"""Table 7.12's open FIR rows: is the dissertation's penalty the matrix of eqs. 7.11-7.14, or
its square?

Eqs. 7.11 and 7.14 give ``Gamma'Gamma = alpha M`` with ``M = W`` (FIR-T) or ``M = A'WA``
(FIR-DT), while eq. 7.15 gives FIR-RR as ``Gamma = alpha I``. Code written the way eq. 7.15
reads, ``Gamma = alpha M`` for every model, solves ``(X'X + alpha^2 M^2) beta = X'Y``: the
triangular weights then grow quadratically away from the centre lag, and FIR-DT's penalty
becomes a fourth-order smoothness penalty. FIR-RR is the same in both readings (``M = I``),
so it is the control. torchrr implements the first reading (``torchrr.nn.regressors.fir``).

In the second reading the dissertation's alpha is ours as printed, and Table 7.11's grid
(``[1e-16, 1e5]``, 30 values) is the grid. For each open row, at its windows (ours and
Table 7.13's, on Table 7.11's grid), the FIR path with ``M^2`` is fitted on the training
record, alpha is chosen on validation Δz over that grid, the cell is refit on training +
validation and scored on the test road (also at k = 4 for the nonlinear car, note (a) of
docs/results.md), with the dissertation's alpha scored beside it; the linear rows use the
padded training record that explains their other columns (section 7.5).

Run: ``python examples/fir_penalty_power.py [block ...]`` with blocks ``nonlinear``,
``linear``.
"""

from __future__ import annotations

import sys

import torch
from _blocks import percents, run_blocks
from dissertation_cells import FIR_DEAD, on_grid, output_scores, recordings
from fir_penalty_layout import NONLINEAR_ROWS, ROAD_SCALES, choose_alpha
from torch import Tensor

from torchrr.nn import FIRDifferenceTriangular, FIRTriangular
from torchrr.nn.regressors.base import gram_eigh_flipped
from torchrr.nn.regressors.fir import FIRPath, _inverse_root_apply, _inverse_root_times

CONFIG = "configs/fir_comparison.yaml"
ALPHAS = torch.logspace(-16.0, 5.0, 30, dtype=torch.float64).tolist()  # Table 7.11's grid


def penalty_inverse_times(penalty: str, channels: int, x: Tensor) -> Tensor:
    """``M^-1 x`` per channel block of rows, ``M = W`` or ``A'WA`` of eqs. 7.12-7.14, as
    ``G^-1 G^-T x`` with the library's structured ``G`` (``G'G = M``), never inverting the
    ill-conditioned ``M``."""
    return _inverse_root_apply(penalty, channels, _inverse_root_times(penalty, channels, x))


class SquaredPenaltyFIRPath(FIRPath):
    """:class:`FIRPath` with ``Gamma'Gamma = alpha^2 M^2``: the standard form with
    ``G = M`` (symmetric), decomposed from ``M^-1 X'X M^-1`` (the structured route only)."""

    def fit_gram(self, gram, cross, n, *, channels=1, windows=None) -> SquaredPenaltyFIRPath:
        gram_std = penalty_inverse_times(self.penalty, channels, gram.detach())
        gram_std = penalty_inverse_times(self.penalty, channels, gram_std.mT.contiguous()).mT
        cross_std = penalty_inverse_times(self.penalty, channels, cross.detach())
        s, v, _, route, _ = gram_eigh_flipped(gram_std, n, self.rtol)
        if route != "eigh":
            raise RuntimeError("the squared penalty's standard form needs the Gram route here")
        self.singular_values_ = s
        self.weights_ = penalty_inverse_times(self.penalty, channels, v)
        self.loadings_ = (v.mT @ cross_std) / s[:, None]
        return self


def squared(base: type) -> type:
    """A subclass of one of the FIR regressors whose path is :class:`SquaredPenaltyFIRPath`."""

    def path(self) -> SquaredPenaltyFIRPath:
        return SquaredPenaltyFIRPath(self.fixed_penalty, self.decomposition, self.rtol)

    return type(f"Squared{base.__name__}", (base,), {"path": path})


def row(
    case: str,
    base: type,
    windows: dict[str, float],
    theirs: float,
    padded: list[str] | None = None,
    scales: tuple[float, ...] = (1.0,),
) -> dict[str, dict[str, list[float]]]:
    """The squared penalty of ``base`` at each labelled window of ``case``; prints and returns
    ``{label: {"val dz": [..], "test k=<k>": [z_A'', dz], ...}}`` per alpha choice."""
    run, systems, sets, roads = recordings(CONFIG, case, FIR_DEAD, padded, scales)
    fs = float(run["rig"]["fs"])
    train, val, test = sets["train"], sets["val"], sets["test"]
    cls = squared(base)
    found = {}
    for label, window in windows.items():
        best, val_dz, refit = choose_alpha(cls, round(window * fs), systems, train, val, ALPHAS)
        for name, alpha in (("val-chosen", best), ("diss.", theirs)):
            model = refit.reconstructor(alpha)
            scores = {
                f"test k={k:g}": output_scores(systems, model, u, z, test["mask"])
                for k, (u, z) in roads.items()
            }
            if name == "val-chosen":
                scores = {"val dz": [val_dz], **scores}
            found[f"{label}, {name}"] = scores
            text = " | ".join(f"{key} {percents(v)}" for key, v in scores.items())
            cell = f"T_w {window:.2f} s ({label}), {name} alpha {alpha:.3g}"
            print(f"  {case}, M^2, {cell}: {text}", flush=True)
    return found


def nonlinear() -> None:
    for case, base, windows, theirs in NONLINEAR_ROWS:
        row(case, base, windows, theirs, scales=ROAD_SCALES)


def linear() -> None:
    padded = ["train", "val", "test"]  # the side run that explains the other linear rows
    windows = {"ours": on_grid(12.0), "diss.": on_grid(8.11)}
    row("linear FIR-DT", FIRDifferenceTriangular, windows, 1.04e-9, padded)
    windows = {"ours": on_grid(8.60), "diss.": on_grid(11.51)}
    row("linear FIR-T", FIRTriangular, windows, 4.74e-2, padded)


BLOCKS = {"nonlinear": nonlinear, "linear": linear}


if __name__ == "__main__":
    run_blocks(BLOCKS, sys.argv[1:])
