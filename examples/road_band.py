"""Strided ADA against the test road's upper frequency: an isolating experiment of docs/results.md.

The linear stride study at 250 Hz (``configs/ada_stride.yaml`` with ``rig.fs: 250``, the side
run of docs/results.md) chose the cells below. Each is refit on training + validation as the
runner does, then scored on the study's own road with its spatial band cut lower, every
other setting unchanged (2.5 cycles/m, 25 Hz at 10 m/s, gives the side run's test rows).
Table 5.2's road parameters are not in the text; section 6.2 says only that its road lacks
the higher frequencies of the APRBS. A strided ADA map is periodically time-varying, so road
content near multiples of the window rate folds down to where the car responds.

Run: ``python examples/road_band.py`` (about 2 minutes on 2 cores).
"""

from __future__ import annotations

import copy
import warnings

import torch
import yaml

from torchrr import ReconstructionPath
from torchrr.experiments import validate
from torchrr.experiments.runner import build_systems, simulate_sets
from torchrr.nn import SBTR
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


def main(
    cells: tuple[tuple[str, int, int, int], ...] = CELLS, bands: tuple[float, ...] = BANDS
) -> dict[tuple[str, float], dict[str, float]]:
    """Print and return the test output MFFE of every cell on every road band.

    Returns:
        ``{(case, band): {"sprung_acc": ..., "spring_defl": ...}}``.
    """
    torch.set_num_threads(2)
    warnings.simplefilter("ignore")
    results = {}
    with open("configs/ada_stride.yaml") as f:
        raw = yaml.safe_load(f)
    raw["rig"]["fs"] = FS
    study = validate(raw)
    dead = 6.0 + 2.0 / FS  # "auto": the longest window of the grid plus two samples
    for case, size, stride, latent in cells:
        run = dict(study["runs"][case])
        systems = build_systems(run)
        sets = simulate_sets(run, systems, dead, 0, 0)
        train, val = sets["train"], sets["val"]
        regressor = SBTR(decomposition="structured", rtol=1e-5)
        path = ReconstructionPath(size, regressor, stride=stride)
        model = path.fit([train["u"], val["u"]], [train["z"], val["z"]]).reconstructor(latent)
        scores = []
        for band in bands:
            cut = copy.deepcopy(run)
            cut["signals"]["test"] = dict(cut["signals"]["test"], band=[0.01, band])
            test = simulate_sets(cut, systems, dead, 0, 0)["test"]
            out = evaluate(systems.lab, model, test["u"], test["z"], mask=test["mask"])["output"]
            results[case, band] = out
            hz = band * cut["signals"]["test"]["speed"]
            scores.append(f"{hz:g} Hz {out['sprung_acc']:.2f} / {out['spring_defl']:.2f}")
        ms = 1000.0 * stride / FS
        print(f"{case} ({ms:g} ms), test z_A'' / dz [%]: " + " | ".join(scores), flush=True)
    return results


if __name__ == "__main__":
    main()
