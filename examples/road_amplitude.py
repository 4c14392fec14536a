"""Test error against the test road's amplitude: the isolating experiment of docs/results.md.

The two studies run at the dissertation's scale (``configs/fir_comparison.yaml --full``,
nonlinear ADA-RR at 350 Hz; ``configs/max_overlap_nonlinear.yaml`` at 1 kHz) chose the cells
below. Each cell is refit on training + validation exactly as the runner does, then scored on
the study's own test road scaled by k, every other setting unchanged (k = 1 gives the
studies' test rows). Our ISO 8608 class C road deflects the spring by about a sixth of the
Table 5.1 APRBS the maps are fitted on; the cubic spring acts far less there.

A third block repeats the 1 kHz cell on the linear car (fitted on the training record
alone), on which the amplitude cannot matter. The last three are cells of the 250 Hz stride
study (``configs/ada_stride_nonlinear.yaml``, strides of 4, 16 and 64 ms).

Run: ``python examples/road_amplitude.py`` (about 7 minutes on 2 cores).
"""

from __future__ import annotations

import warnings

import torch

from torchrr import ReconstructionPath
from torchrr.experiments import load_config
from torchrr.experiments.runner import build_systems, simulate_sets
from torchrr.nn import PCR, SBTR, Ridge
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
    deflection = float(train["z"][0, 1].abs().max())
    print(f"  training APRBS: max |spring_defl| {deflection:.3f} m")
    for k in SCALES:
        u = k * test["u"]
        z = systems.lab(u)
        res = evaluate(systems.lab, model, u, z, mask=test["mask"])
        out = res["output"]
        print(
            f"  road x{k:g} (max |spring_defl| {float(z[0, 1][test['mask']].abs().max()):.3f} m):"
            f" u {res['input']['u']:.2f}, sprung_acc {out['sprung_acc']:.2f}, "
            f"spring_defl {out['spring_defl']:.2f} %",
            flush=True,
        )


def main() -> None:
    torch.set_num_threads(2)
    warnings.simplefilter("ignore")
    fir, overlap = "configs/fir_comparison.yaml", "configs/max_overlap_nonlinear.yaml"
    ridge = Ridge(decomposition="gram")
    scored(fir, "nonlinear ADA-RR", 12.0 + 2 / 350.0, 2245, ridge, 0.008141, full=True)
    pcr = PCR(decomposition="structured", rtol=1e-5)
    scored(overlap, "nonlinear stride 1", 4.002, 1888, pcr, 549)
    scored(overlap, "nonlinear stride 1", 4.002, 1888, pcr, 549, linear=True, refit=False)
    # The 250 Hz stride study (configs/ada_stride_nonlinear.yaml): strides of 4, 16, 64 ms.
    stride = "configs/ada_stride_nonlinear.yaml"
    dead = 6.0 + 2 / 250.0
    scored(stride, "nonlinear s=4 ms", dead, 1167, SBTR(), 1167)
    scored(stride, "nonlinear s=16 ms", dead, 1167, SBTR(), 928, stride=4)
    scored(stride, "nonlinear s=64 ms", dead, 500, SBTR(), 295, stride=16)


if __name__ == "__main__":
    main()
