"""Test error against the test road's amplitude: the isolating experiment of docs/results.md.

The two studies run at the dissertation's scale (``configs/fir_comparison.yaml --full``,
nonlinear ADA-RR at 350 Hz; ``configs/max_overlap_nonlinear.yaml`` at 1 kHz) chose the cells
below. Each cell is refit as the runner does (on training + validation; on the lab training
set alone for the mismatch study's "Real." cells), then scored on the study's own test road
scaled by k, every other setting unchanged (k = 1 gives the studies' test rows). Our ISO 8608
class C road deflects the spring by about a sixth of the Table 5.1 APRBS the maps are fitted
on; the cubic spring acts far less there.

A third block repeats the 1 kHz cell on the linear car (fitted on the training record
alone), on which the amplitude cannot matter. Then the nonlinear FIR cells of the FIR study,
three cells of the 250 Hz stride study (``configs/ada_stride_nonlinear.yaml``, strides of 4,
16 and 64 ms) and the nonlinear stride cells at 1 kHz (``stride_1khz``: two side runs' cells at
8 and 16 ms, and the cells ``ada_stride_nonlinear --full`` chose at 8 to 64 ms;
``stride_2ms_1khz``: its 2 ms case's cell from a side run on three windows, also split by its
guessed offsets and ramps as ``window_offsets.py`` splits), the chapter-7 cells
of ``configs/noise.yaml --full`` (350 Hz, the test targets recorded with the same noise, eta %
of the scaled signal) and ``configs/mismatch.yaml --full`` (350 Hz, test targets from the
real-world system, the drive played on the lab rig), and the cells of the illustrative case
at 350 Hz (noise, mismatch and the real-world validation together): ADA-RR's on 12 window
lengths, and all four cases' on the full 50-window grid.

Run: ``python examples/road_amplitude.py`` (about 45 minutes on 2 cores), or name blocks:
``python examples/road_amplitude.py noise mismatch``.
"""

from __future__ import annotations

import sys

from _blocks import run_blocks
from road_band import STRUCTURED_SBTR, Cell, fit_cell
from window_offsets import (
    ALL_SETS,
    NONLINEAR_STRIDE_1KHZ_CELLS,
    NONLINEAR_STRIDE_2MS_SIDE_CELL,
    NONLINEAR_STRIDE_FULL_CELLS,
    split_scores,
)

from torchrr import ReconstructionPath
from torchrr.experiments import load_config
from torchrr.experiments.runner import build_systems, record_set, simulate_sets
from torchrr.nn import PCR, SBTR, FIRDifferenceTriangular, FIRRidge, FIRTriangular, Ridge
from torchrr.scoring import evaluate

SCALES = (1.0, 2.0, 4.0, 7.0)


def scored(
    config, case, dead, size, regressor, value, *, stride=1, full=False, linear=None, refit=True
):
    cfg = load_config(config, full=full)
    run = dict(cfg["runs"][case])
    if linear is not None:
        run["rig"] = dict(run["rig"], linear=linear)
    systems = build_systems(run)
    sets = simulate_sets(run, systems, dead, 0, 0)
    train, val, test = sets["train"], sets["val"], sets["test"]
    u_fit = [train["u"], val["u"]] if refit else train["u"]
    z_fit = [train["z"], val["z"]] if refit else train["z"]
    path = ReconstructionPath(size, regressor, stride=stride).fit(u_fit, z_fit)
    model = path.reconstructor(value)
    fit = "train+val" if refit else "train"
    print(f"{case} (linear car: {run['rig']['linear']}), stride {stride}, {fit} fit")
    _scales(run, systems, model, train, test)


def _scales(run, systems, model, train, test) -> None:
    """Print the test output MFFE of ``model`` on the run's road scaled by each of SCALES."""
    deflection = float(train["z"][0, 1].abs().max())
    print(f"  training APRBS: max |spring_defl| {deflection:.3f} m")
    for k in SCALES:
        u = k * test["u"]
        z, _ = record_set(run, systems, "test", u)  # as the study records its test targets
        res = evaluate(systems.lab, model, u, z, mask=test["mask"])
        out = res["output"]
        print(
            f"  road x{k:g} (max |spring_defl| {float(z[0, 1][test['mask']].abs().max()):.3f} m):"
            f" u {res['input']['u']:.2f}, sprung_acc {out['sprung_acc']:.2f}, "
            f"spring_defl {out['spring_defl']:.2f} %",
            flush=True,
        )


def chapter5_and_7_fir() -> None:
    fir, overlap = "configs/fir_comparison.yaml", "configs/max_overlap_nonlinear.yaml"
    ridge = Ridge(decomposition="gram")
    scored(fir, "nonlinear ADA-RR", 12.0 + 2 / 350.0, 2245, ridge, 0.008141, full=True)
    pcr = PCR(decomposition="structured", rtol=1e-5)
    scored(overlap, "nonlinear stride 1", 4.002, 1888, pcr, 549)
    scored(overlap, "nonlinear stride 1", 4.002, 1888, pcr, 549, linear=True, refit=False)


def fir() -> None:
    # The nonlinear FIR cells of configs/fir_comparison.yaml --full (Table 7.12) at 350 Hz.
    config, dead = "configs/fir_comparison.yaml", 12.0 + 2 / 350.0
    ridge = FIRRidge(decomposition="structured")
    triangular = FIRTriangular(decomposition="structured")
    difference = FIRDifferenceTriangular(decomposition="structured")
    scored(config, "nonlinear FIR-DT", dead, 1820, difference, 25.9, full=True)
    scored(config, "nonlinear FIR-RR", dead, 1650, ridge, 0.924, full=True)
    scored(config, "nonlinear FIR-T", dead, 1565, triangular, 0.0757, full=True)


def stride() -> None:
    # The 250 Hz stride study (configs/ada_stride_nonlinear.yaml): strides of 4, 16, 64 ms.
    config, dead = "configs/ada_stride_nonlinear.yaml", 6.0 + 2 / 250.0
    scored(config, "nonlinear s=4 ms", dead, 1167, SBTR(), 1167)
    scored(config, "nonlinear s=16 ms", dead, 1167, SBTR(), 928, stride=4)
    scored(config, "nonlinear s=64 ms", dead, 500, SBTR(), 295, stride=16)


def stride_1khz() -> None:
    # The nonlinear stride cells at 1 kHz of docs/results.md ("ADA stride", nonlinear car):
    # 16 ms from the side run of this config's default signals with the rig at 1 kHz (T_w =
    # 4.67 s alone, structured SBTR), 8 ms from its --full section on that window (SVD), then
    # the cells that the --full section chose at 8 to 64 ms (the whole grid), refit and
    # fitted on the training record alone.
    cells = (
        Cell(
            "configs/ada_stride_nonlinear.yaml",
            "nonlinear s=16 ms",
            1000.0,
            4.67,
            4670,
            STRUCTURED_SBTR,
            1860,
            stride=16,
        ),
        *(cell for cell in NONLINEAR_STRIDE_1KHZ_CELLS if cell.case == "nonlinear s=8 ms"),
        *NONLINEAR_STRIDE_FULL_CELLS,
        *(cell._replace(refit=False) for cell in NONLINEAR_STRIDE_FULL_CELLS),  # the search's
    )
    for cell in cells:
        fitted = fit_cell(cell)
        fs = float(fitted.run["rig"]["fs"])
        fit = "train+val" if cell.refit else "train"
        print(f"{fitted.name} ({fs:g} Hz, stride {cell.stride}, L {cell.value:g}), {fit} fit")
        _scales(fitted.run, fitted.systems, fitted.model, fitted.sets["train"], fitted.sets["test"])


def stride_2ms_1khz() -> dict:
    """The 2 ms cell of the ``ada_stride_nonlinear --full`` side run
    (:data:`window_offsets.NONLINEAR_STRIDE_2MS_SIDE_CELL`), fitted once, split by its
    guessed offsets and ramps on all three records (``window_offsets.split_scores``) and
    scored on the road scaled by k (about 13 minutes and 10 GB)."""
    cell = NONLINEAR_STRIDE_2MS_SIDE_CELL
    fitted = fit_cell(cell)
    found = split_scores(cell, sets=ALL_SETS, fitted=fitted)
    print(f"{fitted.name} (stride {cell.stride}, L {cell.value:g}), train+val fit")
    _scales(fitted.run, fitted.systems, fitted.model, fitted.sets["train"], fitted.sets["test"])
    return found


def noise() -> None:
    # configs/noise.yaml --full, eta = 2 %, repeat 0 (Table 7.4): T_w = 5.5 s at 350 Hz.
    config, dead = "configs/noise.yaml", 5.5 + 2 / 350.0
    sbtr, ridge = SBTR(decomposition="structured"), Ridge(decomposition="structured")
    scored(config, "nonlinear eta=2 SBTR", dead, 1925, sbtr, 1826, full=True)
    scored(config, "nonlinear eta=2 RR", dead, 1925, ridge, 4.174249675124186e-06, full=True)
    scored(config, "nonlinear eta=5 SBTR", dead, 1925, sbtr, 1925, full=True)
    scored(config, "nonlinear eta=5 RR", dead, 1925, ridge, 1.2639457231162476, full=True)
    scored(config, "nonlinear eta=20 SBTR", dead, 1925, sbtr, 1086, full=True)
    scored(config, "nonlinear eta=20 RR", dead, 1925, ridge, 3.744277740094345, full=True)


def mismatch() -> None:
    # configs/mismatch.yaml --full (Table 7.9): T_w = 5.5 s at 350 Hz. "Real." cases refit on
    # the lab training set alone, as the runner does (refit: train).
    config, dead = "configs/mismatch.yaml", 5.5 + 2 / 350.0
    sbtr, ridge = SBTR(decomposition="structured"), Ridge(decomposition="structured")
    real = {"full": True, "refit": False}
    scored(config, "nonlinear m=0 Lab. SBTR", dead, 1925, sbtr, 1925, full=True)
    scored(config, "nonlinear m=5 Lab. SBTR", dead, 1925, sbtr, 1925, full=True)
    scored(config, "nonlinear m=5 Real. SBTR", dead, 1925, sbtr, 1925, **real)
    scored(config, "nonlinear m=20 Lab. SBTR", dead, 1925, sbtr, 1925, full=True)
    scored(config, "nonlinear m=20 Real. SBTR", dead, 1925, sbtr, 889, **real)
    scored(config, "nonlinear m=5 Real. RR", dead, 1925, ridge, 8.268547315247966, **real)
    scored(config, "nonlinear m=20 Real. RR", dead, 1925, ridge, 48.932470424482176, **real)
    # The constants that the mean of both sensors' validation MFFEs picks from the same grids.
    scored(config, "nonlinear m=5 Real. RR", dead, 1925, ridge, 3.5221396851648994e-08, **real)
    scored(config, "nonlinear m=20 Real. RR", dead, 1925, ridge, 20.37578365351216, **real)


def illustrative() -> None:
    # configs/illustrative_case.yaml at 350 Hz (its full settings): ADA-RR's cell of
    # docs/results.md's side run over 12 window lengths (2 s), then every case's cell on the
    # full 50-window grid. Validation is real-world: refit on train.
    config, dead = "configs/illustrative_case.yaml", 12.0 + 2 / 350.0
    cells = (
        ("ADA-RR", 700, Ridge(decomposition="gram"), 32.736612627442646),
        ("ADA-RR", 290, Ridge(decomposition="gram"), 18.147269186394144),
        ("FIR-RR", 630, FIRRidge(decomposition="structured"), 1.22e-07),
        ("FIR-T", 885, FIRTriangular(decomposition="structured"), 4.89),
        ("FIR-DT", 630, FIRDifferenceTriangular(decomposition="structured"), 25.9),
    )
    for case, size, regressor, alpha in cells:
        scored(config, case, dead, size, regressor, alpha, full=True, refit=False)


BLOCKS = {
    "chapter5_and_7_fir": chapter5_and_7_fir,
    "fir": fir,
    "stride": stride,
    "stride_1khz": stride_1khz,
    "stride_2ms_1khz": stride_2ms_1khz,
    "noise": noise,
    "mismatch": mismatch,
    "illustrative": illustrative,
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
