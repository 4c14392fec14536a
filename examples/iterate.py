"""Beyond the one-shot inverse: iterative drive correction, limits, refinement, durability.

Measures what docs/results.md reports in "Beyond the dissertation":

1. the demo's test road on the nonlinear car (Table 2.1) at 100 Hz: the ADA-Ridge drive
   chosen by ``make demo`` (T_w = 3 s, alpha = 1.864e-6, refit on training + validation),
   corrected by ``iterate`` and scored by ``compare`` (pseudo-damage for b = 3, 5, 8);
2. a too-high gain (3.0): the rise is detected, the gain reduced, the start never lost;
3. a displacement limit at 80 % of the target drive's peak, policy "clip": no drive the rig
   receives exceeds it (checked by a recording wrapper);
4. ``refine`` (L-BFGS through the car's adjoint) from the one-shot drive (plain, and
   preconditioned by the reconstructor for 40 iterations) and from the iterated drive,
   against 3 and 10 corrections of ``iterate``, with wall times;
5. the illustrative case of section 7.5.4 (configs/illustrative_case.yaml: 10 % mismatch,
   5 % noise) at the config's 50 Hz and at 100 Hz: the lab-fitted ADA-RR drive iterated on
   the "real" system with noisy measurements, and the runs that isolate what limits it
   (noise-free measurements and target; the lab rig with its own response; R's reaction to
   the target's noise; a Wiener-denoised target), and the model-based correction
   (``iterate(model=lab rig)``, measurements averaged over 4 plays).

Run: ``python examples/iterate.py [--quick] [--out DIR]`` (about 12 minutes on 2 cores;
``--quick`` skips parts 4 and 5).
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

import numpy as np
import scipy.signal
import torch
from torch import Tensor

import torchrr.experiments.config as cfg
from torchrr.demo import SENSORS, build_sets
from torchrr.experiments.runner import build_systems, simulate_sets
from torchrr.functional import mffe
from torchrr.iterate import iterate
from torchrr.limits import DriveLimits, drive_levels
from torchrr.metrics import compare
from torchrr.refine import refine
from torchrr.rig import FunctionRig, QuarterCar, QuarterCarParams
from torchrr.selection import refit_best
from torchrr.signals import add_noise

#: The cell that ``make demo``'s search chooses (printed by the demo).
DEMO_CELL = dict(window_size=300, stride=1, merge="ada", regularisation="alpha", value=1.864e-06)


def scores(res) -> str:
    return " -> ".join(
        "/".join(f"{v:.2f}" for v in r.mffe.values()) + ("" if r.event != "rise" else " (rise)")
        for r in res.history.records
    )


def demo_case(out: Path, quick: bool) -> None:
    rig = QuarterCar(QuarterCarParams(), sensors=SENSORS, fs=100.0)
    sets = build_sets(rig, dead_time=1.0, seed=0)
    (u_tr, z_tr, _), (u_val, z_val, _) = sets["train"], sets["val"]
    model = refit_best(DEMO_CELL, "ridge", [u_tr, u_val], [z_tr, z_val], fs_rig=rig.fs)
    u, z, mask = sets["test"]
    t0 = time.perf_counter()
    res = iterate(rig, model, z, mask=mask, max_iter=3, target_mffe=0.0)
    t_it = time.perf_counter() - t0
    print(f"\n## 1. Demo road, nonlinear car, 100 Hz: 3 corrections ({t_it:.1f} s)")
    print(res.history.to_markdown())
    for name, z_hat in (("one-shot", res.history[0].response), ("iterated", res.response)):
        table = compare(z, z_hat, rig.fs, mask=mask, sensors=SENSORS, band=(0.5, 20.0))
        print(f"\n{name}:\n{table.to_markdown()}")
    table.plot(out / "iterate_compare.png", title="Demo road after 3 corrections")
    res.history.plot(out / "iterate_history.png")

    high = iterate(rig, model, z, mask=mask, gain=3.0, max_iter=6, target_mffe=0.0)
    print(f"\n## 2. Gain 3.0: {scores(high)}; stop: {high.reason}; final gain {high.gain}")

    peak = float(u.abs().max())
    limits = DriveLimits(displacement=0.8 * peak, policy="clip")
    received = []

    def recording(d):
        received.append(float(drive_levels(d, rig.fs)["displacement"].max()))
        return rig(d)

    lab = FunctionRig(recording, fs=rig.fs, n_inputs=1, sensors=SENSORS)
    lim = iterate(lab, model, z, mask=mask, limits=limits, max_iter=5, target_mffe=0.0)
    print(
        f"\n## 3. Limit {0.8 * peak:.4f} m (target drive peak {peak:.4f} m): largest drive "
        f"received {max(received):.4f} m in {len(received)} plays; limited iterations "
        f"{lim.history.limited_iterations()}; stop: {lim.reason}; best {lim.mffe}"
    )
    if quick:
        return
    print("\n## 4. refine (L-BFGS through the adjoint) against iterate")
    print(f"iterate, 3 corrections: {res.mffe} in {t_it:.1f} s")
    t0 = time.perf_counter()
    longer = iterate(rig, model, z, mask=mask, max_iter=10, target_mffe=0.0)
    print(f"iterate, 10 corrections: {longer.mffe} in {time.perf_counter() - t0:.1f} s")
    starts = {  # name: (start drive, preconditioner, L-BFGS iterations)
        "one-shot, plain": (res.history[0].drive, None, 10),
        "one-shot, preconditioned by R": (res.history[0].drive, model, 40),
        "iterated, preconditioned by R": (res.drive, model, 10),
    }
    for name, (u0, pre, n) in starts.items():
        ref = refine(rig, z, u0, mask=mask, max_iter=n, precondition=pre)
        print(
            f"{name}, {n} iterations: {ref.mffe} in {ref.seconds:.1f} s "
            f"({ref.evaluations} rig evaluations)"
        )
        # The first L-BFGS iteration whose drive is at least as good as 3 corrections.
        reached = next((h for h in ref.history if all(h[s] <= res.mffe[s] for s in SENSORS)), None)
        if reached is not None:
            print(
                f"  at least as good as 3 corrections on both sensors from iteration "
                f"{reached['iteration']} ({reached['seconds']:.1f} s)"
            )


def wiener(z: Tensor, noise_std: Tensor, fs: float, nperseg: int = 256) -> Tensor:
    """Zero-phase Wiener gain ``max(0, 1 - N / S)`` of white noise ``noise_std`` ``(B, o)``."""
    f, psd = scipy.signal.welch(z.numpy(), fs=fs, nperseg=nperseg)
    white = 2.0 * noise_std.numpy()[..., None] ** 2 / fs  # one-sided PSD of white noise
    gain = np.clip(1.0 - white / psd, 0.0, 1.0)
    grid = np.fft.rfftfreq(z.shape[-1], 1.0 / fs)
    gain = np.apply_along_axis(lambda g: np.interp(grid, f, g), -1, gain)
    return torch.fft.irfft(torch.fft.rfft(z) * torch.from_numpy(gain), n=z.shape[-1])


def illustrative_case(fs: float) -> None:
    """Section 7.5.4's case at ``fs``, and the runs that isolate what limits the iteration."""
    run = copy.deepcopy(cfg.load_config("configs/illustrative_case.yaml")["runs"]["ADA-RR"])
    run["rig"]["fs"] = fs
    systems = build_systems(run)
    dead = 12.0 + 2.0 / fs  # dead_time "auto": the longest window plus two samples
    sets = simulate_sets(run, systems, dead, 0, 0)
    cell = dict(window_size=round(2.0 * fs), stride=1, merge="ada", regularisation="alpha")
    model = refit_best(
        {**cell, "value": 1.86}, "ridge", [sets["train"]["u"]], [sets["train"]["z"]], fs_rig=fs
    )
    te = sets["test"]
    mask, z_clean = te["mask"], te["z_clean"]
    plays = [0]

    def measured(u):  # the real system, each measurement with fresh 5 % noise
        plays[0] += 1
        return add_noise(systems.field(u), 5.0, seed=100 + plays[0])

    real = FunctionRig(measured, fs=fs, n_inputs=1, sensors=systems.sensors)
    floor = ", ".join(f"{v:.2f}" for v in mffe(z_clean, te["z"], mask)[0].tolist())
    print(f"\n## 5. Illustrative case (section 7.5.4) at {fs:g} Hz, ADA-RR T_w = 2 s, alpha 1.86")
    print(f"noise floor of the recorded target against the clean one: {floor} %")
    # What R alone makes of the target's noise n: the true drive plus R's reaction to n.
    noise = te["z"] - z_clean
    reaction = model(z_clean + noise) - model(z_clean)
    shifted = mffe(z_clean, systems.field(te["u"] + reaction), mask)[0]
    print(f"true drive + R(target noise), against the clean target: {shifted.tolist()} %")
    # The lab's best denoising: the noise level from two plays of one drive, a Wiener gain.
    one_shot = systems.field(model(te["z"]))
    twice = add_noise(one_shot, 5.0, seed=90) - add_noise(one_shot, 5.0, seed=91)
    denoised = wiener(te["z"], twice.std(-1) / 2**0.5, fs)
    floor = ", ".join(f"{v:.2f}" for v in mffe(z_clean, denoised, mask)[0].tolist())
    print(f"Wiener-denoised target against the clean one: {floor} %")
    averaged = FunctionRig(
        lambda u: sum(measured(u) for _ in range(4)) / 4, fs=fs, n_inputs=1, sensors=real.sensors
    )
    z_lab = systems.lab(te["u"])
    runs = {  # name: (rig, target, correction band, max_iter, target MFFE[, model])
        "real rig, noisy measurements, recorded (noisy) target": (real, te["z"], None, 10, 0.0),
        "same, correction band 0-20 Hz": (real, te["z"], (0.0, 20.0), 10, 0.0),
        "Wiener-denoised target, 4 plays averaged": (averaged, denoised, None, 10, 0.0),
        "model-based correction on the lab model, 4 plays averaged": (
            averaged,
            te["z"],
            None,
            8,
            0.0,
            systems.lab,
        ),
        "real rig, clean measurements, recorded target": (systems.field, te["z"], None, 10, 0.0),
        "real rig, clean measurements, clean target": (systems.field, z_clean, None, 10, 0.0),
        "same, up to 25 corrections, to 3 %": (systems.field, z_clean, None, 25, 3.0),
        "lab rig, its own clean response as target": (systems.lab, z_lab, None, 10, 0.0),
    }
    for name, (rig, target, band, n, goal, *lab_model) in runs.items():
        t0 = time.perf_counter()
        res = iterate(
            rig,
            model,
            target,
            mask=mask,
            band=band,
            max_iter=n,
            target_mffe=goal,
            model=lab_model[0] if lab_model else None,
        )
        truth, reference = (systems.lab, z_lab) if rig is systems.lab else (systems.field, z_clean)
        clean = "/".join(f"{v:.2f}" for v in mffe(reference, truth(res.drive), mask)[0])
        print(
            f"{name}: {scores(res)}; stop {res.reason}; best against the clean target {clean} "
            f"({time.perf_counter() - t0:.0f} s)"
        )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="parts 1-3 only")
    parser.add_argument("--out", type=Path, default=Path("runs/iterate"))
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    demo_case(args.out, args.quick)
    if not args.quick:
        for fs in (50.0, 100.0):
            illustrative_case(fs)
    print(f"\ntotal {time.perf_counter() - t0:.1f} s; figures in {args.out}")


if __name__ == "__main__":
    main()
