"""Which deviation eq. 5.25 scales: the noise floor of Table 5.18's noisy raw accelerations.

Eq. 5.25 adds Gaussian noise of eta % of each channel's standard deviation. ``add_noise``
takes that deviation over the whole recorded record, and our records carry the dead time of
section 4.1.4 at each end (as long as the longest window, about 6 s), so against the scored
samples the noise is smaller than eta % of their own deviation. A reconstruction scored
against a noisy recording sits near that recording's noise floor, the MFFE of the noisy
against the clean recording (section 7.2, ``noise_draw.py``), so the floor sets the level of
the noisy rows.

For the case ``Raw Acceleration: ADA, Noisy`` of ``configs/integration.yaml`` this script
takes the runner's own noise draw on every record and rescales it, channel by channel, to
eta % of the deviation over the scored samples alone; the draw is the same, only its scale
differs. It prints both floors at 50 Hz and at the ``full:`` section's 1 kHz, and refits the
50 Hz study's chosen cell (4.82 s, L = 241, on training + validation as the runner does) on
records noised each way. Each reconstruction is scored against the noisy recording it was
reconstructed from (the study's rows), against the clean one, and against an independent
recording of the same drive (a fresh draw of the same noise, as ``noise_draw.py`` does).

The 1 kHz side run's cell is refit the same way (``refit_1khz``).

Run: ``python examples/noise_floor.py`` (about 17 minutes on 2 cores, all but a minute of it
``refit_1khz``), or name a block: ``python examples/noise_floor.py floors refit_50hz``.
"""

from __future__ import annotations

import copy
import sys

import torch
from _blocks import percents, run_blocks

from torchrr import ReconstructionPath
from torchrr.experiments import load_config
from torchrr.experiments.config import dead_time
from torchrr.experiments.runner import build_systems, simulate_sets
from torchrr.functional import mffe
from torchrr.nn import SBTR
from torchrr.scoring import evaluate

CONFIG = "configs/integration.yaml"
CASE = "Raw Acceleration: ADA, Noisy"
SCALES = ("record", "scored")  # the deviation eq. 5.25 scales: whole record, scored samples
OTHER_DRAW = 500  # seed of the independent recordings' noise
# The chosen cells, window samples and latent variables: the 50 Hz study's, and the 1 kHz
# side run's (the full section's case on its grid's three longest windows, 5.51-6 s).
CELLS = {False: (241, SBTR(), 241), True: (5508, SBTR(decomposition="structured", rtol=1e-5), 5508)}
# Table 5.18's noisy raw-acceleration ADA row: train, val, test; sprung / unsprung [%].
TABLE_5_18 = {"train": (3.09, 3.36), "val": (2.55, 2.69), "test": (2.83, 2.92)}


def recordings(full: bool) -> tuple[dict, object, dict[str, dict]]:
    """The case's records as the runner simulates them, each with its noise both ways.

    Returns:
        ``(run, systems, sets)``, each set holding ``"u"``, ``"mask"``, ``"z_clean"``,
        ``"z_record"`` / ``"z_scored"`` (the runner's noisy recording, and its noise
        rescaled to eta % of the scored samples' deviation) and ``"other_record"`` /
        ``"other_scored"`` (an independent recording at each scale).
    """
    run = dict(load_config(CONFIG, full=full)["runs"][CASE])
    if run["transform"] is not None:
        raise ValueError("the rescaling is written for untransformed sensors")
    systems = build_systems(run)
    sets = simulate_sets(run, systems, dead_time(run), 0, 0)
    eta = float(run["noise"]["percent"]) / 100.0
    generator = torch.Generator().manual_seed(OTHER_DRAW)
    for s in sets.values():
        clean, mask = s["z_clean"], s["mask"]
        noise = s["z"] - clean
        whole = clean.std(-1, correction=0, keepdim=True)  # add_noise's deviation
        scored = clean[..., mask].std(-1, correction=0, keepdim=True)
        s["z_record"], s["z_scored"] = s["z"], clean + noise * (scored / whole)
        other = torch.randn(clean.shape, generator=generator, dtype=clean.dtype)
        s["other_record"], s["other_scored"] = (
            clean + eta * whole * other,
            clean + eta * scored * other,
        )
    return run, systems, sets


def floors() -> dict[tuple[float, str, str], list[float]]:
    """Noise floor [%] per rate, set and scale (both sensors)."""
    found = {}
    for full in (False, True):
        run, _, sets = recordings(full)
        fs = float(run["rig"]["fs"])
        for name, s in sets.items():
            for scale in SCALES:
                gap = mffe(s["z_clean"], s[f"z_{scale}"], s["mask"])[0].tolist()
                found[fs, name, scale] = gap
            row = " | ".join(f"{scale} {percents(found[fs, name, scale])}" for scale in SCALES)
            print(f"{fs:g} Hz {name} noise floor [%] by deviation: {row}", flush=True)
    return found


def refit(full: bool = False) -> dict[tuple[str, str, str], list[float]]:
    """The chosen cell (:data:`CELLS`) refit on records noised each way: output MFFE [%] per
    scale, set and reference (``"noisy"``: the recording it is reconstructed from,
    ``"clean"``, ``"other"``: an independent recording)."""
    run, systems, sets = recordings(full)
    fs = float(run["rig"]["fs"])
    size, regressor, latent = CELLS[full]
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
                f"{fs:g} Hz, noise by the {scale} deviation, {name} [%]: against the noisy "
                f"recording {percents(found[scale, name, 'noisy'])}, the clean "
                f"{percents(found[scale, name, 'clean'])}, an independent one "
                f"{percents(found[scale, name, 'other'])} (Table 5.18: "
                f"{percents(TABLE_5_18[name])})",
                flush=True,
            )
    return found


BLOCKS = {"floors": floors, "refit_50hz": refit, "refit_1khz": lambda: refit(full=True)}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
