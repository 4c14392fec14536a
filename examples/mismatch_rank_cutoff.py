"""Table 7.8's PCR / RR blow-up under mismatch: the isolating experiment of docs/results.md.

Table 7.8 has PCR and RR at 10^4-10^6 % test MFFE once the lab rig is mismatched (m >= 2 %)
and validated on lab recordings, while SBTR, PLS-SVD and real-world validation stay at
1-10 %. Its PCR kept 1974-2099 latent variables at T_w = 5.5 s, 250 Hz, more than exact
linear data have (s_w + 4 = 1379).

torchrr never keeps a direction below the window matrix's numerical rank
(:func:`torchrr.nn.regressors.base.matrix_rank_tol`, numpy's ``matrix_rank`` cutoff). This
script runs the linear cases of ``configs/mismatch.yaml`` (at Table 7.7's five levels of m)
twice through the study runner:
as shipped, and with that cutoff set to zero, so that every singular value of X is kept (as
a plain SVD in MATLAB returns them), the grids of Table 7.7 then spanning all ``p = 2 s_w``
components. Both runs print the chosen L or alpha and the test MFFE.

Run: ``python examples/mismatch_rank_cutoff.py`` (50 Hz, under a minute) or
``python examples/mismatch_rank_cutoff.py --rate 250`` (the dissertation's rate, with the
road band-limited at its Nyquist rate). At 250 Hz one pass of the 15 cases took 18 minutes
on 2 cores beside other jobs; the script makes two passes.
"""

from __future__ import annotations

import argparse
import tempfile
import warnings
from pathlib import Path
from unittest import mock

import yaml

from torchrr.experiments import run_study

CONFIG = Path("configs/mismatch.yaml")
LEVELS = (0, 2, 5, 10, 20)  # Table 7.7's m [%]
REGRESSORS = {"PCR": "pcr", "RR": "ridge", "SBTR": "sbtr"}


def case(m: int, validation: str, regressor: str) -> dict:
    """One linear case of ``configs/mismatch.yaml``, written as the config writes them."""
    real = validation == "Real."
    found = {
        "name": f"linear m={m} {validation} {regressor}",
        "rig": {"linear": True, "mismatch": float(m)},
        "sources": {"val": "field" if real else "lab", "test": "field"},
        "grid": {"regressors": [REGRESSORS[regressor]]},
    }
    if real:
        found["refit"] = "train"
    return found


CASES = [case(m, "Lab.", r) for m in LEVELS for r in ("PCR", "RR")]
CASES += [case(5, "Lab.", "SBTR")]
CASES += [case(m, "Real.", r) for m in (5, 20) for r in ("PCR", "RR")]


def config_at(rate: float, folder: Path) -> Path:
    """``configs/mismatch.yaml``'s linear set-up at ``rate`` with the cases above, its road
    band-limited at that rate's Nyquist."""
    raw = yaml.safe_load(CONFIG.read_text())
    raw["name"] = f"mismatch_{rate:g}"
    raw["rig"]["fs"] = rate
    raw["signals"]["test"]["band"] = [0.01, rate / 2 / raw["signals"]["test"]["speed"]]
    raw["cases"] = CASES
    path = folder / f"mismatch_{rate:g}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def report(results: dict, label: str) -> None:
    print(f"{label}: chosen regularisation, test u / sprung_acc / spring_defl MFFE %")
    for entry in CASES:
        name = entry["name"]
        found = results["cases"][name]
        best = found["best"][0]  # the one repeat
        value = best["value"]
        what = "L" if best["regularisation"] == "n_components" else "alpha"
        test = found["mffe"]["test"]
        scores = " / ".join(f"{test[k]:.3g}" for k in ("u", "sprung_acc", "spring_defl"))
        print(f"  {name:22s} {what} = {value:<10.4g} (of {best['max_components']}): {scores}")


def both_runs(rate: float, folder: Path) -> tuple[dict, dict]:
    """The study's results with the shipped cutoff and with every singular value kept."""
    config = config_at(rate, folder)
    shipped = run_study(config, out=folder / "shipped")
    # Every singular value of X kept: the cutoff that matrix_rank uses, set to zero.
    with mock.patch("torchrr.nn.regressors.base.matrix_rank_tol", lambda s, shape: 0.0):
        every = run_study(config, out=folder / "every")
    return shipped, every


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=50.0, help="rig and model rate [Hz]")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        shipped, every = both_runs(args.rate, Path(tmp))
    report(shipped, f"{args.rate:g} Hz, numerical-rank cutoff (as shipped)")
    report(every, f"{args.rate:g} Hz, every singular value kept")


if __name__ == "__main__":
    main()
