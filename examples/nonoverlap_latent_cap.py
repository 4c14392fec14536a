"""SBTR's latent cap on non-overlapping windows: the isolating experiment of docs/results.md.

Tables 5.3-5.4 (``configs/nonoverlap_sbtr.yaml``) use SBTR with ``L_x = L_y`` (section 3.3),
so the latent count is capped at the rank of the drive windows, ``s``. A window of the linear
car's responses also carries the car's state at the window's start (four states), so its
window matrix has rank ``s + 4``, and an exact inverse needs all of them. This script refits
the same cells on training + validation, as the runner does, with SBTR at its cap and with
PCR at ``L = s`` and at every latent variable, and prints how much of the window matrix the
cap leaves out.

At 50 Hz the four directions left out carry a singular value of about 1e-2 of the largest;
at 1 kHz (with a hold not commensurate with the window, see docs/results.md) about 4e-8.

Run: ``python examples/nonoverlap_latent_cap.py`` (a few seconds).
"""

from __future__ import annotations

import warnings

import torch

from torchrr import ReconstructionPath
from torchrr.experiments import load_config
from torchrr.experiments.runner import build_systems, simulate_sets
from torchrr.functional import unfold
from torchrr.nn import PCR, SBTR
from torchrr.scoring import evaluate

CONFIG = "configs/nonoverlap_sbtr.yaml"


def window_spectrum(z_fit: list[torch.Tensor], size: int) -> torch.Tensor:
    """Singular values of the z-scored non-overlapping response windows."""
    X = torch.cat([unfold(z, size, size).reshape(-1, z.shape[1] * size) for z in z_fit])
    X = (X - X.mean(0)) / X.std(0)
    return torch.linalg.svdvals(X)


def cap_experiment(window_length: float, *, full: bool, hold: float | None = None) -> None:
    cfg = load_config(CONFIG, full=full)
    run = dict(cfg["runs"]["Abs. Disp."])
    if hold is not None:
        signals = dict(run["signals"])
        for name in ("train", "val"):
            signals[name] = dict(signals[name], hold=hold)
        run["signals"] = signals
    fs = float(run["rig"]["fs"])
    size = round(window_length * fs)
    systems = build_systems(run)
    # The study's dead time: "auto", the longest window (6 s) plus two samples.
    sets = simulate_sets(run, systems, 6.0 + 2.0 / fs, 0, 0)
    u_fit = [sets["train"]["u"], sets["val"]["u"]]
    z_fit = [sets["train"]["z"], sets["val"]["z"]]

    sv = window_spectrum(z_fit, size)
    rank = int((sv > 1e-12 * sv[0]).sum())
    left_out = float(sv[size:rank].square().sum() / sv[:rank].square().sum())
    print(
        f"{fs:g} Hz, hold {hold or run['signals']['train']['hold']} s, T_w {window_length} s "
        f"(s = {size}): rank of the response windows {rank}; beyond the cap s: "
        f"s_(s+1) / s_1 = {float(sv[size] / sv[0]):.1e}, energy {left_out:.1e}"
    )
    print("  test MFFE % (u / sprung_disp / unsprung_disp), refit on train + val:")
    for label, regressor, latent in (
        ("SBTR, L = s (its cap)", SBTR(), size),
        ("PCR, L = s", PCR(), size),
        ("PCR, every latent variable", PCR(), rank),
    ):
        path = ReconstructionPath(size, regressor, merge="none").fit(u_fit, z_fit)
        L = min(latent, path.max_components)
        test = sets["test"]
        res = evaluate(systems.lab, path.reconstructor(L), test["u"], test["z"], mask=test["mask"])
        scores = " / ".join(f"{v:.2g}" for v in (res["input"]["u"], *res["output"].values()))
        print(f"    {label:27s} L = {L:3d} of {path.max_components:3d}: {scores}")


def main() -> None:
    torch.set_num_threads(2)
    warnings.simplefilter("ignore")
    cap_experiment(0.34, full=False)  # the cell the 50 Hz study chooses
    cap_experiment(0.1, full=False)
    cap_experiment(0.1, full=True, hold=0.2137)  # the 1 kHz cell, steps not phase-locked


if __name__ == "__main__":
    main()
