"""Named blocks for the isolating-experiment scripts (`python examples/<script>.py [block ...]`)."""

from __future__ import annotations

import csv
import math
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np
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


def print_draws(
    label: str, sensors: str, scores: torch.Tensor, table: str, reference: torch.Tensor, near: float
) -> None:
    """Redraws' validation then test output MFFE [%] ``scores`` ``(draws, 2 C)`` beside a
    table's ``reference`` ``(2 C,)``: medians, where the table lies among the draws, its
    road-to-validation gap among theirs, the draws within 1.5 times on every column, the
    draws whose validation is within ``near`` times the table's, and a log-log fit of test
    on validation per sensor."""
    c = scores.shape[1] // 2
    val, test = scores[:, :c], scores[:, c:]
    print(
        f"{label}, {len(scores)} draws, {sensors} [%]: median val "
        f"{percents(val.median(0).values)}, test {percents(test.median(0).values)}; {table} "
        f"val {percents(reference[:c])}, test {percents(reference[c:])}, at percentile "
        f"{percents(100 * (scores <= reference).double().mean(0), '.0f')} of ours"
    )
    # A test of which validation the table lists that needs no matching of draws on their
    # level: where its road-to-validation gap lies among the draws'.
    gap, table_gap = test / val, reference[c:] / reference[:c]
    print(
        f"  test / val, median of the draws: {percents(gap.median(0).values)}; "
        f"{table}: {percents(table_gap)}, at percentile "
        f"{percents(100 * (gap <= table_gap).double().mean(0), '.0f')} of ours"
    )
    within = int((scores <= 1.5 * reference).all(1).sum())
    print(f"  {within} of {len(scores)} draws within 1.5 times {table} on validation and road")
    chosen = (val <= near * reference[:c]).all(1)
    if chosen.any():
        median = test[chosen].median(0).values
        print(
            f"  {int(chosen.sum())} draws with val within {near:g} times {table}'s: test "
            f"{percents(test[chosen].min(0).values)} to {percents(test[chosen].max(0).values)}, "
            f"median {percents(median)} ({percents(median / reference[c:])} times {table})"
        )
    logs = scores.log().numpy()
    for i, sensor in enumerate(sensors.split(" / ")):
        slope, icept = np.polyfit(logs[:, i], logs[:, c + i], 1)
        at = math.exp(icept + slope * math.log(float(reference[i])))
        r = np.corrcoef(logs[:, i], logs[:, c + i])[0, 1]
        print(
            f"  {sensor}: log test = {slope:.2f} log val + c (r = {r:.2f}); at {table}'s "
            f"val {at:.2f} % ({at / float(reference[c + i]):.2f} times its test)"
        )
