"""Which noise the test score sees: the isolating experiment of Table 7.3's z̈_A rows.

``configs/noise.yaml --full`` scores each reconstruction against the noisy recorded test
targets it was reconstructed from (eq. 5.25 noise, section 7.2). A map that inverts the car
well enough also reproduces part of that recording's own noise, so the score can fall below
the noise floor. This script refits the cells the linear 250 Hz study chose (every repeat,
on training + validation as the runner does), reconstructs the drive from the same noisy
test recording, and scores the rig's response three ways, every other setting unchanged:

- against the same recording (the study's test row),
- against the clean targets,
- against an independent recording of the same test drive (a fresh draw of the same noise).

The nonlinear SBTR cells at 350 Hz are the control: their error is dominated by the
nonlinearity, and the draw should hardly matter there.

Run: ``python examples/noise_draw.py`` (about 3 minutes on 2 cores), or name cars:
``python examples/noise_draw.py linear``.
"""

from __future__ import annotations

import statistics
import sys
import warnings

import torch

from torchrr import ReconstructionPath
from torchrr.experiments import load_config
from torchrr.experiments.runner import build_systems, record_set, simulate_sets
from torchrr.functional import mffe
from torchrr.nn import PCR, PLSSVD, SBTR, Ridge
from torchrr.scoring import score_drives

T_W = 5.5  # Table 7.2's fixed window [s]
OTHER_DRAW = 500  # noise-seed offset of the independent recording; repeats use 1000 * r
# Per car: sampling rate [Hz], then per case the value each repeat chose (L, or α as the
# study prints it, 3 digits), from docs/results.md's 250 Hz and 350 Hz tables.
CELLS = {
    "linear": (
        250.0,
        {
            "linear eta=2 SBTR": (1269, 882, 1269),
            "linear eta=2 PCR": (1481, 847, 1270),
            "linear eta=2 RR": (1.82, 1.72, 1.79),
            "linear eta=2 PLS-SVD": (1375, 1375, 1199),
            "linear eta=5 SBTR": (1375, 917, 1164),
            "linear eta=5 PCR": (1411, 917, 988),
            "linear eta=5 RR": (4.37, 4.34, 4.38),
            "linear eta=5 PLS-SVD": (706, 1375, 1023),
            "linear eta=20 SBTR": (1340, 952, 1058),
            "linear eta=20 PCR": (1340, 847, 1693),
            "linear eta=20 RR": (11.0, 11.0, 11.2),
            "linear eta=20 PLS-SVD": (882, 1375, 670),
        },
    ),
    "nonlinear": (
        350.0,
        {
            "nonlinear eta=2 SBTR": (1826,),
            "nonlinear eta=5 SBTR": (1925,),
            "nonlinear eta=20 SBTR": (1086,),
        },
    ),
}
TARGETS = ("same", "clean", "other")


def _regressor(case: str) -> torch.nn.Module:
    method = case.rsplit(" ", 1)[1]
    if method == "PLS-SVD":
        return PLSSVD()
    return {"SBTR": SBTR, "PCR": PCR, "RR": Ridge}[method](decomposition="structured")


def score_cell(case: str, fs: float, value: float, repeat: int) -> dict[str, list[float]]:
    """Test output MFFE of one chosen cell of one repeat against the three targets.

    Returns:
        ``{"same" | "clean" | "other" | "floor": [sprung_acc, spring_defl]}`` in percent;
        ``floor`` is the study's noise floor (clean against the same recording).
    """
    run = dict(load_config("configs/noise.yaml", full=True)["runs"][case])
    systems = build_systems(run)
    offset = 1000 * repeat  # the runner's noise-only reseed
    sets = simulate_sets(run, systems, T_W + 2.0 / fs, offset, 0)
    train, val, test = sets["train"], sets["val"], sets["test"]
    size = round(T_W * fs)
    path = ReconstructionPath(size, _regressor(case), stride=1)
    model = path.fit([train["u"], val["u"]], [train["z"], val["z"]]).reconstructor(value)
    with torch.no_grad():
        u_hat = model(test["z"])
    other, _ = record_set(run, systems, "test", test["u"], offset + OTHER_DRAW)
    targets = {"same": test["z"], "clean": test["z_clean"], "other": other}
    scores = {}
    for name, z in targets.items():
        _, out, _ = score_drives(systems.lab, u_hat[None], test["u"], z, mask=test["mask"])
        scores[name] = out[0].tolist()
    scores["floor"] = mffe(test["z"], test["z_clean"], test["mask"]).mean(0).tolist()
    return scores


def main(cars: list[str], cases: list[str] | None = None) -> dict[str, dict[str, list[float]]]:
    """Print and return, per case, the mean over its repeats of each score.

    Args:
        cars: keys of :data:`CELLS` (all when empty).
        cases: only these cases (all of the cars' when ``None``).

    Returns:
        ``{case: {"same" | "clean" | "other" | "floor": [sprung_acc, spring_defl]}}``.
    """
    unknown = sorted(set(cars) - set(CELLS))
    if unknown:
        raise SystemExit(f"unknown car(s) {unknown}; choose from {sorted(CELLS)}")
    torch.set_num_threads(2)
    warnings.simplefilter("ignore")
    results = {}
    for car in cars or CELLS:
        fs, cells = CELLS[car]
        for case, values in cells.items():
            if cases is not None and case not in cases:
                continue
            runs = [score_cell(case, fs, v, r) for r, v in enumerate(values)]
            mean = {
                k: [statistics.fmean(run[k][i] for run in runs) for i in range(2)]
                for k in (*TARGETS, "floor")
            }
            results[case] = mean
            text = " | ".join(f"{k} {mean[k][0]:.2f} / {mean[k][1]:.2f}" for k in mean)
            print(f"{case} ({len(runs)} repeats), test z_A'' / dz [%]: {text}", flush=True)
    return results


if __name__ == "__main__":
    main(sys.argv[1:])
