"""Named blocks for the isolating-experiment scripts (`python examples/<script>.py [block ...]`)."""

from __future__ import annotations

import csv
import math
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import torch


def run_blocks(blocks: Mapping[str, Callable[[], object]], names: list[str]) -> None:
    """Run the named blocks (all when ``names`` is empty) on two threads, warnings off.

    Raises:
        SystemExit: for an unknown name, before anything is computed.
    """
    unknown = sorted(set(names) - set(blocks))
    if unknown:
        raise SystemExit(f"unknown block(s) {unknown}; choose from {sorted(blocks)}")
    torch.set_num_threads(2)
    warnings.simplefilter("ignore")
    for name in names or blocks:
        blocks[name]()


def percents(values: Iterable[float], spec: str = ".2f") -> str:
    """Per-output MFFEs as ``"a / b"``, for the scripts' printed rows."""
    return " / ".join(format(v, spec) for v in values)


def first_reach(xs: Iterable[float], ys: Iterable[float], level: float = 1.0) -> float | None:
    """First x at which y falls to ``level``, linearly interpolated between grid points
    (how Tables 6.2 and 6.4 read f_1% and t_1%); ``None`` when y never gets there."""
    pairs = sorted(zip(xs, ys))
    for i, (x, y) in enumerate(pairs):
        if y <= level:
            if i == 0:
                return x
            x0, y0 = pairs[i - 1]
            return x0 + (x - x0) * (y0 - level) / (y0 - y)
    return None


def best_per_window(grid_csv: Path, column: str = "val_spring_defl") -> dict[float, float]:
    """A study's ``grid_<case>.csv`` read as {T_w [s]: lowest ``column`` over its other
    hyper-parameters}, the MFFE-against-window curve of Figs. 6.6 and 6.8."""
    best: dict[float, float] = {}
    with grid_csv.open() as fh:
        for row in csv.DictReader(fh):
            t = float(row["window_length_s"])
            best[t] = min(best.get(t, math.inf), float(row[column]))
    return best
