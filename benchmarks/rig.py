"""Benchmark: the torch quarter-car rig against scipy's solve_ivp.

Simulates a batch of 40 APRBS drives of 26.3 s (hold 0.2 s, ramps limited to 10 m/s,
levels in +-0.1 m) on the nonlinear default car (Table 2.1) at 350 Hz and at 1000 Hz, and
prints, side by side in one run:

- the wall time of the torch rig (best of 3; default substeps, and the fewest substeps that are at
  least as accurate as RK45);
- the wall time of solve_ivp (RK45, rtol 1e-6) looping over the same 40 drives;
- their ratio;
- each one's relative L2 error (worst sensor, worst drive) against a DOP853 reference
  (rtol 1e-10, atol 1e-12), computed on a subset of the drives.

Run: ``python benchmarks/rig.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import torch
from scipy.integrate import solve_ivp

from torchrr.rig import SENSORS, QuarterCar, QuarterCarParams


def aprbs_numpy(duration: float, fs: float, batch: int, seed: int) -> np.ndarray:
    """APRBS-like drives ``(batch, 1, m)``: random levels, 0.2 s hold, 10 m/s ramps."""
    rng = np.random.default_rng(seed)
    hold, rate = 0.2, 10.0
    m = int(round(duration * fs))
    t = np.arange(m) / fs
    n = int(np.ceil(duration / hold)) + 1
    out = np.empty((batch, 1, m))
    for b in range(batch):
        lev = np.r_[0.0, rng.uniform(-0.1, 0.1, n)]
        k = np.minimum((t // hold).astype(int), n - 1)
        prev, nxt = lev[k], lev[k + 1]
        ramp = np.maximum(np.abs(nxt - prev) / rate, 1e-12)
        out[b, 0] = prev + (nxt - prev) * np.clip((t - k * hold) / ramp, 0.0, 1.0)
    return out


def drives(duration: float, fs: float, batch: int, seed: int) -> tuple[np.ndarray, str]:
    try:
        from torchrr.signals import aprbs

        u = aprbs(duration, fs, batch=batch, seed=seed).numpy()
        return u, "torchrr.signals.aprbs"
    except Exception:  # the signals module is optional here
        return aprbs_numpy(duration, fs, batch, seed), "numpy APRBS"


def scipy_outputs(p: QuarterCarParams, t: np.ndarray, u: np.ndarray, **kw) -> np.ndarray:
    """All 7 sensors ``(7, m)`` from solve_ivp with the same piecewise-linear drive."""
    MA, MR = p.sprung_mass, p.unsprung_mass
    kA, kR, bA, kNL = p.spring_stiffness, p.tyre_stiffness, p.damping, p.cubic_stiffness

    def f(tt: float, x: np.ndarray) -> list[float]:
        d = x[0] - x[1]
        fa = -bA * (x[2] - x[3]) - kNL * d**3 - kA * d
        return [x[2], x[3], fa / MA, (-fa - kR * (x[1] - np.interp(tt, t, u))) / MR]

    x = solve_ivp(f, (t[0], t[-1]), np.zeros(4), t_eval=t, **kw).y
    d = x[0] - x[1]
    fa = -bA * (x[2] - x[3]) - kNL * d**3 - kA * d
    return np.stack([x[0], x[1], d, x[2], x[3], fa / MA, (-fa - kR * (x[1] - u)) / MR])


def rel_err(z: np.ndarray, ref: np.ndarray) -> float:
    """Worst relative L2 error over drives and sensors; shapes ``(B, 7, m)``."""
    return float((np.linalg.norm(z - ref, axis=-1) / np.linalg.norm(ref, axis=-1)).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=40)
    ap.add_argument("--duration", type=float, default=26.3)
    ap.add_argument("--n-ref", type=int, default=3, help="drives with a DOP853 reference")
    ap.add_argument("--quick", action="store_true", help="5 s drives, batch 8, 2 references")
    args = ap.parse_args()
    if args.quick:
        args.batch, args.duration, args.n_ref = 8, 5.0, 2
    torch.set_num_threads(1)
    p = QuarterCarParams()
    print(f"nonlinear default car: {p}")
    print(f"device: cpu ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)")
    print(f"batch={args.batch} drives of {args.duration} s; all 7 sensors; torch threads=1")
    for fs in (350.0, 1000.0):
        u_np, source = drives(args.duration, fs, args.batch, seed=0)
        m = u_np.shape[-1]
        t = np.arange(m) / fs
        u = torch.from_numpy(u_np)
        n_ref = min(args.n_ref, args.batch)
        print(
            f"\n== fs = {fs:g} Hz: u {tuple(u.shape)} ({source}), max |u| = {abs(u_np).max():.3f}"
        )

        t0 = time.perf_counter()
        ref = np.stack(
            [
                scipy_outputs(p, t, u_np[b, 0], method="DOP853", rtol=1e-10, atol=1e-12)
                for b in range(n_ref)
            ]
        )
        print(f"DOP853 reference on the first {n_ref} drives: {time.perf_counter() - t0:.1f} s")

        t0 = time.perf_counter()
        z45 = np.stack(
            [scipy_outputs(p, t, u_np[b, 0], method="RK45", rtol=1e-6) for b in range(args.batch)]
        )
        t_45 = time.perf_counter() - t0
        e_45 = rel_err(z45[:n_ref], ref)
        print(f"solve_ivp RK45 rtol=1e-6, loop over {args.batch}: {t_45:8.3f} s   error {e_45:.2e}")

        default = QuarterCar(p, sensors=SENSORS, fs=fs).substeps
        # The fewest substeps at least as accurate as RK45, found on the reference subset.
        s_eq = default
        for s in range(1, default):
            z = QuarterCar(p, sensors=SENSORS, fs=fs, substeps=s)(u[:n_ref]).numpy()
            if rel_err(z, ref) <= e_45:
                s_eq = s
                break
        for s in sorted({default, s_eq}, reverse=True):
            rig = QuarterCar(p, sensors=SENSORS, fs=fs, substeps=s)
            t_rig = float("inf")
            for _ in range(3):  # best of 3: the machine is shared and noisy
                t0 = time.perf_counter()
                z = rig(u)
                t_rig = min(t_rig, time.perf_counter() - t0)
            e = rel_err(z[:n_ref].numpy(), ref)
            tag = "default" if s == default else "equal accuracy"
            print(
                f"torch rig, substeps={s} ({tag}, {m * s} RK4 steps): {t_rig:8.3f} s   error "
                f"{e:.2e}   speed-up x{t_45 / t_rig:.0f}"
            )
        ug = u.clone().requires_grad_()
        t0 = time.perf_counter()
        QuarterCar(p, sensors=SENSORS, fs=fs)(ug).square().sum().backward()
        print(
            f"torch rig forward + backward (discrete adjoint), default substeps: "
            f"{time.perf_counter() - t0:.3f} s"
        )


if __name__ == "__main__":
    main()
