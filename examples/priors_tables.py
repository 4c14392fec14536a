"""A priori hyper-parameter tables of dissertation chapter 6 (Tables 6.2 and 6.4).

Computes, with :mod:`torchrr.priors`:

- Table 6.2: the step-test frequency suggestion f_step = 1/T_c of both masses, and the first
  minimum of phi(z, z) and phi(z^2, z^2) (eq. 6.1) of the sprung acceleration and spring
  deflection under the training APRBS, for several tyre stiffnesses k_R;
- Table 6.4: the 95 % and 99 % settling times of both masses' step responses, and the
  window suggestion t_phi(u, z) (last lag of |phi(u, z)| outside +-1.96/sqrt(N)), for
  several damping constants b_A;

and, when the study results exist, the ratios r_f = [f_1% / f_method] (eq. 6.2) and
r_t = [t_1% / t_method] (eq. 6.3; inverted, marked *, when t_method > t_1%), rounded up as
the dissertation's tables are, with f_1% and t_1% read from ``runs/sampling_frequency``
and ``runs/window_length``: the lowest model rate or shortest window at which the
validation spring-deflection MFFE is at most 1 %, linearly interpolated between grid points
(``-`` when the grid never reaches 1 %).

Run: ``python examples/priors_tables.py [--fs 1000] [--runs runs] [--out FILE.md]``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import torch
from _blocks import best_per_window, first_reach

from torchrr.experiments.files import slug
from torchrr.priors import autocorrelation_frequency, correlation_window_length, step_response_times
from torchrr.rig import QuarterCar, QuarterCarParams
from torchrr.signals import aprbs

K_R = (80000.0, 40000.0, 20000.0, 10000.0, 5000.0)
B_A = (125.0, 250.0, 500.0, 1000.0, 2000.0)
SENSORS = ("sprung_acc", "spring_defl")


def _params(linear: bool, **fields: float) -> QuarterCarParams:
    p = QuarterCarParams(**fields)
    return p.linear() if linear else p


def _aprbs_response(params: QuarterCarParams, fs: float) -> tuple[torch.Tensor, torch.Tensor]:
    # The training APRBS of Table 5.1 / Fig. 5.1a, as in the studies' configs.
    u = aprbs(26.3, fs, hold=0.2, max_rate=10.0, low=-0.1, high=0.1, seed=0)
    with torch.no_grad():
        z = QuarterCar(params, sensors=SENSORS, fs=fs)(u)
    return u, z


def _ratio(target: float | None, method: float, *, allow_inverse: bool = False) -> str:
    # Rounded up, as Table 6.4's caption says and both tables' numbers show (67.39 / 62.50 is
    # printed as 2 in Table 6.2), though the text of eq. 6.2 says the nearest integer.
    if target is None or not math.isfinite(method) or method <= 0:
        return "-"
    r = target / method
    if allow_inverse and r < 1:
        return f"{math.ceil(1 / r)}*"
    return str(math.ceil(r))


def f_one_percent(runs: Path) -> dict[tuple[str, float], float | None]:
    """f_1% per (linear|nonlinear, k_R) from the sampling-frequency study's results: the
    final model's validation MFFE (refit on training + validation). t_1% below is read from
    the search's grid files; ``chapter6_crossings.py readings`` gives f_1% both ways."""
    path = runs / "sampling_frequency" / "results.json"
    if not path.is_file():
        return {}
    doc = json.loads(path.read_text())
    curves: dict[tuple[str, float], tuple[list[float], list[float]]] = {}
    for name, case in doc["cases"].items():
        lin, kr, fs = name.split()
        key = (lin, float(kr.split("=")[1]))
        xs, ys = curves.setdefault(key, ([], []))
        xs.append(float(fs.split("=")[1]))
        ys.append(case["mffe"]["val"]["spring_defl"])
    return {k: first_reach(*v) for k, v in curves.items()}


def t_one_percent(runs: Path) -> dict[tuple[str, float], float | None]:
    """t_1% per (linear|nonlinear, b_A) from the window-length study's grid files."""
    path = runs / "window_length" / "results.json"
    if not path.is_file():
        return {}
    doc = json.loads(path.read_text())
    out: dict[tuple[str, float], float | None] = {}
    for name in doc["cases"]:
        lin, b = name.split()
        grid = runs / "window_length" / f"grid_{slug(name)}.csv"
        if not grid.is_file():
            out[(lin, float(b.split("=")[1]))] = None
            continue
        best = best_per_window(grid)
        out[(lin, float(b.split("=")[1]))] = first_reach(list(best), list(best.values()))
    return out


def table_6_2(fs: float, f1: dict) -> str:
    lines = [
        "| case | k_R | f_step z_R | r_f | f_step z_A | r_f | f_phi(z,z) acc | r_f "
        "| f_phi(z,z) defl | r_f | f_phi(z2,z2) acc | r_f | f_phi(z2,z2) defl | r_f | f_1% |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for lin in ("linear", "nonlinear"):
        for kr in K_R:
            p = _params(lin == "linear", tyre_stiffness=kr)
            step = step_response_times(p, fs=fs, duration=10.0)
            _, z = _aprbs_response(p, fs)
            lin_f = autocorrelation_frequency(z, fs)[0].tolist()
            sq_f = autocorrelation_frequency(z, fs, squared=True)[0].tolist()
            target = f1.get((lin, kr))
            figs = [step["unsprung"].frequency, step["sprung"].frequency, *lin_f, *sq_f]
            cells = [f"{f:.2f} | {_ratio(target, f)}" for f in figs]
            t = "-" if target is None else f"{target:.1f}"
            lines.append(f"| {lin} | {kr:.0f} | " + " | ".join(cells) + f" | {t} |")
    return "\n".join(lines)


def table_6_4(fs: float, t1: dict) -> str:
    lines = [
        "| case | b_A | t95 z_R | r_t | t95 z_A | r_t | t99 z_R | r_t | t99 z_A | r_t "
        "| t_phi(u,z) acc | r_t | t_phi(u,z) defl | r_t | t_1% |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for lin in ("linear", "nonlinear"):
        for b in B_A:
            p = _params(lin == "linear", damping=b)
            step = step_response_times(p, fs=fs, duration=10.0)
            u, z = _aprbs_response(p, fs)
            corr = correlation_window_length(u, z, fs)[0, 0].tolist()
            target = t1.get((lin, b))
            figs = [
                step["unsprung"].settling_95,
                step["sprung"].settling_95,
                step["unsprung"].settling_99,
                step["sprung"].settling_99,
            ]
            cells = [f"{t:.2f} | {_ratio(target, t)}" for t in figs]
            cells += [f"{t:.2f} | {_ratio(target, t, allow_inverse=True)}" for t in corr]
            tt = "-" if target is None else f"{target:.2f}"
            lines.append(f"| {lin} | {b:.0f} | " + " | ".join(cells) + f" | {tt} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fs", type=float, default=1000.0, help="rate of the prior tests [Hz]")
    parser.add_argument("--runs", type=Path, default=Path("runs"), help="study output root")
    parser.add_argument("--out", type=Path, default=None, help="write Markdown here")
    args = parser.parse_args(argv)
    f1, t1 = f_one_percent(args.runs), t_one_percent(args.runs)
    text = "\n\n".join(
        [
            f"## Table 6.2: sampling-rate suggestions [Hz] (prior tests at {args.fs:g} Hz)",
            table_6_2(args.fs, f1),
            f"## Table 6.4: window-length suggestions [s] (prior tests at {args.fs:g} Hz)",
            table_6_4(args.fs, t1),
            "r_f = ceil(f_1% / f_method) (eq. 6.2), r_t = ceil(t_1% / t_method) (eq. 6.3); "
            "* marks an inverted ratio. f_1% and t_1% come from the studies in "
            f"{args.runs}/ (validation spring-deflection MFFE <= 1 %); '-' where not reached.",
        ]
    )
    if args.out is not None:
        tmp = args.out.with_suffix(args.out.suffix + ".tmp")
        tmp.write_text(text + "\n")
        tmp.replace(args.out)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
