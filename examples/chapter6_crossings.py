"""Tables 6.2 and 6.4's f_1% and t_1%: the experiments behind their open rows in
docs/results.md (sections 6.1 and 6.2).

t_1% is the shortest window whose validation spring-deflection MFFE (best L) reaches 1 %,
interpolated linearly between grid points (f_1% likewise the lowest model rate). Most
blocks rerun ``configs/window_length.yaml`` (``rates``: ``configs/sampling_frequency.yaml``)
through the study runner with one setting changed; ``floor``, ``max_lag`` and
``step_record`` compute from the rig and the prior tests directly:

- ``dead``: the linear car at 50 Hz on Table 6.3's whole grid (30 windows in [0.1, 15] s),
  every b_A, with the validation record padded by ``d`` seconds of rest before and after
  (section 4.1.4; ``auto``, the shipped value, is as long as the longest window, and 0 s
  windows the recorded 15.9 s alone). At 50 Hz the b_A = 125 crossing is that of 350 Hz
  (5.09 against 5.02 s), so the rate is not what changes. About 6 minutes.
- ``record``: the same linear cars with the training record padded as well (the shipped
  full section windows it as recorded, as Table 5.12's n does), printing t_1% and the
  validation MFFE at the two longest windows, where section 6.2.2 has the overfitting jump
  (13.15 s, half the record). About 3 minutes.
- ``floor``: how far Simulink-like simulation moves the responses themselves: the MFFE
  between the shipped rig (exact for the linear car, RK4 for the nonlinear one) and a
  variable-step solver at Simulink's default tolerance (``method="rk45"``, rtol 1e-3,
  interpolated at the samples), on the training and validation drives, for the cars of
  Tables 6.3 (b_A) and 6.1 (k_R, at 1 kHz). About 2 minutes.
- ``solver``: the ``dead`` study at d = 2 s (1.5 s and more leave t_1% where it is, and the
  variable-step rig's cost grows with the record) with that rig for every set and the
  scoring loop, beside the shipped rig. About 20 minutes.
- ``solver350``: the same two rigs at 350 Hz (the ``full:`` section) for b_A = 125 on the
  grid windows 5.24, 7.29 and 9.86 s. About 11 minutes.
- ``solver_nonlinear``: the two rigs for the nonlinear car at 400 Hz, d = 2 s, b_A = 1000
  on the windows 1.66-2.71 s and b_A = 500 on 2.19-6.35 s. About 12 minutes.
- ``draws``: the linear b_A = 125 car as in ``dead`` (shipped padding), for the shipped
  training / validation APRBS draw and nine others (seeds 100-117). About 2.5 minutes.
- ``dead_draws``: the validation record windowed as recorded (d = 0), every b_A on the
  ``draws`` block's ten draws: how far the draw moves the crossings of the curves that
  d = 0 leaves hovering near 1 %. About 10 minutes.
- ``dead_nonlinear``: the nonlinear b_A = 500 and 1000 cars at 400 Hz (the ``full:``
  section) with the validation record windowed as recorded, on every other grid window
  from 2.19 to 8.44 s and on 1.66 s: whether d = 0 moves their crossings towards Table 6.4's
  as it does the linear ones. The padded curves are the side run's (docs/results.md).
  About 8 minutes.
- ``dead_nonlinear_draws``: the same for other training and validation draws
  (:data:`DEAD_NONLINEAR_DRAWS`): every b_A on the draw that gives the whole linear column
  windowed as recorded (seeds 108 / 109, ``dead_draws``), b_A = 500 and 1000 on three more.
  About 40 minutes on two workers.
- ``nonlinear``: the nonlinear car at 400 Hz (the ``full:`` section: SBTR along eq. 5.1 by
  the structured route, rtol 1e-5), on the grid windows that decide each crossing only, for
  the shipped draw and up to five others. About 25 minutes.
- ``readings``: ``sampling_frequency --full`` on the side run's rates (the linear car at 25
  to 186 Hz, the nonlinear car at 50 to 389 Hz, every k_R; 55 cases), f_1% read two ways:
  from the validation MFFE of the final model, refit on training + validation (the
  runner's ``mffe``, as ``priors_tables.py`` reads it), and from the search's own
  validation MFFE of models fitted on the training record alone (the best L of the grid
  file, as t_1% is read, and as Fig. 6.6's overfitting jump at half the training record
  shows section 6.2 read its curves). About 17 minutes on two workers.
- ``same_car``: the nonlinear b_A = 500 car is Table 2.1's default car, which Tables 5.15
  and 6.2 measure too. The search's best validation Δz MFFE on the windows where those have it
  (5.51 s, Table 5.16's window at 1 kHz; 6 s, Table 6.1's), with Table 6.4's settings at
  400 Hz, the same at 1 kHz, and Table 6.1's procedure (rig at 1 kHz, model at 400 Hz).
  About 10 minutes.
- ``max_lag``: Table 6.4's t_phi(u, z) columns: on the 26.3 s training APRBS at 1 kHz, the
  share of lags between 6 and 13.15 s (past the settling times) at which |phi(u, z)| lies
  outside the +-1.96 / sqrt(N) band, and the last lag outside it when only lags up to 8, 10
  or 12 s are searched. Seconds.
- ``step_record``: Table 6.4's settling-time columns from a 3 s step record instead of
  ``step_response_times``' 10 s, a response still outside the band at the record's end
  counting as settled there. Seconds.
- ``rates``: ``sampling_frequency --full`` (rig at 1 kHz, T_w = 6 s) on the variable-step
  rig, at the rates around the crossings of the nonlinear k_R = 5000 car (for which Table
  6.2 gives none), the nonlinear k_R = 10000 car and the linear k_R = 5000 car. About
  10 minutes.
- ``tyre_draws``: ``sampling_frequency --full`` on the shipped rig for the nonlinear
  k_R = 5000 car (no f_1% in Table 6.2) and the k_R = 10000 car, at 118 and 186 Hz, for the
  shipped training / validation APRBS draw and nine others (seeds 100-117), each read from
  the final model's validation and from the search's (see ``readings``). Under 10 minutes.

Run: ``python examples/chapter6_crossings.py [block ...]`` (all when none).
"""

from __future__ import annotations

import math
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
import yaml
from _blocks import best_per_window, first_reach, run_blocks

from torchrr.experiments import run_study
from torchrr.experiments.files import slug
from torchrr.experiments.runner import make_drive
from torchrr.functional import mffe
from torchrr.priors import CONFIDENCE_Z, correlation
from torchrr.rig import QuarterCar, QuarterCarParams
from torchrr.signals import aprbs, pad

CONFIG = Path("configs/window_length.yaml")
DAMPINGS = (125.0, 250.0, 500.0, 1000.0, 2000.0)  # Table 6.3's b_A [N s/m]
TYRES = (5000.0, 10000.0, 20000.0, 40000.0, 80000.0)  # Table 6.1's k_R [N/m]
DEAD_TIMES = ("auto", 0.0, 0.5, 1.0, 1.5, 2.0, 4.0)  # validation padding [s]
LINEAR_GRID = {"start": 0.1, "stop": 15.0, "num": 30}  # Table 6.3, linear
NONLINEAR_GRID = np.linspace(0.1, 10.0, 20)  # Table 6.3, nonlinear
RATE_GRID_NONLINEAR = (50.0, 118.0, 186.0, 254.0, 321.0, 389.0)  # Table 6.1's first six
# Per nonlinear b_A: the indices into NONLINEAR_GRID around its crossings here and in
# Table 6.4, and how many other draws to run.
NONLINEAR_WINDOWS = {
    1000.0: ((3, 4, 5), 5),
    250.0: ((3, 4, 5, 6), 5),
    500.0: ((4, 5, 6, 7, 8), 5),
    125.0: ((12, 13), 4),
}
# Per (car, k_R): the model rates [Hz] around its crossing; Table 6.2's f_1% [Hz].
RATES = {
    ("nonlinear", 5000.0): (118.0, 186.0, 254.0, 389.0),
    ("nonlinear", 10000.0): (118.0, 186.0),
    ("linear", 5000.0): (25.0, 37.5, 50.0),
}
TABLE_6_2 = {
    ("linear", 80000.0): 67.39,
    ("linear", 40000.0): 52.28,
    ("linear", 20000.0): 39.65,
    ("linear", 10000.0): 29.77,
    ("linear", 5000.0): 27.20,
    ("nonlinear", 80000.0): 228.40,
    ("nonlinear", 40000.0): 192.17,
    ("nonlinear", 20000.0): 135.42,
    ("nonlinear", 10000.0): 130.66,
    ("nonlinear", 5000.0): None,
}
TABLE_6_4 = {
    ("linear", 125.0): 10.49,
    ("linear", 250.0): 3.96,
    ("linear", 500.0): 3.89,
    ("linear", 1000.0): 3.88,
    ("linear", 2000.0): 3.24,
    ("nonlinear", 125.0): 6.85,
    ("nonlinear", 250.0): 2.44,
    ("nonlinear", 500.0): 8.36,
    ("nonlinear", 1000.0): 7.07,
    ("nonlinear", 2000.0): 2.44,
}


def draw_signals(draw: int | None) -> dict:
    """Case-level signal seeds: ``None`` keeps the shipped draw (training 0, validation 1)."""
    if draw is None:
        return {}
    return {"train": {"seed": 100 + 2 * draw}, "val": {"seed": 101 + 2 * draw}}


def linear_config(cases: list[dict]) -> dict:
    """The reduced study at 50 Hz with the full section's drive and record fixes and Table
    6.3's whole linear grid."""
    raw = yaml.safe_load(CONFIG.read_text())
    raw["name"] = "chapter6_windows"
    raw["signals"]["padded"] = ["val", "test"]
    raw["signals"]["train"]["antialias"] = True
    raw["signals"]["val"]["antialias"] = True
    raw["grid"]["window_lengths"] = dict(LINEAR_GRID)
    raw["cases"] = cases
    for key in ("full", "full_note", "quick"):
        raw.pop(key, None)
    return raw


def dead_case(damping: float, dead: float | str) -> dict:
    """A linear case with the validation record padded by ``dead`` seconds (or ``auto``)."""
    rig = {"linear": True, "params": {"damping": damping}}
    found = {"name": f"b_A={damping:g} d={dead}", "rig": rig}
    if dead == 0.0:
        found["signals"] = {"padded": ["test"]}
    elif dead != "auto":
        # The shipped 10 s road, padded by less than the longest window, would be shorter
        # than the windows the search may choose; the test set does not enter t_1%.
        found["signals"] = {"dead_time": dead, "test": {"duration": 16.0}}
    return found


def run_raw(raw: dict, folder: Path, *, full: bool = False, executor=None) -> dict:
    """Write the config ``raw`` into ``folder`` and run it there (results in ``folder/out``)."""
    path = folder / "config.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return run_study(path, out=folder / "out", full=full, executor=executor)


Curve = dict[float, float]


def crossings(raw: dict, *, full: bool = False) -> dict[str, tuple[float | None, Curve]]:
    """Run the study on ``raw``; per case, t_1% and the curve {T_w: best validation Δz MFFE}."""
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(2) as pool:
        results = run_raw(raw, Path(tmp), full=full, executor=pool)
        found = {}
        for name in results["cases"]:
            best = best_per_window(Path(tmp) / "out" / f"grid_{slug(name)}.csv")
            # Keyed as printed; the grids' windows lie 0.24 s apart or more.
            curve: Curve = {round(t, 2): v for t, v in best.items()}
            found[name] = (first_reach(list(curve), list(curve.values())), curve)
    return found


def show(t: float | None) -> str:
    return "-" if t is None else f"{t:.2f}"


def dead() -> None:
    cases = [dead_case(b, d) for d in DEAD_TIMES for b in DAMPINGS]
    found = crossings(linear_config(cases))
    print("Linear car, 50 Hz, 30 windows in [0.1, 15] s: t_1% [s] against validation dead time d")
    print("| b_A | " + " | ".join(f"d = {d}" for d in DEAD_TIMES) + " | Table 6.4 |")
    print("|---:|" + "---:|" * (len(DEAD_TIMES) + 1))
    for b in DAMPINGS:
        row = [show(found[f"b_A={b:g} d={d}"][0]) for d in DEAD_TIMES]
        print(f"| {b:g} | " + " | ".join(row) + f" | {TABLE_6_4[('linear', b)]} |")


def solver_floor(params: QuarterCarParams, fs: float) -> list[str]:
    """z̈_A / Δz MFFE [%] between the shipped rig and the variable-step one on the training
    and on the validation drive (Table 5.1's APRBS, anti-aliased, 2 s of rest each side)."""
    raw = yaml.safe_load(CONFIG.read_text())
    found = []
    for name in ("train", "val"):
        u = make_drive(dict(raw["signals"][name], antialias=True), fs, name, 0)
        u, mask = pad(u, 2.0, fs)
        shipped = QuarterCar(params, fs=fs)(u)[..., mask]
        variable = QuarterCar(params, fs=fs, method="rk45")(u)[..., mask]
        found.append(" / ".join(f"{v:.3f}" for v in mffe(shipped, variable)[0].tolist()))
    return found


def floor() -> None:
    print("Variable-step (rk45, rtol 1e-3) against the shipped rig: response MFFE [%], z̈_A / Δz")
    for linear in (True, False):
        car = "linear" if linear else "nonlinear"
        rates = (50.0, 350.0) if linear else (400.0,)  # Table 6.3's rate, and 50 Hz
        cars = [(f"{fs:g} Hz, b_A = {b:g}", fs, {"damping": b}) for fs in rates for b in DAMPINGS]
        cars += [(f"1000 Hz, k_R = {k:g}", 1000.0, {"tyre_stiffness": k}) for k in TYRES]
        for label, fs, fields in cars:
            params = QuarterCarParams(**fields)
            train, val = solver_floor(params.linear() if linear else params, fs)
            print(f"  {car} {label}: train {train}, val {val}")


def solver() -> None:
    cases = []
    for method in ("auto", "rk45"):
        for b in DAMPINGS:
            found = dead_case(b, 2.0)
            found["name"] = f"b_A={b:g} {method}"
            found["rig"]["method"] = method
            cases.append(found)
    found = crossings(linear_config(cases))
    print("Linear car, 50 Hz, d = 2 s: t_1% [s], shipped rig / variable-step rig (rk45)")
    for b in DAMPINGS:
        shipped, variable = (found[f"b_A={b:g} {m}"] for m in ("auto", "rk45"))
        longest = max(w for w in shipped[1] if w < 12.5)  # below the overfitting jump
        print(
            f"  b_A = {b:g}: {show(shipped[0])} / {show(variable[0])} (Table 6.4: "
            f"{TABLE_6_4[('linear', b)]}); val Δz at {longest:.2f} s {shipped[1][longest]:.2f}"
            f" / {variable[1][longest]:.2f} %"
        )


def solver_pairs(title: str, cells: list[tuple[float, dict, list[float]]]) -> None:
    """The full section at d = 2 s on both rigs, per (b_A, rig settings, windows); prints
    the best validation Δz MFFE per window."""
    raw = yaml.safe_load(CONFIG.read_text())
    raw["name"] = "chapter6_solver"
    cases = []
    for b, rig, windows in cells:
        for method in ("auto", "rk45"):
            found = dead_case(b, 2.0)
            found["name"] = f"b_A={b:g} {method}"
            found["rig"].update(rig, method=method)
            found["grid"] = {"window_lengths": windows}
            cases.append(found)
    raw["full"]["cases"] = cases
    found = crossings(raw, full=True)
    print(f"{title}, d = 2 s: best validation Δz MFFE [%], shipped rig (auto) and rk45")
    for name, (_, curve) in found.items():
        print(f"  {name}: " + ", ".join(f"{w:.2f} s: {v:.2f}" for w, v in sorted(curve.items())))


def solver350() -> None:
    grid = np.linspace(LINEAR_GRID["start"], LINEAR_GRID["stop"], LINEAR_GRID["num"])
    windows = [round(float(grid[i]), 6) for i in (10, 14, 19)]
    solver_pairs("Linear car, 350 Hz", [(125.0, {"fs": 350.0}, windows)])


def solver_nonlinear() -> None:
    rig = {"linear": False, "fs": 400.0}
    cells = [
        (b, rig, [round(float(NONLINEAR_GRID[i]), 6) for i in indices])
        for b, indices in ((1000.0, (3, 4, 5)), (500.0, (4, 6, 8, 10, 12)))
    ]
    solver_pairs("Nonlinear car, 400 Hz", cells)


def band_crossings(
    params: QuarterCarParams, fs: float, searched: tuple[float, ...]
) -> list[tuple[float, list[float]]]:
    """Per sensor (z̈_A, Δz) of the car driven by the training APRBS: the share [%] of lags in
    [6, 13.15] s at which |phi(u, z)| lies outside +-1.96 / sqrt(N), and the last lag
    outside it [s] when only the lags up to each of ``searched`` [s] are searched."""
    u = aprbs(26.3, fs, hold=0.2, max_rate=10.0, low=-0.1, high=0.1, seed=0)
    n = u.shape[-1]
    with torch.no_grad():
        z = QuarterCar(params, fs=fs)(u)  # sprung_acc, spring_defl
    phi = correlation(u[:, :, None, :], z[:, None, :, :], n - 1)[0, 0]
    found = []
    for outside in phi.abs() > CONFIDENCE_Z / math.sqrt(n):
        share = 100 * outside[int(6.0 * fs) : int(13.15 * fs)].double().mean().item()
        lasts = [torch.nonzero(outside[: int(t * fs) + 1])[-1].item() / fs for t in searched]
        found.append((share, lasts))
    return found


def max_lag() -> None:
    searched = (8.0, 10.0, 12.0)
    print("phi(u, z) on the training APRBS at 1 kHz, z̈_A and Δz: % of lags in [6, 13.15] s")
    print(f"outside the band; last lag outside it [s] with lags up to {searched} s searched")
    for linear in (True, False):
        for b in DAMPINGS:
            params = QuarterCarParams(damping=b)
            params = params.linear() if linear else params
            cells = [
                f"{share:.0f} %, " + " / ".join(f"{t:.2f}" for t in lasts)
                for share, lasts in band_crossings(params, 1000.0, searched)
            ]
            car = "linear" if linear else "nonlinear"
            print(f"  {car} b_A = {b:g}: " + "; ".join(cells))


TABLE_6_4_SETTLING = {  # t95 z_R, t95 z_A, t99 z_R, t99 z_A [s]
    ("linear", 125.0): (0.58, 2.86, 0.88, 2.96),
    ("linear", 250.0): (0.28, 1.53, 0.52, 2.28),
    ("linear", 500.0): (0.14, 0.90, 0.31, 1.09),
    ("linear", 1000.0): (0.09, 0.67, 0.21, 1.55),
    ("linear", 2000.0): (0.20, 0.17, 0.24, 1.33),
    ("nonlinear", 125.0): (2.91, 2.95, 2.93, 2.96),
    ("nonlinear", 250.0): (1.93, 2.87, 2.46, 2.94),
    ("nonlinear", 500.0): (0.95, 1.57, 1.19, 2.22),
    ("nonlinear", 1000.0): (0.55, 0.74, 0.77, 1.28),
    ("nonlinear", 2000.0): (0.39, 0.35, 0.43, 0.46),
}


def settling_times(params: QuarterCarParams, duration: float, fs: float = 1000.0) -> list[float]:
    """t95 z_R, t95 z_A, t99 z_R, t99 z_A [s] of the 0.2 m road step, read on a record of
    ``duration`` s as :func:`torchrr.priors.step_response_times` reads them, except that a
    response still outside the band at the record's end counts as settled there (where the
    library refuses)."""
    m = round(duration * fs)
    rig = QuarterCar(params, sensors=("unsprung_disp", "sprung_disp"), fs=fs)
    with torch.no_grad():
        y = rig(torch.full((1, 1, m), 0.2, dtype=torch.float64))[0] / 0.2
    found = []
    for band in (0.05, 0.01):
        for row in y:
            excess = (row - 1.0).abs() - band
            outside = torch.nonzero(excess > 0).flatten()
            if outside.numel() == 0:
                found.append(0.0)
                continue
            k = int(outside[-1])
            if k == m - 1:
                found.append(m / fs)
            else:
                found.append((k + float(excess[k]) / float(excess[k] - excess[k + 1])) / fs)
    return found


def step_record() -> None:
    print("Table 6.4's settling times [s], t95 z_R / t95 z_A / t99 z_R / t99 z_A:")
    print("10 s record (the library's default), 3 s record, Table 6.4")
    for linear in (True, False):
        for b in DAMPINGS:
            params = QuarterCarParams(damping=b)
            params = params.linear() if linear else params
            car = "linear" if linear else "nonlinear"
            rows = [settling_times(params, d) for d in (10.0, 3.0)]
            rows.append(TABLE_6_4_SETTLING[car, b])
            cells = " | ".join(" / ".join(f"{t:.2f}" for t in row) for row in rows)
            print(f"  {car} b_A = {b:g}: {cells}")


def record() -> None:
    cases = [
        {
            "name": f"b_A={b:g} training padded",
            "rig": {"linear": True, "params": {"damping": b}},
            "signals": {"padded": ["train", "val", "test"]},
        }
        for b in DAMPINGS
    ]
    found = crossings(linear_config(cases))
    print("Linear car, 50 Hz, training record padded: t_1% [s], validation Δz MFFE [%] at")
    print("the two longest windows (as recorded, the shipped runs jump there from 12.9 s on)")
    for b in DAMPINGS:
        t, curve = found[f"b_A={b:g} training padded"]
        longest = ", ".join(f"{w:.2f} s: {curve[w]:.2f}" for w in sorted(curve)[-2:])
        print(f"  b_A = {b:g}: t_1% {show(t)} (Table 6.4: {TABLE_6_4[('linear', b)]}); {longest}")


def draws() -> None:
    cases = [
        {
            "name": f"draw={'shipped' if d is None else d}",
            "rig": {"linear": True, "params": {"damping": 125.0}},
            "signals": draw_signals(d),
        }
        for d in (None, *range(9))
    ]
    found = crossings(linear_config(cases))
    print("Linear car, b_A = 125, 50 Hz, 30 windows in [0.1, 15] s: t_1% [s] per APRBS draw")
    for name, (t, _) in found.items():
        print(f"  {name}: {show(t)}")
    reached = [t for t, _ in found.values() if t is not None]
    table = TABLE_6_4[("linear", 125.0)]
    print(f"  range {min(reached):.2f}-{max(reached):.2f} s; Table 6.4: {table} s")


def dead_draws(dampings: tuple[float, ...] = DAMPINGS) -> None:
    cases = []
    for b in dampings:
        for d in (None, *range(9)):
            found = dead_case(b, 0.0)
            found["name"] = f"b_A={b:g} draw={'shipped' if d is None else d}"
            found["signals"].update(draw_signals(d))
            cases.append(found)
    found = crossings(linear_config(cases))
    print("Linear car, 50 Hz, validation windowed as recorded (d = 0): t_1% [s] per APRBS draw")
    for b in dampings:
        times = [t for name, (t, _) in found.items() if name.startswith(f"b_A={b:g} ")]
        shown = ", ".join(show(t) for t in times)
        print(f"  b_A = {b:g}: {shown} (shipped draw first; Table 6.4: {TABLE_6_4['linear', b]})")


DEAD_NONLINEAR_WINDOWS = (3, 4, 6, 8, 10, 12, 14, 16)  # indices into NONLINEAR_GRID
# The linear draw that gives all five rows of Table 6.4 windowed as recorded (seeds 108 /
# 109), then three others for the two rows that every padded draw leaves at half of
# Table 6.4's t_1% or less.
DEAD_NONLINEAR_DRAWS = {
    125.0: (4,),
    250.0: (4,),
    500.0: (4, 0, 1, 2),
    1000.0: (4, 0, 1, 2),
    2000.0: (4,),
}


def dead_nonlinear_cases(draws: dict[float, tuple]) -> list[dict]:
    """Nonlinear cases at 400 Hz with the validation record windowed as recorded (d = 0),
    per b_A on each of its draws (``None``: the shipped one), on the windows
    :data:`DEAD_NONLINEAR_WINDOWS`."""
    windows = [round(float(NONLINEAR_GRID[i]), 6) for i in DEAD_NONLINEAR_WINDOWS]
    cases = []
    for b, numbers in draws.items():
        for d in numbers:
            found = dead_case(b, 0.0)
            found["rig"].update(linear=False, fs=400.0)
            found["grid"] = {"window_lengths": windows}
            found["signals"].update(draw_signals(d))
            if d is not None:
                found["name"] += f" draw={d}"
            cases.append(found)
    return cases


def dead_nonlinear(draws: dict[float, tuple] | None = None) -> None:
    """:func:`dead_nonlinear_cases` for ``draws`` (the shipped b_A = 500 and 1000 by
    default), run as the ``full:`` section."""
    raw = yaml.safe_load(CONFIG.read_text())
    raw["name"] = "chapter6_dead_nonlinear"
    raw["full"]["cases"] = dead_nonlinear_cases(draws or {500.0: (None,), 1000.0: (None,)})
    found = crossings(raw, full=True)
    print("Nonlinear car, 400 Hz, validation windowed as recorded: best validation Δz MFFE [%]")
    for name, (t, curve) in found.items():
        points = ", ".join(f"{w:.2f} s: {v:.2f}" for w, v in sorted(curve.items()))
        b = float(name.split()[0].split("=")[1])
        table = TABLE_6_4["nonlinear", b]
        ratio = "" if t is None else f", {t / table:.2f} times"
        print(f"  {name}: {points}; t_1% {show(t)} (Table 6.4: {table}{ratio})")


def nonlinear() -> None:
    raw = yaml.safe_load(CONFIG.read_text())
    raw["name"] = "chapter6_nonlinear"
    cases = []
    for b, (indices, others) in NONLINEAR_WINDOWS.items():
        windows = [round(float(NONLINEAR_GRID[i]), 6) for i in indices]
        for d in (None, *range(others)):
            cases.append(
                {
                    "name": f"b_A={b:g} draw={'shipped' if d is None else d}",
                    "rig": {"linear": False, "fs": 400.0, "params": {"damping": b}},
                    "grid": {"window_lengths": windows},
                    "signals": draw_signals(d),
                }
            )
    raw["full"]["cases"] = cases
    found = crossings(raw, full=True)
    print("Nonlinear car, 400 Hz, deciding windows of Table 6.3's grid: best val. Δz MFFE [%]")
    for name, (t, curve) in found.items():
        points = ", ".join(f"{w:.2f} s: {v:.2f}" for w, v in sorted(curve.items()))
        # Below 1 % already at the first window run: the crossing lies at or before it.
        reach = f"<= {t:.2f}" if t is not None and t == min(curve) else show(t)
        print(f"  {name}: {points}; t_1%: {reach}")
    for b in NONLINEAR_WINDOWS:
        print(f"  Table 6.4, b_A = {b:g}: {TABLE_6_4[('nonlinear', b)]} s")


def rates() -> None:
    raw = yaml.safe_load(Path("configs/sampling_frequency.yaml").read_text())
    raw["name"] = "chapter6_rates"
    raw["full"]["cases"] = [
        {
            "name": f"{car} k_R={k:g} fs={fs:g}",
            "fs_model": fs,
            "rig": {"linear": car == "linear", "method": "rk45", "params": {"tyre_stiffness": k}},
        }
        for (car, k), grid in RATES.items()
        for fs in grid
    ]
    with tempfile.TemporaryDirectory() as tmp:
        results = run_raw(raw, Path(tmp), full=True)
    print("Rig at 1 kHz on the variable-step solver (rk45), T_w = 6 s: validation Δz MFFE [%]")
    for (car, k), grid in RATES.items():
        scores = [results["cases"][f"{car} k_R={k:g} fs={fs:g}"]["mffe"]["val"] for fs in grid]
        values = [v["spring_defl"] for v in scores]
        points = ", ".join(f"{fs:g} Hz: {v:.2f}" for fs, v in zip(grid, values))
        reach = first_reach(grid, values)
        # Below 1 % already at the lowest rate run: the crossing lies at or below it.
        shown = f"<= {reach:g}" if reach == grid[0] else show(reach)
        print(f"  {car} k_R = {k:g}: {points}; f_1% {shown} (Table 6.2: {TABLE_6_2[car, k]})")


# Table 2.1's default car (k_R = 80e3 N/m, b_A = 500 N s/m) in the dissertation's other
# studies: Table 5.15's stride-1 validation Δz at Table 5.16's window (1 kHz), and Table
# 6.2's f_1% at Table 6.1's window.
DEFAULT_CAR_WINDOWS = (round(0.1 + 22 * 5.9 / 24, 6), 6.0)  # Table 5.14's grid point, Table 6.1
TABLE_5_15_VAL = 0.22  # nonlinear, stride 1, val Δz [%] at 5.51 s, 1 kHz


def same_car() -> None:
    raw = yaml.safe_load(CONFIG.read_text())
    raw["name"] = "chapter6_same_car"
    nonlinear_500 = {"linear": False, "params": {"damping": 500.0}}
    raw["full"]["cases"] = [
        {
            "name": f"fs={fs:g}",
            "rig": {**nonlinear_500, "fs": fs},
            "grid": {"window_lengths": list(windows)},
        }
        for fs, windows in ((400.0, DEFAULT_CAR_WINDOWS), (1000.0, DEFAULT_CAR_WINDOWS[:1]))
    ]
    found = crossings(raw, full=True)
    rates_raw = yaml.safe_load(Path("configs/sampling_frequency.yaml").read_text())
    rates_raw["name"] = "chapter6_same_car_rates"
    rates_raw["full"]["cases"] = [
        {
            "name": "fs_model=400",
            "fs_model": 400.0,
            "rig": {"linear": False, "params": {"tyre_stiffness": 80000.0}},
            "grid": {"window_lengths": list(DEFAULT_CAR_WINDOWS)},
        }
    ]
    with tempfile.TemporaryDirectory() as tmp:
        run_raw(rates_raw, Path(tmp), full=True)
        resampled = best_per_window(Path(tmp) / "out" / f"grid_{slug('fs_model=400')}.csv")
    print("Table 2.1's default nonlinear car: best validation Δz MFFE [%] per window")
    rows = [
        ("Table 6.4's settings, rig at 400 Hz", found["fs=400"][1]),
        ("Table 6.4's settings, rig at 1 kHz", found["fs=1000"][1]),
        ("Table 6.1's procedure, rig at 1 kHz, model at 400 Hz", resampled),
    ]
    for label, curve in rows:
        points = ", ".join(f"{w:.2f} s: {v:.2f}" for w, v in sorted(curve.items()))
        print(f"  {label}: {points}")
    f_1 = TABLE_6_2["nonlinear", 80000.0]
    print(
        f"  Table 5.15 (1 kHz, stride 1): {TABLE_5_15_VAL} at 5.51 s; Table 6.2: 1 % reached at "
        f"{f_1} Hz with 6 s windows; Table 6.4 (400 Hz): above 1 % below "
        f"{TABLE_6_4['nonlinear', 500.0]} s"
    )


# The side run's model rates [Hz] per car: up to the crossings that decide Table 6.2.
READING_RATES = {"linear": (25.0, 37.5, 50.0, 118.0, 186.0), "nonlinear": RATE_GRID_NONLINEAR}


def both_readings(raw: dict) -> tuple[dict[str, float], dict[str, float]]:
    """Run the ``full:`` section of ``raw`` on two workers; per case, the validation Δz MFFE
    [%] of the final model (refit on training + validation) and of the search (the best L
    of its grid file, fitted on training alone)."""
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(2) as pool:
        results = run_raw(raw, Path(tmp), full=True, executor=pool)
        search = {
            name: min(best_per_window(Path(tmp) / "out" / f"grid_{slug(name)}.csv").values())
            for name in results["cases"]
        }
    refit = {name: c["mffe"]["val"]["spring_defl"] for name, c in results["cases"].items()}
    return refit, search


def both_points(
    grid: tuple[float, ...], names: list[str], refit: dict[str, float], search: dict[str, float]
) -> str:
    """``"<fs> Hz: <final model's> / <search's>"`` per rate of ``grid`` (case ``names``)."""
    return ", ".join(f"{fs:g} Hz: {refit[n]:.2f} / {search[n]:.2f}" for fs, n in zip(grid, names))


def readings() -> None:
    raw = yaml.safe_load(Path("configs/sampling_frequency.yaml").read_text())
    raw["name"] = "chapter6_readings"
    keep = {
        f"{car} k_R={k:g} fs={fs:g}"
        for car, grid in READING_RATES.items()
        for k in TYRES
        for fs in grid
    }
    raw["full"]["cases"] = [c for c in raw["full"]["cases"] if c["name"] in keep]
    refit, search = both_readings(raw)
    print("Rig at 1 kHz, T_w = 6 s: validation Δz MFFE [%], refit on training + validation /")
    print("fitted on training alone (the search), and f_1% [Hz] from each")
    for car, grid in READING_RATES.items():
        for k in reversed(TYRES):
            names = [f"{car} k_R={k:g} fs={fs:g}" for fs in grid]
            points = both_points(grid, names, refit, search)
            f_refit = first_reach(grid, [refit[n] for n in names])
            f_search = first_reach(grid, [search[n] for n in names])
            print(
                f"  {car} k_R = {k:g}: {points}; f_1% {show(f_refit)} / {show(f_search)} "
                f"(Table 6.2: {show(TABLE_6_2[car, k])})"
            )


# Per nonlinear k_R: the model rates [Hz] run on every draw of ``tyre_draws``.
TYRE_DRAW_RATES = {5000.0: (118.0, 186.0), 10000.0: (118.0, 186.0)}


def tyre_draws(draws: int = 9) -> None:
    raw = yaml.safe_load(Path("configs/sampling_frequency.yaml").read_text())
    raw["name"] = "chapter6_tyre_draws"
    raw["full"]["cases"] = [
        {
            "name": f"k_R={k:g} fs={fs:g} draw={'shipped' if d is None else d}",
            "fs_model": fs,
            "rig": {"linear": False, "params": {"tyre_stiffness": k}},
            "signals": draw_signals(d),
        }
        for k, grid in TYRE_DRAW_RATES.items()
        for d in (None, *range(draws))
        for fs in grid
    ]
    refit, search = both_readings(raw)
    print("Nonlinear car, rig at 1 kHz, T_w = 6 s: validation Δz MFFE [%] per APRBS draw,")
    print("the final model's / the search's")
    for k, grid in TYRE_DRAW_RATES.items():
        for d in (None, *range(draws)):
            label = "shipped" if d is None else d
            names = [f"k_R={k:g} fs={fs:g} draw={label}" for fs in grid]
            points = both_points(grid, names, refit, search)
            print(f"  k_R = {k:g}, draw {label}: {points}")
        print(f"  Table 6.2, k_R = {k:g}: f_1% {TABLE_6_2.get(('nonlinear', k))}")


BLOCKS = {
    "dead": dead,
    "record": record,
    "floor": floor,
    "solver": solver,
    "solver350": solver350,
    "solver_nonlinear": solver_nonlinear,
    "draws": draws,
    "dead_draws": dead_draws,
    "dead_nonlinear": dead_nonlinear,
    "dead_nonlinear_draws": lambda: dead_nonlinear(DEAD_NONLINEAR_DRAWS),
    "nonlinear": nonlinear,
    "max_lag": max_lag,
    "step_record": step_record,
    "rates": rates,
    "tyre_draws": tyre_draws,
    "same_car": same_car,
    "readings": readings,
}


def main(names: list[str] | None = None) -> None:
    run_blocks(BLOCKS, list(sys.argv[1:] if names is None else names))


if __name__ == "__main__":
    main()
