"""Strided ADA against the test road's upper frequency: an isolating experiment of docs/results.md.

The linear stride study at 250 Hz (``configs/ada_stride.yaml`` with ``rig.fs: 250``, the side
run of docs/results.md) chose the cells below. Each is refit on training + validation as the
runner does, then scored on the study's own road with its spatial band cut lower, every
other setting unchanged (2.5 cycles/m, 25 Hz at 10 m/s, gives the side run's test rows).
Table 5.2's road parameters are not in the text; section 6.2 says only that its road lacks
the higher frequencies of the APRBS. A strided ADA map is periodically time-varying, so road
content near multiples of the window rate folds down to where the car responds.

A second block, ``linear``, scores the stride-1 linear cells whose test z̈_A is about half
the dissertation's at its rates on the same cut roads: the chapter-7 mismatch cells at 250 Hz
(``configs/mismatch.yaml --full``, T_w = 5.5 s; the test drive played on the lab rig), the
linear ADA-RR cell of ``configs/fir_comparison.yaml --full`` (Table 7.12) and the ADA cells
of the 250 Hz ``configs/max_overlap.yaml`` side run and of its 1 kHz ``--full`` run
(Table 5.11). A third, ``merges``, scores
the merges other than ADA: the 50 Hz ``configs/max_overlap.yaml`` cells and the 1 kHz
``configs/merge_methods.yaml --full`` cells (Tables 5.8 and 5.11). A fourth,
``merges_roads``, scores the 50 Hz merge cells on roads changed otherwise: the lower band
edge, the speed and the length. A fifth, ``merges_waviness``, scores the 50 Hz merge cells,
the strided 1 kHz Middle and Average and the 50 Hz ADA cell on roads of another spectral
exponent (eq. 4.1's n, 1.5 to 3).

Run: ``python examples/road_band.py`` (about 17 minutes on 2 cores), or name blocks:
``python examples/road_band.py linear``.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import torch
import yaml
from _blocks import run_blocks

from torchrr import ReconstructionPath
from torchrr.experiments import load_config, validate
from torchrr.experiments.runner import build_systems, simulate_sets
from torchrr.nn import SBTR, Ridge
from torchrr.nn.regressors import LatentPath
from torchrr.scoring import evaluate

FS = 250.0
BANDS = (2.5, 1.5, 1.0, 0.5)  # upper spatial frequency [cycles/m]; x 10 m/s gives Hz
GRAM_RIDGE = Ridge(decomposition="gram")
STRUCTURED_SBTR = SBTR(decomposition="structured", rtol=1e-5)


def _scan(run, systems, model, dead: float, roads: list[dict]) -> list[dict[str, float]]:
    """Test output MFFE of ``model`` on the run's road with each set of changes (``band``,
    ``speed``, ``duration`` of ``signals.test``), played on the lab rig."""
    scores = []
    for changes in roads:
        cut = copy.deepcopy(run)
        cut["signals"]["test"] = dict(cut["signals"]["test"], **changes)
        test = simulate_sets(cut, systems, dead, 0, 0)["test"]
        scores.append(
            evaluate(systems.lab, model, test["u"], test["z"], mask=test["mask"])["output"]
        )
    return scores


def _report(label: str, speed: float, scores, bands, results: dict, name: str) -> None:
    text = []
    for band, out in zip(bands, scores):
        results[name, band] = out
        hz = band * speed
        text.append(f"{hz:g} Hz {out['sprung_acc']:.2f} / {out['spring_defl']:.2f}")
    print(f"{label}, test z_A'' / dz [%]: " + " | ".join(text), flush=True)


class Cell(NamedTuple):
    """A chosen cell of a study: refit as the runner does, then scored on the cut roads."""

    config: str
    case: str
    rate: float | None  # None: the config's --full section; a rate: its default at that rate
    longest: float  # the grid's longest window [s]: the dead time is that plus two samples
    size: int  # window samples
    regressor: torch.nn.Module
    value: float  # latent variables or alpha
    refit: bool = True  # on train + val (the runner's default), else on train alone
    stride: int = 1


# The cells of the 250 Hz side run of configs/ada_stride.yaml (strides of 4 to 64 ms).
CELLS = tuple(
    Cell("configs/ada_stride.yaml", case, FS, 6.0, size, STRUCTURED_SBTR, latent, stride=step)
    for case, size, step, latent in (
        ("linear s=1", 1500, 1, 1500),
        ("linear s=4", 1500, 4, 649),
        ("linear s=8", 1500, 8, 553),
        ("linear s=16", 910, 16, 243),
    )
)
# The stride-1 linear cells whose test z_A'' is about half the dissertation's at its rates.
LINEAR_CELLS = (
    Cell("configs/mismatch.yaml", "linear m=0 Lab. SBTR", None, 5.5, 1375, SBTR(), 1305),
    Cell("configs/mismatch.yaml", "linear m=5 Lab. SBTR", None, 5.5, 1375, SBTR(), 1269),
    Cell("configs/mismatch.yaml", "linear m=5 Real. SBTR", None, 5.5, 1375, SBTR(), 1023, False),
    Cell("configs/mismatch.yaml", "linear m=20 Lab. SBTR", None, 5.5, 1375, SBTR(), 1375),
    Cell("configs/mismatch.yaml", "linear m=20 Real. SBTR", None, 5.5, 1375, SBTR(), 811, False),
    Cell("configs/fir_comparison.yaml", "linear ADA-RR", None, 12.0, 2818, GRAM_RIDGE, 1.69e-8),
    Cell("configs/max_overlap.yaml", "ADA", FS, 6.0, 1377, STRUCTURED_SBTR, 1342),
    Cell("configs/max_overlap.yaml", "ADA", None, 6.0, 5508, STRUCTURED_SBTR, 1656),
)
# The merges other than ADA (Tables 5.7-5.11): the 50 Hz max-overlap cells and the
# merge_methods --full cells at 1 kHz (strided: gamma < 1).
MERGE_CELLS = (
    Cell("configs/max_overlap.yaml", "First", 50.0, 6.0, 174, SBTR(), 174),
    Cell("configs/max_overlap.yaml", "Middle", 50.0, 6.0, 300, SBTR(), 300),
    Cell("configs/max_overlap.yaml", "Last", 50.0, 6.0, 216, SBTR(), 206),
    Cell("configs/max_overlap.yaml", "Average", 50.0, 6.0, 300, SBTR(), 300),
    Cell("configs/merge_methods.yaml", "First", None, 6.0, 1083, SBTR(), 18, stride=801),
    Cell("configs/merge_methods.yaml", "Middle", None, 6.0, 4279, SBTR(), 302, stride=43),
    Cell("configs/merge_methods.yaml", "Last", None, 6.0, 1083, SBTR(), 18, stride=801),
    Cell("configs/merge_methods.yaml", "Average", None, 6.0, 4279, SBTR(), 302, stride=43),
)

# The ADA cell of the same 50 Hz max-overlap run.
ADA_50HZ = Cell("configs/max_overlap.yaml", "ADA", 50.0, 6.0, 258, SBTR(), 258)


class FittedCell(NamedTuple):
    """A :class:`Cell` refit as the runner does, with what scoring it needs."""

    name: str  # "<config stem> <case>"
    run: dict
    systems: object
    model: torch.nn.Module
    dead: float  # dead time [s] of the padded sets
    sets: dict  # the run's simulated sets, as simulate_sets returns them
    path: ReconstructionPath  # the fitted path: other grid values without refitting


def config_at_rate(
    config: str, rate: float | None = None, edit: Callable[[dict], None] | None = None
) -> dict:
    """The default config (not its ``full:`` section) validated with the rig at ``rate``
    (a side run's set-up; ``None``: the config's own) after ``edit`` changed its raw
    mapping in place."""
    with open(config) as f:
        spec = yaml.safe_load(f)
    if rate is not None:
        spec["rig"]["fs"] = rate
    if edit is not None:
        edit(spec)
    return validate(spec)


def fit_cell(
    cell: Cell, edit: Callable[[dict], None] | None = None, signal_seed_offset: int = 0
) -> FittedCell:
    """Refit ``cell`` on training (+ validation) as the runner does, from its config.

    Args:
        cell: the cell.
        edit: changes the config's raw mapping in place before it is validated (a side run
            with one setting changed); for cells with a ``rate`` only.
        signal_seed_offset: added to every record's drive seed, as ``run_case``'s own
            argument: a redraw of all three records that its search chose the cell on.
    """
    if edit is not None and cell.rate is None:
        raise ValueError("edit applies to the default config at a rate; give the cell a rate")
    if cell.rate is None:
        raw = load_config(cell.config, full=True)
    else:
        raw = config_at_rate(cell.config, cell.rate, edit)
    run = dict(raw["runs"][cell.case])
    fs = float(run["rig"]["fs"])
    systems = build_systems(run)
    dead = cell.longest + 2.0 / fs  # "auto": the grid's longest window plus two samples
    sets = simulate_sets(run, systems, dead, 0, signal_seed_offset)
    train, val = sets["train"], sets["val"]
    u_fit = [train["u"], val["u"]] if cell.refit else [train["u"]]
    z_fit = [train["z"], val["z"]] if cell.refit else [train["z"]]
    merge = run["grid"]["merges"][0]
    regressor = copy.deepcopy(cell.regressor)
    path = ReconstructionPath(cell.size, regressor, stride=cell.stride, merge=merge)
    path.fit(u_fit, z_fit)
    model = reconstructor_at(path, cell.value)
    name = f"{Path(cell.config).stem} {cell.case}"
    return FittedCell(name, run, systems, model, dead, sets, path)


def reconstructor_at(path: ReconstructionPath, value: float) -> torch.nn.Module:
    """``path``'s reconstructor at grid value ``value``, a latent count clamped to the
    path's own: a redraw's rank cutoff can keep fewer latent variables than a cell's L, and
    the runner's refit clamps to them (``torchrr.selection.refit_best``). A ridge alpha is
    never clamped."""
    if isinstance(path.path, LatentPath) and value > path.path.max_components_:
        value = path.path.max_components_
    return path.reconstructor(value)


def cells_on_bands(
    cells: tuple[Cell, ...], bands: tuple[float, ...] = BANDS
) -> dict[tuple[str, float], dict[str, float]]:
    """Print and return the test output MFFE of each cell on every road band.

    Returns:
        ``{("<config stem> <case>", band): {"sprung_acc": ..., "spring_defl": ...}}``.
    """
    results = {}
    for cell in cells:
        fitted = fit_cell(cell)
        roads = [{"band": [0.01, band]} for band in bands]
        scores = _scan(fitted.run, fitted.systems, fitted.model, fitted.dead, roads)
        fs = float(fitted.run["rig"]["fs"])
        ms = 1000.0 * cell.stride / fs
        label = f"{fitted.name} ({fs:g} Hz, stride {cell.stride}: {ms:g} ms)"
        speed = fitted.run["signals"]["test"]["speed"]
        _report(label, speed, scores, bands, results, fitted.name)
    return results


def stride(
    cells: tuple[Cell, ...] = CELLS, bands: tuple[float, ...] = BANDS
) -> dict[tuple[str, float], dict[str, float]]:
    """The strided ADA cells on every road band (:data:`CELLS`)."""
    return cells_on_bands(cells, bands)


def linear() -> dict[tuple[str, float], dict[str, float]]:
    """The stride-1 linear cells on every road band (:data:`LINEAR_CELLS`)."""
    return cells_on_bands(LINEAR_CELLS)


def merges() -> dict[tuple[str, float], dict[str, float]]:
    """The merges other than ADA on every road band (:data:`MERGE_CELLS`)."""
    return cells_on_bands(MERGE_CELLS)


# Changes of the 50 Hz test road other than its upper band: the lower band edge (0.01
# cycles/m is 0.1 Hz at 10 m/s), the speed (the upper edge kept at 25 Hz) and the length.
OTHER_ROADS = {
    "as run": {},
    "from 0.3 Hz": {"band": [0.03, 2.5]},
    "from 0.5 Hz": {"band": [0.05, 2.5]},
    "from 1 Hz": {"band": [0.1, 2.5]},
    "from 2 Hz": {"band": [0.2, 2.5]},
    "5 m/s": {"speed": 5.0, "band": [0.01, 5.0]},
    "20 m/s": {"speed": 20.0, "band": [0.01, 1.25]},
    "30 s": {"duration": 30.0},
}


def merges_roads(
    cells: tuple[Cell, ...] | None = None, roads: dict[str, dict] | None = None
) -> dict[tuple[str, str], dict[str, float]]:
    """The 50 Hz merge cells on the roads of :data:`OTHER_ROADS`.

    Returns:
        ``{("<config stem> <case>", road): {"sprung_acc": ..., "spring_defl": ...}}``.
    """
    cells = tuple(c for c in MERGE_CELLS if c.rate == 50.0) if cells is None else cells
    roads = OTHER_ROADS if roads is None else roads
    results = {}
    for cell in cells:
        fitted = fit_cell(cell)
        scores = _scan(fitted.run, fitted.systems, fitted.model, fitted.dead, list(roads.values()))
        text = []
        for road, out in zip(roads, scores):
            results[fitted.name, road] = out
            text.append(f"{road} {out['sprung_acc']:.2f} / {out['spring_defl']:.2f}")
        print(f"{fitted.name}, test z_A'' / dz [%]: " + " | ".join(text), flush=True)
    return results


# The road's spectral exponent w (eq. 4.1's n; ISO 8608 uses 2): the block merges of
# Table 5.11 at 50 Hz and the strided Middle and Average of Table 5.8 at 1 kHz, with the
# 50 Hz ADA cell as the control whose road content w does move.
WAVINESS_ROADS = {
    "w 1.5": {"waviness": 1.5},
    "w 2 (as run)": {},
    "w 2.5": {"waviness": 2.5},
    "w 3": {"waviness": 3.0},
}
WAVINESS_CELLS = (
    *(c for c in MERGE_CELLS if c.rate == 50.0 or c.case in ("Middle", "Average")),
    ADA_50HZ,
)


def merges_waviness() -> dict[tuple[str, str], dict[str, float]]:
    """:data:`WAVINESS_CELLS` on the roads of :data:`WAVINESS_ROADS`."""
    return merges_roads(WAVINESS_CELLS, WAVINESS_ROADS)


BLOCKS = {
    "stride": stride,
    "linear": linear,
    "merges": merges,
    "merges_roads": merges_roads,
    "merges_waviness": merges_waviness,
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
