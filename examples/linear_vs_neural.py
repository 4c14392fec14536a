"""Linear against neural maps, with the identical rig, signals and output-MFFE validation.

The future work of dissertation chapter 8: replace the linear direct-inverse map by a neural
network and keep everything else. Two cases (``configs/linear_vs_neural.yaml``):

- ``nonlinear``: the nonlinear quarter car (k_NL = 1.28e7, Table 2.1) in the setting of
  ``make demo`` (:mod:`torchrr.demo`): 100 Hz, APRBS training and validation sets, an
  ISO 8608 class D road at 20 m/s as the test, ADA-Ridge windows 1-6 s;
- ``illustrative``: Table 7.14, with 5 % measurement noise (eq. 5.25) and a laboratory rig
  mismatched by 10 % (eqs. 7.1-7.5); validation and test responses come from the
  "real-world" (default) rig, reconstructions are scored through the laboratory rig. It
  keeps its earlier signals and windows (``overrides`` in the config).

Every method trains on the training set only (no refit on training + validation, unlike
``make demo``), so ADA-Ridge's test MFFE here is above the demo's.

Methods, all inside :class:`torchrr.lightning.ReconstructionModule` and scored by
:func:`torchrr.scoring.evaluate`:

1. ADA-Ridge: window and alpha chosen by :func:`torchrr.selection.grid_search` on the
   validation output MFFE, then fitted in closed form on the training set;
2. ADA-MLP, "input" loss, at the Ridge window;
3. ADA-conv (or ADA-MLP), "response" loss through the differentiable rig, fine-tuned
   from the Ridge solution.

Both neural maps start at the Ridge solution (their linear skip), so they can only add a
nonlinear correction, e.g. the cubic spring's amplitude dependence that a linear inverse
cannot represent.

Writes ``table.md``, ``results.json``, ``curves.png`` into ``--out`` and prints the table of
training, validation and test output MFFE with wall times.

    python examples/linear_vs_neural.py            # a few minutes on 2 cores
    python examples/linear_vs_neural.py --quick    # under a minute
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import lightning as L
import torch
import yaml
from lightning.pytorch.callbacks import EarlyStopping, ModelCheckpoint
from lightning.pytorch.loggers import CSVLogger

from torchrr._files import atomic_write
from torchrr.lightning import ReconstructionModule, WindowDataModule, simulate_split
from torchrr.models import MLP, TemporalConvMap
from torchrr.nn.regressors import Ridge
from torchrr.rig import QuarterCar, QuarterCarParams
from torchrr.scoring import evaluate
from torchrr.selection import grid_search

SENSORS = ("sprung_acc", "spring_defl")
ROOT = Path(__file__).resolve().parents[1]


def merge_config(base: dict, over: dict) -> dict:
    """Recursive dict update (``--quick`` overrides)."""
    out = dict(base)
    for k, v in over.items():
        nested = isinstance(v, dict) and isinstance(out.get(k), dict)
        out[k] = merge_config(out[k], v) if nested else v
    return out


def write_atomic(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text))


def build_case(cfg: dict, case: dict) -> dict[str, Any]:
    """Rigs and recordings: training on the lab rig, validation and test on the real one."""
    fs = float(cfg["fs"])
    real = QuarterCar(QuarterCarParams(), sensors=SENSORS, fs=fs)
    mismatch = float(case["mismatch"])
    lab = (
        real
        if mismatch == 0
        else QuarterCar(QuarterCarParams().mismatched(mismatch), sensors=SENSORS, fs=fs)
    )
    sets = {}
    for i, name in enumerate(("train", "val", "test")):
        sets[name] = simulate_split(
            lab if name == "train" else real,
            cfg["signals"][name],
            dead_time=cfg["dead_time"],
            noise=case["noise"],
            noise_seed=cfg["seed"] + i,
        )
    return {"lab": lab, "real": real, "sets": sets, "fs": fs}


def data_module(data: dict, size: int, **kw: Any) -> WindowDataModule:
    (u, z, _), (uv, zv, mv), (ut, zt, mt) = (data["sets"][k] for k in ("train", "val", "test"))
    return WindowDataModule(
        size,
        train=(u, z),
        val=(uv, zv),
        val_mask=mv,
        test=(ut, zt),
        test_mask=mt,
        rig=data["lab"],
        seed=0,
        **kw,
    )


def score(data: dict, model: torch.nn.Module) -> dict[str, dict[str, float]]:
    """Output (and input) MFFE on every set, through the laboratory rig."""
    model.eval()
    out = {}
    for name, (u, z, mask) in data["sets"].items():
        try:
            res = evaluate(data["lab"], model, u, z, mask=mask)
            out[name] = {**res["input"], **res["output"]}
        except ValueError:  # the rig diverged on this reconstruction
            out[name] = {k: math.inf for k in ("u", *SENSORS)}
    return out


def warm_start(model: ReconstructionModule, ridge: Ridge, *, train_skip: bool = True) -> None:
    """Start a map's linear skip at the fitted Ridge coefficients.

    Both reconstructors fit their scalers on the same training recordings, so the neural
    map sees the standardized windows the Ridge was fitted on. With ``train_skip=False`` the
    skip stays at the Ridge solution and only the nonlinear correction trains: the lightly
    regularised inverse is ill-conditioned, and AdamW's per-weight steps move it far off its
    optimum.
    """
    skip = model.map.skip
    with torch.no_grad():
        skip.weight.copy_(ridge.coef_.T.to(skip.weight.dtype))
    skip.requires_grad_(train_skip)


def trainer(out: Path, name: str, epochs: int, patience: int) -> tuple[L.Trainer, ModelCheckpoint]:
    ckpt = ModelCheckpoint(dirpath=out / "ckpt" / name, monitor="val_mffe", mode="min")
    t = L.Trainer(
        accelerator="cpu",
        max_epochs=epochs,
        logger=CSVLogger(out / "logs", name=name, version=0),
        callbacks=[ckpt, EarlyStopping(monitor="val_mffe", mode="min", patience=patience)],
        enable_progress_bar=False,
        enable_model_summary=False,
        deterministic=True,
        log_every_n_steps=1,
    )
    return t, ckpt


def case_config(cfg: dict, case_name: str, quick: dict | None = None) -> dict:
    """The config of one case: its ``overrides`` over the top level, then ``--quick``'s."""
    case = cfg["cases"][case_name]
    out = merge_config(cfg, case.get("overrides", {}))
    return merge_config(out, quick or {})


def run_case(cfg: dict, case_name: str, out: Path, verbose: bool) -> list[dict[str, Any]]:
    case = cfg["cases"][case_name]
    L.seed_everything(cfg["seed"], workers=True, verbose=False)
    data = build_case(cfg, case)
    fs = data["fs"]
    (u, z, _), (uv, zv, mv) = data["sets"]["train"], data["sets"]["val"]
    rows = []

    # 1. ADA-Ridge chosen by grid_search (no refit: every method trains on the training set).
    t0 = time.perf_counter()
    sizes = [round(fs * s) for s in cfg["ridge"]["window_seconds"]]
    found = grid_search(
        data["lab"],
        train=(u, z),
        val=(uv, zv),
        val_mask=mv,
        window_sizes=sizes,
        regressors=("ridge",),
        alpha_grid=cfg["ridge"]["alpha_grid"],
        refit=False,
        verbose=verbose,
    )
    size, alpha = found.best["window_size"], found.best["value"]
    ridge_model = ReconstructionModule(Ridge(alpha=alpha), size)
    dm = data_module(data, size)
    t, _ = trainer(out / case_name, "ada_ridge", 1, 1)
    t.limit_train_batches = 1
    t.fit(ridge_model, dm)
    rows.append(
        {
            "method": "ADA-Ridge",
            "wall_s": time.perf_counter() - t0,
            "epochs": 0,
            "detail": f"T_w={size / fs:g}s alpha={alpha:.3g}",
            **_flat(score(data, ridge_model)),
        }
    )

    # 2. ADA-MLP, input loss.
    c = cfg["mlp_input"]
    t0 = time.perf_counter()
    mlp = MLP(size, 2, 1, hidden=c["hidden"], activation=c["activation"])
    model = ReconstructionModule(
        mlp, size, loss="input", lr=c["lr"], weight_decay=c["weight_decay"], schedule="cosine"
    )
    dm = data_module(data, size, batch_size=c["batch_size"])
    if c["warm_start"] == "ridge":
        warm_start(model, ridge_model.map, train_skip=c.get("train_skip", True))
    t, ckpt = trainer(out / case_name, "ada_mlp_input", c["epochs"], c["patience"])
    t.fit(model, dm)
    best = ReconstructionModule.load_from_checkpoint(
        ckpt.best_model_path,
        map=MLP(size, 2, 1, hidden=c["hidden"], activation=c["activation"]),
        weights_only=True,
    )
    rows.append(
        {
            "method": "ADA-MLP (input loss)",
            "wall_s": time.perf_counter() - t0,
            "epochs": t.current_epoch,
            "detail": f"hidden={c['hidden']} warm={c['warm_start']}",
            **_flat(score(data, best)),
        }
    )

    # 3. Response loss through the differentiable rig.
    c = cfg["response"]
    t0 = time.perf_counter()

    def make_map() -> torch.nn.Module:
        if c["map"] == "conv":
            return TemporalConvMap(
                size,
                2,
                1,
                channels=c["channels"],
                kernel_size=c["kernel_size"],
                layers=c["layers"],
                linear_skip=True,
            )
        return MLP(size, 2, 1, hidden=c["hidden"])

    seg = max(size + 1, round(fs * c["segment_seconds"]))
    model = ReconstructionModule(
        make_map(),
        size,
        loss="response",
        lr=c["lr"],
        burn_in=round(fs * c["burn_in_seconds"]),
        schedule="cosine",
    )
    dm = data_module(
        data,
        size,
        segment=seg,
        segment_hop=max(1, round(fs * c["hop_seconds"])),
        batch_size=c["batch_size"],
    )
    if c["warm_start"] == "ridge":
        warm_start(model, ridge_model.map, train_skip=c.get("train_skip", True))
    name = f"ada_{c['map']}_response"
    t, ckpt = trainer(out / case_name, name, c["epochs"], c["patience"])
    t.fit(model, dm)
    best = ReconstructionModule.load_from_checkpoint(
        ckpt.best_model_path, map=make_map(), weights_only=True
    )
    rows.append(
        {
            "method": f"ADA-{c['map']} (response loss)",
            "wall_s": time.perf_counter() - t0,
            "epochs": t.current_epoch,
            "detail": f"segment={seg} warm={c['warm_start']}",
            **_flat(score(data, best)),
        }
    )
    for r in rows:
        r["case"] = case_name
    return rows


def _flat(scores: dict[str, dict[str, float]]) -> dict[str, float]:
    return {f"{s}/{k}": v for s, d in scores.items() for k, v in d.items()}


def table(rows: list[dict[str, Any]]) -> str:
    cols = [f"{s}/{k}" for s in ("train", "val", "test") for k in ("u", *SENSORS)]
    head = "| case | method | " + " | ".join(cols) + " | epochs | wall [s] | chosen |"
    rule = "|" + "---|" * (len(cols) + 5)
    body = [
        f"| {r['case']} | {r['method']} | "
        + " | ".join(f"{r[c]:.2f}" for c in cols)
        + f" | {r['epochs']} | {r['wall_s']:.1f} | {r['detail']} |"
        for r in rows
    ]
    return "\n".join([head, rule, *body])


def plot_curves(out: Path, cases: list[str]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4), squeeze=False)
    for ax, case in zip(axes[0], cases):
        for log in sorted((out / case / "logs").glob("*/version_0/metrics.csv")):
            rows = list(csv.DictReader(open(log)))
            pts = [(int(r["epoch"]), float(r["val_mffe"])) for r in rows if r.get("val_mffe")]
            if pts:
                ax.plot(*zip(*pts), marker="o", ms=3, label=log.parts[-3])
        ax.set_title(f"{case}: validation output MFFE (spring_defl)")
        ax.set_xlabel("epoch")
        ax.set_ylabel("val_mffe [%]")
        ax.set_yscale("log")
        ax.legend()
    fig.tight_layout()
    path = out / "curves.png"
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "configs" / "linear_vs_neural.yaml")
    parser.add_argument("--quick", action="store_true", help="about one minute")
    parser.add_argument("--cases", nargs="*", default=None, help="subset of the config's cases")
    parser.add_argument("--out", type=Path, default=Path("runs/linear_vs_neural"))
    parser.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)
    with open(args.config) as f:
        cfg = yaml.safe_load(f)
    quick = cfg.pop("quick", {})
    torch.set_num_threads(max(1, min(2, os.cpu_count() or 1)))
    cases = args.cases or list(cfg["cases"])
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    for case in cases:
        ccfg = case_config(cfg, case, quick if args.quick else None)
        rows += run_case(ccfg, case, args.out, verbose=not args.quiet)
    text = table(rows)
    print("\nOutput MFFE [%] through the laboratory rig (dead time excluded)\n")
    print(text)
    write_atomic(args.out / "table.md", text + "\n")
    write_atomic(args.out / "results.json", json.dumps(rows, indent=2))
    fig = plot_curves(args.out, cases)
    print(f"\nSaved {args.out / 'table.md'}, {fig} (total {time.perf_counter() - t0:.1f} s)")
    return rows


if __name__ == "__main__":
    main()
