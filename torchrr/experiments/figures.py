"""Study figures (matplotlib, Agg backend): test reconstructions (cf. Figs. 5.13 and 7.3),
validation MFFE maps over the grid (cf. Fig. 5.14) and regularisation curves (cf. Fig. 5.16).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from torchrr.experiments.files import atomic_write, slug


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path, dpi: int) -> Path:
    plt = _pyplot()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi))
    plt.close(fig)
    return path


def _groups(results: Mapping[str, list[dict[str, Any]]]) -> list[tuple[tuple, list[str]]]:
    """Cases grouped by their signal names, in order of first appearance."""
    groups: list[tuple[tuple, list[str]]] = []
    for name, runs in results.items():
        key = (tuple(runs[0]["inputs"]), tuple(runs[0]["sensors"]))
        for k, names in groups:
            if k == key:
                names.append(name)
                break
        else:
            groups.append((key, [name]))
    return groups


def plot_test_reconstruction(
    path: Path, results: Mapping[str, list[dict[str, Any]]], names: list[str], figs: Mapping
) -> Path:
    """Test drive and responses: target against every case's reconstruction."""
    plt = _pyplot()
    first = results[names[0]][0]
    sig, fs = first["signals"], first["fs"]
    mask = sig["mask"]
    start = int(torch.nonzero(mask)[0])
    stop = int(torch.nonzero(mask)[-1]) + 1
    if figs["zoom"]:
        t0, t1 = (float(v) for v in figs["zoom"])
        start, stop = start + round(t0 * fs), min(stop, start + round(t1 * fs))
    t = torch.arange(start, stop, dtype=torch.float64) / fs - start / fs
    labels = [*first["inputs"], *first["sensors"]]
    fig, axes = plt.subplots(len(labels), 1, figsize=(10, 2.2 * len(labels) + 0.6), sharex=True)
    axes = [axes] if len(labels) == 1 else list(axes)
    q = len(first["inputs"])
    for i, (ax, label) in enumerate(zip(axes, labels)):
        target = sig["u"][i] if i < q else sig["z"][i - q]
        ax.plot(t, target[start:stop], color="k", lw=1.4, label="target")
        for name in names:
            s = results[name][0]["signals"]
            recon = s["u_hat"][i] if i < q else s["z_hat"][i - q]
            ax.plot(t, recon[start:stop], lw=0.9, label=name)
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right", fontsize=7, ncol=min(4, len(names) + 1))
    axes[-1].set_xlabel("time in the scored test record [s]")
    fig.suptitle("Test reconstructions (drive and responses; dead time excluded)")
    fig.tight_layout()
    return _save(fig, path, int(figs["dpi"]))


def _reg_label(kind: str) -> str:
    return "latent variables L" if kind == "n_components" else kind


def plot_mffe_map(
    path: Path, results: Mapping[str, list[dict[str, Any]]], figs: Mapping
) -> Path | None:
    """Validation cost over window length and regularisation, or over window length and
    overlap when strides vary (Fig. 5.14), one panel per case.
    """
    plt = _pyplot()
    panels = []
    for name, runs in results.items():
        table = runs[0]["table"]
        if len({r["window_size"] for r in table}) < 2 and len(table) < 3:
            continue
        panels.append((name, runs[0]))
    if not panels:
        return None
    cols = min(3, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, (name, res) in zip(axes.flat, panels):
        table, fs_model = res["table"], res["fs_model"]
        by_overlap = len({(r["window_size"], r["stride"]) for r in table}) > len(
            {r["window_size"] for r in table}
        )
        cells: dict[tuple[float, float], float] = {}
        for r in table:
            x = r["window_size"] / fs_model
            y = 1.0 - r["stride"] / r["window_size"] if by_overlap else float(r["value"])
            c = r["cost"]
            cells[(x, y)] = min(cells.get((x, y), math.inf), c)
        xs, ys, cs = zip(*[(x, y, c) for (x, y), c in cells.items()])
        finite = [c for c in cs if math.isfinite(c) and c > 0]
        floor = min(finite) if finite else 1.0
        colour = [math.log10(c) if math.isfinite(c) and c > 0 else math.log10(floor) for c in cs]
        sc = ax.scatter(xs, ys, c=colour, marker="s", s=40, cmap="viridis_r")
        fig.colorbar(sc, ax=ax, label="log10 val. MFFE [%]")
        b = res["best"]
        yb = b["overlap"] if by_overlap else float(b["value"])
        ax.plot([b["window_length_s"]], [yb], "r*", ms=12)
        kind = table[0]["regularisation"]
        if not by_overlap and kind != "n_components":
            ax.set_yscale("log")
        ax.set_xlabel("window length T_w [s]")
        ax.set_ylabel("overlap γ" if by_overlap else _reg_label(kind))
        ax.set_title(name, fontsize=9)
    fig.suptitle("Validation cost over the grid (best per cell; star: chosen)")
    fig.tight_layout()
    return _save(fig, path, int(figs["dpi"]))


def plot_latent_curves(
    path: Path, results: Mapping[str, list[dict[str, Any]]], figs: Mapping
) -> Path | None:
    """Validation cost against the regularisation at each case's chosen window (Fig. 5.16)."""
    plt = _pyplot()
    curves: dict[str, list[tuple[str, list[float], list[float]]]] = {}
    for name, runs in results.items():
        b = runs[0]["best"]
        rows = [
            r
            for r in runs[0]["table"]
            if (r["window_size"], r["stride"], r["merge"], r["regressor"])
            == (b["window_size"], b["stride"], b["merge"], b["regressor"])
        ]
        if len(rows) < 2:
            continue
        rows.sort(key=lambda r: float(r["value"]))
        curves.setdefault(rows[0]["regularisation"], []).append(
            (name, [float(r["value"]) for r in rows], [r["cost"] for r in rows])
        )
    if not curves:
        return None
    fig, axes = plt.subplots(1, len(curves), figsize=(6 * len(curves), 4), squeeze=False)
    for ax, (kind, lines) in zip(axes.flat, curves.items()):
        for name, x, y in lines:
            ax.plot(x, y, marker=".", label=name)
        ax.set_yscale("log")
        if kind != "n_components":
            ax.set_xscale("log")
        ax.set_xlabel(_reg_label(kind))
        ax.set_ylabel("validation cost MFFE [%]")
        ax.legend(fontsize=7)
    fig.suptitle("Validation cost along the regularisation path at the chosen window")
    fig.tight_layout()
    return _save(fig, path, int(figs["dpi"]))


def write_figures(
    out_dir: Path, config: Mapping[str, Any], results: Mapping[str, list[dict[str, Any]]]
) -> list[Path]:
    """All figures the config's ``figures`` section asks for; returns the paths written."""
    figs = config["figures"]
    files: list[Path] = []
    if figs["test"]:
        groups = _groups(results)
        for i, (_, names) in enumerate(groups):
            suffix = "" if len(groups) == 1 else f"_{i + 1}_{slug(names[0])}"
            files.append(
                plot_test_reconstruction(
                    out_dir / f"test_reconstruction{suffix}.png", results, names, figs
                )
            )
    if figs["map"]:
        files.append(plot_mffe_map(out_dir / "mffe_map.png", results, figs))
    if figs["latent"]:
        files.append(plot_latent_curves(out_dir / "latent_curves.png", results, figs))
    return [f for f in files if f is not None]
