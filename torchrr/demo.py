"""``make demo``: response reconstruction of the nonlinear quarter car, end to end.

The main job on its embedded default (dissertation ch. 4 and 7.1):

1. simulate the nonlinear quarter car (k_NL = 1.28e7 N/m^3, Table 2.1) measuring the sprung
   acceleration and the spring deflection;
2. drive it with APRBS training and validation sets (Table 5.1) and an ISO 8608 test road
   (class D at 20 m/s; Table 5.2's values are not in the text), each padded with dead time
   (section 4.1.4);
3. cross-validate ADA + Ridge (stride 1) and, as the baseline, non-overlapping SBTR, scoring
   every candidate by validation output MFFE through the rig (section 4.4);
4. print the MFFE table (drive and each sensor; training, validation and test) and save a
   PNG of the reconstructed test response;
5. beyond the dissertation: correct the ADA-Ridge test drive iteratively on the rig
   (:func:`torchrr.iterate.iterate`, at most ``--iterations`` corrections to 0.5 %) and
   compare one-shot and iterated responses by durability measures (pseudo-damage ratios
   from rainflow counting, :func:`torchrr.metrics.compare`).

Reduced from the dissertation so that the job takes a few minutes on two cores: 100 Hz
instead of 1 kHz (the car's modes are at about 0.8 and 13 Hz, and section 6.1 shows the rate
can be reduced far below 1 kHz), and 6 ADA window lengths in [1, 6] s instead of 25.

Why this road: a linear inverse fitted on the +-0.1 m APRBS learns the stiffened regime of
the cubic spring, and a window must infer the slow (< 2 Hz) road content from its whole
length. A class C road at 10 m/s has a tenth of the training deflection and most of its
energy below 0.5 Hz, and its test error is several times the validation error. Class D at
72 km/h stays inside the training range (|u| < 0.1 m) while exercising the same regime.

Run ``python -m torchrr.demo --help`` for options.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from torchrr._files import atomic_write
from torchrr.functional import mffe
from torchrr.iterate import iterate
from torchrr.metrics import compare
from torchrr.rig import QuarterCar, QuarterCarParams
from torchrr.scoring import evaluate
from torchrr.selection import grid_search
from torchrr.signals import aprbs, iso8608, pad

SENSORS = ("sprung_acc", "spring_defl")
#: ISO 8608 class D at 72 km/h: its peaks stay inside the +-0.1 m APRBS training range while
#: its amplitudes reach the stiffened regime the APRBS trains on.
ROAD_CLASS, ROAD_SPEED = "D", 20.0


def build_sets(
    rig: QuarterCar,
    *,
    dead_time: float,
    seed: int,
    road_class: str = ROAD_CLASS,
    road_speed: float = ROAD_SPEED,
) -> dict[str, tuple]:
    """APRBS training (26.3 s) and validation (15.9 s) sets and a 10 s road (section 5.1)."""
    fs = rig.fs
    drives = {
        "train": aprbs(26.3, fs, seed=seed),
        "val": aprbs(15.9, fs, seed=seed + 1),
        # Spatial band 0.01-10 cycles/m (section 4.1.2), cut at the Nyquist rate.
        "test": iso8608(
            10.0,
            fs,
            road_class=road_class,
            speed=road_speed,
            band=(0.01, min(10.0, fs / (2 * road_speed))),
            seed=seed + 2,
        ),
    }
    sets = {}
    for name, u in drives.items():
        u, mask = pad(u, dead_time, fs)
        sets[name] = (u, rig(u), mask)
    return sets


def format_table(
    rows: list[tuple[str, str, dict[str, float]]], columns: list[str], digits: int = 2
) -> str:
    """A Markdown table of MFFE [%] rows ``(method, set, {column: value})``."""
    head = "| method | set | " + " | ".join(columns) + " |"
    rule = "|" + "---|" * (len(columns) + 2)
    body = [
        f"| {m} | {s} | " + " | ".join(f"{v[c]:.{digits}f}" for c in columns) + " |"
        for m, s, v in rows
    ]
    return "\n".join([head, rule, *body])


def plot_test(path: Path, fs: float, sets: dict, results: dict, mask: torch.Tensor) -> None:
    """Test responses and drives: target against each method's reconstruction (cf. Fig. 7.3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u, z, _ = sets["test"]
    t = torch.arange(z.shape[-1]) / fs
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    labels = ["drive u [m]", "sprung acc. [m/s^2]", "spring defl. [m]"]
    targets = [u[0, 0], z[0, 0], z[0, 1]]
    for ax, label, target, idx in zip(axes, labels, targets, [None, 0, 1]):
        ax.plot(t, target, "k", lw=1.2, label="target")
        for name, res in results.items():
            sig = res["u_hat"][0, 0] if idx is None else res["z_hat"][0, idx]
            ax.plot(t, sig, lw=0.9, label=name)
        ax.set_ylabel(label)
        ax.axvspan(0, float(t[mask][0]), color="0.9")
        ax.axvspan(float(t[mask][-1]), float(t[-1]), color="0.9")
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Nonlinear quarter car: test road reconstruction (grey: dead time)")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120))
    plt.close(fig)


def iterate_test(rig: QuarterCar, sets: dict, one_shot: dict, iterations: int) -> tuple:
    """Iterate the one-shot test drive on the rig; MFFE rows and damage ratios of both."""
    u, z, mask = sets["test"]
    res = iterate(rig, one_shot["model"], z, u0=one_shot["u_hat"], mask=mask, max_iter=iterations)
    u_err = float(mffe(u, res.drive, mask).mean())
    row = (f"ADA-Ridge + {res.iteration} iteration(s)", "test", {"u": u_err, **res.mffe})
    damage = {}
    for name, z_hat in (("ADA-Ridge", one_shot["z_hat"]), (row[0], res.response)):
        table = compare(z, z_hat, rig.fs, mask=mask, sensors=SENSORS)
        damage[name] = {
            f"{r['channel']} b={b}": r[f"damage_b{b}"] for r in table.rows for b in (3, 5, 8)
        }
    return row, damage, {"u_hat": res.drive, "z_hat": res.response}, res


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fs", type=float, default=100.0, help="rig and model rate [Hz]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dead-time", type=float, default=1.0, help="padding [s]")
    parser.add_argument("--out", type=Path, default=Path("demo_output"))
    parser.add_argument("--road-class", default=ROAD_CLASS, help="ISO 8608 class of the test")
    parser.add_argument("--road-speed", type=float, default=ROAD_SPEED, help="[m/s]")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument(
        "--iterations", type=int, default=3, help="drive corrections after the one-shot drive"
    )
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    rig = QuarterCar(QuarterCarParams(), sensors=SENSORS, fs=args.fs)
    sets = build_sets(
        rig,
        dead_time=args.dead_time,
        seed=args.seed,
        road_class=args.road_class,
        road_speed=args.road_speed,
    )
    train, val = sets["train"][:2], sets["val"][:2]
    val_mask = sets["val"][2]
    fs = args.fs

    searches = {
        "ADA-Ridge": dict(
            window_sizes=[round(fs * t) for t in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)],
            merges=("ada",),
            regressors=("ridge",),
        ),
        "none-SBTR": dict(
            window_sizes=[round(fs * t) for t in torch.linspace(0.1, 6.0, 25).tolist()],
            merges=("none",),
            regressors=("sbtr",),
        ),
    }
    results, rows, chosen = {}, [], {}
    for name, spec in searches.items():
        found = grid_search(
            rig, train=train, val=val, val_mask=val_mask, verbose=not args.quiet, **spec
        )
        b = found.best
        chosen[name] = (
            f"T_w = {b['window_size'] / fs:.2f} s, stride {b['stride']}, "
            f"{b['regularisation']} = {b['value']:.4g} (of L_max {b['max_components']}), "
            f"{found.timings['total']:.1f} s"
        )
        for set_name, (u, z, mask) in sets.items():
            scored = evaluate(rig, found.model, u, z, mask=mask)
            rows.append((name, set_name, {**scored["input"], **scored["output"]}))
            if set_name == "test":
                results[name] = {**scored, "model": found.model}

    print("\nChosen by validation output MFFE (cost: spring_defl):")
    for name, text in chosen.items():
        print(f"  {name}: {text}")
    print("\nMFFE [%] (dead time excluded)\n")
    damage = {}
    if args.iterations > 0:
        row, damage, signals, res = iterate_test(rig, sets, results["ADA-Ridge"], args.iterations)
        rows.append(row)
        results[row[0]] = signals
    print(format_table(rows, ["u", *SENSORS]))
    if damage:
        print(f"\nIteration stopped: {res.reason}. Pseudo-damage ratios (achieved / target):\n")
        columns = list(next(iter(damage.values())))
        print(format_table([(m, "test", d) for m, d in damage.items()], columns, digits=3))
    args.out.mkdir(parents=True, exist_ok=True)
    figure = args.out / "demo_test_reconstruction.png"
    plot_test(figure, fs, sets, results, sets["test"][2])
    print(f"\nSaved {figure}  (total {time.perf_counter() - t0:.1f} s)")
    return {"rows": rows, "chosen": chosen, "damage": damage}


if __name__ == "__main__":
    main()
