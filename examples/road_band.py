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
linear ADA-RR cell of ``configs/fir_comparison.yaml --full`` (Table 7.12) and the ADA cell
of the 250 Hz ``configs/max_overlap.yaml`` side run (Table 5.11).

Run: ``python examples/road_band.py`` (about 9 minutes on 2 cores), or name blocks:
``python examples/road_band.py linear``.
"""

from __future__ import annotations

import copy
import sys

import yaml
from _blocks import run_blocks

from torchrr import ReconstructionPath
from torchrr.experiments import load_config, validate
from torchrr.experiments.runner import build_systems, simulate_sets
from torchrr.nn import SBTR, Ridge
from torchrr.scoring import evaluate

FS = 250.0
BANDS = (2.5, 1.5, 1.0, 0.5)  # upper spatial frequency [cycles/m]; x 10 m/s gives Hz
# (case, window samples, stride samples, latent variables) chosen by the 250 Hz side run.
CELLS = (
    ("linear s=1", 1500, 1, 1500),
    ("linear s=4", 1500, 4, 649),
    ("linear s=8", 1500, 8, 553),
    ("linear s=16", 910, 16, 243),
)


def stride(
    cells: tuple[tuple[str, int, int, int], ...] = CELLS, bands: tuple[float, ...] = BANDS
) -> dict[tuple[str, float], dict[str, float]]:
    """Print and return the test output MFFE of every strided cell on every road band.

    Returns:
        ``{(case, band): {"sprung_acc": ..., "spring_defl": ...}}``.
    """
    results = {}
    with open("configs/ada_stride.yaml") as f:
        raw = yaml.safe_load(f)
    raw["rig"]["fs"] = FS
    study = validate(raw)
    dead = 6.0 + 2.0 / FS  # "auto": the longest window of the grid plus two samples
    for case, size, step, latent in cells:
        run = dict(study["runs"][case])
        systems = build_systems(run)
        sets = simulate_sets(run, systems, dead, 0, 0)
        train, val = sets["train"], sets["val"]
        regressor = SBTR(decomposition="structured", rtol=1e-5)
        path = ReconstructionPath(size, regressor, stride=step)
        model = path.fit([train["u"], val["u"]], [train["z"], val["z"]]).reconstructor(latent)
        _report(
            f"{case} ({1000.0 * step / FS:g} ms)",
            run,
            _scan(run, systems, model, dead, bands),
            bands,
            results,
            case,
        )
    return results


def _scan(run, systems, model, dead: float, bands: tuple[float, ...]) -> list[dict[str, float]]:
    """Test output MFFE of ``model`` on the run's road cut at each band, played on the lab rig."""
    scores = []
    for band in bands:
        cut = copy.deepcopy(run)
        cut["signals"]["test"] = dict(cut["signals"]["test"], band=[0.01, band])
        test = simulate_sets(cut, systems, dead, 0, 0)["test"]
        scores.append(
            evaluate(systems.lab, model, test["u"], test["z"], mask=test["mask"])["output"]
        )
    return scores


def _report(label: str, run, scores, bands, results: dict, case: str) -> None:
    text = []
    for band, out in zip(bands, scores):
        results[case, band] = out
        hz = band * run["signals"]["test"]["speed"]
        text.append(f"{hz:g} Hz {out['sprung_acc']:.2f} / {out['spring_defl']:.2f}")
    print(f"{label}, test z_A'' / dz [%]: " + " | ".join(text), flush=True)


# (config, case, rate override, window length [s], window samples, regressor, chosen value,
# refit on train + val) of the stride-1 linear cells; rates as their --full or side runs.
LINEAR_CELLS = (
    ("configs/mismatch.yaml", "linear m=0 Lab. SBTR", None, 5.5, 1375, SBTR(), 1305, True),
    ("configs/mismatch.yaml", "linear m=5 Lab. SBTR", None, 5.5, 1375, SBTR(), 1269, True),
    ("configs/mismatch.yaml", "linear m=5 Real. SBTR", None, 5.5, 1375, SBTR(), 1023, False),
    ("configs/mismatch.yaml", "linear m=20 Lab. SBTR", None, 5.5, 1375, SBTR(), 1375, True),
    ("configs/mismatch.yaml", "linear m=20 Real. SBTR", None, 5.5, 1375, SBTR(), 811, False),
    (
        "configs/fir_comparison.yaml",
        "linear ADA-RR",
        None,
        12.0,
        2818,
        Ridge(decomposition="gram"),
        1.69e-8,
        True,
    ),
    (
        "configs/max_overlap.yaml",
        "ADA",
        FS,
        6.0,
        1377,
        SBTR(decomposition="structured", rtol=1e-5),
        1342,
        True,
    ),
)


def linear(
    cells: tuple = LINEAR_CELLS, bands: tuple[float, ...] = BANDS
) -> dict[tuple[str, float], dict[str, float]]:
    """Print and return the test output MFFE of the stride-1 linear cells on every road band.

    Returns:
        ``{(case, band): {"sprung_acc": ..., "spring_defl": ...}}``.
    """
    results = {}
    for config, case, rate, longest, size, regressor, value, refit in cells:
        raw = load_config(config, full=rate is None)
        if rate is not None:  # a side run at another rate: the default config at that rate
            with open(config) as f:
                spec = yaml.safe_load(f)
            spec["rig"]["fs"] = rate
            raw = validate(spec)
        run = dict(raw["runs"][case])
        fs = float(run["rig"]["fs"])
        systems = build_systems(run)
        dead = longest + 2.0 / fs  # "auto": the grid's longest window plus two samples
        sets = simulate_sets(run, systems, dead, 0, 0)
        train, val = sets["train"], sets["val"]
        u_fit = [train["u"], val["u"]] if refit else [train["u"]]
        z_fit = [train["z"], val["z"]] if refit else [train["z"]]
        path = ReconstructionPath(size, copy.deepcopy(regressor), stride=1)
        model = path.fit(u_fit, z_fit).reconstructor(value)
        scores = _scan(run, systems, model, dead, bands)
        _report(f"{case} ({fs:g} Hz)", run, scores, bands, results, case)
    return results


BLOCKS = {"stride": stride, "linear": linear}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
