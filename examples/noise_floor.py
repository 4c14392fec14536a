"""Which deviation eq. 5.25 scales: the noise floor of Table 5.18's noisy ADA rows.

Eq. 5.25 adds Gaussian noise of eta % of each channel's standard deviation. ``add_noise``
takes that deviation over the whole recorded record, and our records carry the dead time of
section 4.1.4 at each end (as long as the longest window, about 6 s), so against the scored
samples the noise is smaller than eta % of their own deviation. A reconstruction scored
against a noisy recording sits near that recording's noise floor, the MFFE of the noisy
against the clean recording (section 7.2, ``noise_draw.py``), so the floor sets the level of
the noisy rows.

For the noisy ADA cases of ``configs/integration.yaml`` (raw accelerations, and the
velocities and displacements integrated from them) this script records every set as the
runner does, and again with ``noise.deviation: scored``, which scales the same draw on every
record's accelerations, channel by channel, to eta % of the deviation over the scored
samples alone; the integration chain then runs on it as in the runner (section 5.6.1: the
noise enters before any integration). It prints both floors at 50 Hz and at the ``full:``
section's 1 kHz, where a random walk integrated from the same relative noise is smaller, and
refits a study's chosen cell (on training + validation as the runner does) on records noised
each way. Each reconstruction is scored against the noisy recording it was reconstructed
from (the study's rows), against the clean one, and against an independent recording of the
same drive (a fresh draw of the same noise, as ``noise_draw.py`` does).

Blocks: ``floors`` (seconds); ``floor_draws``, the velocities' 1 kHz floor over 40 noise
draws (about a minute); ``refit_50hz`` and ``refit_1khz``, the raw accelerations'
50 Hz cell (4.82 s, L = 241) and the 1 kHz side run's (5.51 s, L = 5508; about 16
minutes); ``velocity_50hz`` and ``velocity_1khz``, the velocities' 50 Hz cell (6 s,
L = 300) and their 1 kHz side run's (6 s, L = 1385 of 6000; about 21 minutes, 13 GB).

Run: ``python examples/noise_floor.py`` (about 40 minutes on 2 cores), or name a block:
``python examples/noise_floor.py floors refit_50hz``.
"""

from __future__ import annotations

import copy
import dataclasses
import sys

import torch
from _blocks import percents, run_blocks

from torchrr import ReconstructionPath
from torchrr.experiments import load_config
from torchrr.experiments.config import SETS, dead_time
from torchrr.experiments.runner import build_systems, record_set, simulate_sets
from torchrr.functional import mffe
from torchrr.nn import SBTR
from torchrr.scoring import evaluate
from torchrr.signals import add_noise

CONFIG = "configs/integration.yaml"
CASES = {
    "raw": "Raw Acceleration: ADA, Noisy",
    "velocity": "Velocity: ADA, Noisy",
    "displacement": "Displacement: ADA, Noisy",
}
SCALES = ("record", "scored")  # the deviation eq. 5.25 scales: whole record, scored samples
OTHER_DRAW = 500  # seed of the independent recordings' noise
_STRUCTURED = SBTR(decomposition="structured", rtol=1e-5)
# The chosen cells, (case, full): window samples, regressor, latent variables. At 50 Hz the
# study's; at 1 kHz the side runs' (the full section's case on its grid's three longest
# windows, 5.51-6 s).
CELLS = {
    ("raw", False): (241, SBTR(), 241),
    ("raw", True): (5508, _STRUCTURED, 5508),
    ("velocity", False): (300, SBTR(), 300),
    ("velocity", True): (6000, _STRUCTURED, 1385),
}
# Table 5.18's noisy ADA rows: train, val, test; sprung / unsprung [%].
TABLE_5_18 = {
    "raw": {"train": (3.09, 3.36), "val": (2.55, 2.69), "test": (2.83, 2.92)},
    "velocity": {"train": (13.63, 5.62), "val": (4.93, 1.16), "test": (5.04, 5.04)},
    "displacement": {"train": (94.49, 212.24), "val": (3.19, 8.73), "test": (136.49, 36.85)},
}


def recordings(full: bool, case: str = "raw") -> tuple[dict, object, dict[str, dict]]:
    """One case's records as the runner simulates them, each with its noise both ways.

    Args:
        full: the ``full:`` section (1 kHz) instead of the default (50 Hz).
        case: a key of :data:`CASES`.

    Returns:
        ``(run, systems, sets)``, each set holding ``"u"``, ``"mask"``, ``"z_clean"``,
        ``"z_record"`` / ``"z_scored"`` (the runner's noisy recording, and the runner's with
        ``noise.deviation: scored``: the same draw, scaled to eta % of the scored samples'
        deviation) and ``"other_record"`` / ``"other_scored"`` (an independent recording at
        each scale), all after the case's sensor chain.
    """
    run = dict(load_config(CONFIG, full=full)["runs"][CASES[case]])
    systems = build_systems(run)
    sets = simulate_sets(run, systems, dead_time(run), 0, 0)
    scored_run = {**run, "noise": {**run["noise"], "deviation": "scored"}}
    scored_sets = simulate_sets(scored_run, systems, dead_time(run), 0, 0)
    sensors_only = dataclasses.replace(systems, chain=lambda z: z)  # the physical sensors
    percent = float(run["noise"]["percent"])
    generator = torch.Generator().manual_seed(OTHER_DRAW)
    for name in SETS:
        s = sets[name]
        _, raw = record_set(run, sensors_only, name, s["u"])
        s["z_record"], s["z_scored"] = s["z"], scored_sets[name]["z"]
        draw = generator.get_state()  # one independent draw, at both scales
        s["other_record"] = systems.chain(add_noise(raw, percent, generator=generator))
        generator.set_state(draw)
        other = add_noise(raw, percent, generator=generator, mask=s["mask"])
        s["other_scored"] = systems.chain(other)
    return run, systems, sets


def floors(cases: tuple[str, ...] = tuple(CASES)) -> dict[tuple[str, float, str, str], list]:
    """Noise floor [%] per case, rate, set and scale (both sensors)."""
    found = {}
    for case in cases:
        for full in (False, True):
            run, _, sets = recordings(full, case)
            fs = float(run["rig"]["fs"])
            for name, s in sets.items():
                for scale in SCALES:
                    gap = mffe(s["z_clean"], s[f"z_{scale}"], s["mask"])[0].tolist()
                    found[case, fs, name, scale] = gap
                row = " | ".join(
                    f"{scale} {percents(found[case, fs, name, scale])}" for scale in SCALES
                )
                print(
                    f"{case}, {fs:g} Hz, {name}: noise floor [%] by deviation: {row} "
                    f"(Table 5.18's row: {percents(TABLE_5_18[case][name])})",
                    flush=True,
                )
    return found


def floor_draws(case: str = "velocity", full: bool = True, draws: int = 40) -> dict:
    """The shipped noise floor (whole-record deviation) over ``draws`` noise draws: the
    runner's repeat seeds 0, 1, ..., the first the study's own. An integrated noise is a
    random walk, so one draw's floor says little about another's.

    Returns:
        ``{set: tensor (draws, sensors)}`` of floors [%].
    """
    run = dict(load_config(CONFIG, full=full)["runs"][CASES[case]])
    systems = build_systems(run)
    sets = simulate_sets(run, systems, dead_time(run), 0, 0)
    fs = float(run["rig"]["fs"])
    found = {}
    for name, s in sets.items():
        rows = []
        for offset in range(draws):
            z, z_clean = record_set(run, systems, name, s["u"], offset)
            rows.append(mffe(z_clean, z, s["mask"])[0])
        found[name] = torch.stack(rows)
        low, mid, high = torch.quantile(
            found[name], torch.tensor([0.05, 0.5, 0.95], dtype=found[name].dtype), dim=0
        )
        table = torch.tensor(TABLE_5_18[case][name])
        below = (found[name] < table).sum(0).tolist()
        print(
            f"{case}, {fs:g} Hz, {name}: noise floor [%] over {draws} draws: median "
            f"{percents(mid)}, 5-95 % {percents(low)} to {percents(high)}, shipped draw "
            f"{percents(found[name][0])}; draws below Table 5.18's {percents(table)}: "
            f"{' / '.join(map(str, below))}",
            flush=True,
        )
    return found


def refit(full: bool = False, case: str = "raw") -> dict[tuple[str, str, str], list[float]]:
    """The chosen cell (:data:`CELLS`) refit on records noised each way: output MFFE [%] per
    scale, set and reference (``"noisy"``: the recording it is reconstructed from,
    ``"clean"``, ``"other"``: an independent recording)."""
    run, systems, sets = recordings(full, case)
    fs = float(run["rig"]["fs"])
    size, regressor, latent = CELLS[case, full]
    found = {}
    for scale in SCALES:
        z = {name: s[f"z_{scale}"] for name, s in sets.items()}
        path = ReconstructionPath(size, copy.deepcopy(regressor), merge="ada")
        path.fit([sets["train"]["u"], sets["val"]["u"]], [z["train"], z["val"]])
        model = path.reconstructor(latent)
        for name, s in sets.items():
            res = evaluate(systems.lab, model, s["u"], z[name], mask=s["mask"])
            found[scale, name, "noisy"] = [res["output"][c] for c in systems.sensors]
            for reference, key in (("clean", "z_clean"), ("other", f"other_{scale}")):
                score = mffe(s[key], res["z_hat"], s["mask"])[0].tolist()
                found[scale, name, reference] = score
            print(
                f"{case}, {fs:g} Hz, noise by the {scale} deviation, {name} [%]: against the "
                f"noisy recording {percents(found[scale, name, 'noisy'])}, the clean "
                f"{percents(found[scale, name, 'clean'])}, an independent one "
                f"{percents(found[scale, name, 'other'])} (Table 5.18: "
                f"{percents(TABLE_5_18[case][name])})",
                flush=True,
            )
    return found


BLOCKS = {
    "floors": floors,
    "floor_draws": floor_draws,
    "refit_50hz": refit,
    "refit_1khz": lambda: refit(full=True),
    "velocity_50hz": lambda: refit(case="velocity"),
    "velocity_1khz": lambda: refit(full=True, case="velocity"),
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
