"""Every 50 Hz chapter-5 validation column read two ways: an isolating experiment of
docs/results.md, note (g).

The dissertation's tables do not say whether their validation MFFE is the final model's
(the chosen cell refit on training + validation, section 4.4.3, scored on the validation
record it was fitted on) or the search's (the chosen cell fitted on the training record
alone, the cost that chose it, section 4.4.2). The runner records both. This script runs
the cases of the 50 Hz chapter-5 studies whose rows reproduce (:data:`VALIDATION`; the
rows that docs/results.md explains by another cause are left out) as the runner does, and
prints our validation over the dissertation's under each reading: per cell, and per table
its range, geometric mean and the cells within 1.5 times.

Run: ``python examples/validation_readings.py`` (about a minute on 2 cores), or name a
config: ``python examples/validation_readings.py configs/max_overlap.yaml``.
"""

from __future__ import annotations

import math
import sys

import torch
from _blocks import percents

from torchrr.experiments import load_config
from torchrr.experiments.runner import run_case

# The dissertation's validation output MFFE [%] of the cells read here (Tables 5.4, 5.8,
# 5.11, 5.15, 5.21 and 5.23), per case and sensor of each config.
VALIDATION = {
    "configs/nonoverlap_sbtr.yaml": {
        "Rel. Disp. + Acc.": {"sprung_acc": 28.07, "spring_defl": 32.61},
    },
    "configs/merge_methods.yaml": {
        "First": {"sprung_acc": 15.15, "spring_defl": 10.56},
        "Middle": {"sprung_acc": 12.97, "spring_defl": 6.05},
        "Last": {"sprung_acc": 19.10, "spring_defl": 15.48},
        "Average": {"sprung_acc": 9.57, "spring_defl": 5.58},
        "Sigmoidal": {"sprung_acc": 9.53, "spring_defl": 5.58},
    },
    "configs/max_overlap.yaml": {
        "First": {"sprung_acc": 8.20, "spring_defl": 7.03},
        "Middle": {"sprung_acc": 2.71, "spring_defl": 1.97},
        "Last": {"sprung_acc": 9.82, "spring_defl": 8.92},
        "Average": {"sprung_acc": 2.68, "spring_defl": 2.15},
        "Sigmoidal": {"sprung_acc": 2.71, "spring_defl": 1.97},
        "ADA": {"sprung_acc": 0.11, "spring_defl": 0.46},
    },
    "configs/ada_stride.yaml": {
        "linear s=1": {"sprung_acc": 0.11, "spring_defl": 0.46},
        "linear s=2": {"sprung_acc": 0.11, "spring_defl": 0.45},
    },
    "configs/nonminimum_phase.yaml": {
        "Spring disp.: ADA": {"spring_defl": 0.46},
        "Spring disp.: First": {"spring_defl": 7.03},
        "Spring disp.: Middle": {"spring_defl": 1.96},
        "Spring disp.: Last": {"spring_defl": 8.53},
        "Spring disp.: No Overlap": {"spring_defl": 26.17},
        "Sprung disp.: ADA": {"sprung_disp": 0.84},
        "Sprung disp.: First": {"sprung_disp": 15.36},
        "Sprung disp.: No Overlap": {"sprung_disp": 4.45},
    },
}
READINGS = ("final model's", "search's")


def ratios(config: str, cases: tuple[str, ...] | None = None) -> dict[str, torch.Tensor]:
    """Our validation over the dissertation's for the cells of ``config`` in
    :data:`VALIDATION` (or only ``cases``), run as the runner runs them.

    Returns:
        ``{case: (2, C)}``: the ratios of the ``C`` sensors, read as the final model's
        (row 0) and as the search's (row 1).
    """
    table = VALIDATION[config]
    unknown = sorted(set(cases or ()) - set(table))
    if unknown:
        raise ValueError(f"no dissertation validation for {unknown} of {config}")
    runs = load_config(config)["runs"]
    found = {}
    for case in cases or tuple(table):
        out = run_case(runs[case])
        theirs = table[case]
        final = [out["mffe"]["val"][s] for s in theirs]
        search = [out["best"]["val_mffe"][s] for s in theirs]
        found[case] = torch.tensor([final, search], dtype=torch.float64) / torch.tensor(
            list(theirs.values()), dtype=torch.float64
        )
        print(
            f"  {case} ({' / '.join(theirs)}): dissertation {percents(theirs.values())}; ours "
            f"{percents(final)} final, {percents(search)} search; times "
            f"{percents(found[case][0])} and {percents(found[case][1])}",
            flush=True,
        )
    return found


def summary(found: dict[str, torch.Tensor]) -> dict[str, tuple[float, float, float, int]]:
    """Per reading: the least and largest ratio, their geometric mean and the count within
    1.5 times either way."""
    every = torch.cat([r for r in found.values()], dim=1)
    out = {}
    for reading, row in zip(READINGS, every):
        within = int(((row >= 1 / 1.5) & (row <= 1.5)).sum())
        gm = math.exp(float(row.log().mean()))
        out[reading] = (float(row.min()), float(row.max()), gm, within)
    return out


def main(configs: list[str]) -> dict[str, dict[str, torch.Tensor]]:
    found, every = {}, {}
    for config in configs or list(VALIDATION):
        print(f"{config}:")
        found[config] = ratios(config)
        every.update({(config, case): r for case, r in found[config].items()})
        _print_summary(config, found[config])
    if len(found) > 1:
        _print_summary("every table", every)
    return found


def _print_summary(label: str, found: dict) -> None:
    cells = sum(r.shape[1] for r in found.values())
    parts = [
        f"{reading} {lo:.2f}-{hi:.2f}, geometric mean {gm:.2f}, {n} within 1.5 times"
        for reading, (lo, hi, gm, n) in summary(found).items()
    ]
    print(f"{label}, {cells} cells: " + "; ".join(parts), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
