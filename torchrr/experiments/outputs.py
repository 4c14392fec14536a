"""Result writers: Markdown, CSV and JSON tables, hyper-parameters, figures (atomic writes)."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torchrr.experiments.figures as figures
from torchrr.experiments.files import slug, write_json, write_text
from torchrr.selection import flat_rows, rows_to_csv

SET_LABELS = {"train": "train", "val": "val", "test": "test"}


def fmt(value: float, digits: int = 2) -> str:
    """MFFE formatting: fixed point, scientific for very small or very large values."""
    if not math.isfinite(value):
        return str(value)
    if value != 0 and (abs(value) < 10 ** (-digits) or abs(value) >= 1e5):
        return f"{value:.1e}"
    return f"{value:.{digits}f}"


def _columns(case: Mapping[str, Any], table: Mapping[str, Any]) -> list[tuple[str, str]]:
    signals = [*case["inputs"], *case["sensors"]]
    if table["signals"]:
        signals = [s for s in table["signals"] if s in signals]
    return [(st, sig) for st in table["sets"] for sig in signals]


def mffe_tables(doc: Mapping[str, Any], table: Mapping[str, Any]) -> str:
    """Markdown MFFE tables: rows are cases, columns set x signal; a new table whenever the
    signals change (e.g. Table 5.4's two sensor set-ups).
    """
    digits = int(table["digits"])
    blocks: list[tuple[list[tuple[str, str]], list[str]]] = []
    for name, case in doc["cases"].items():
        cols = _columns(case, table)
        if blocks and blocks[-1][0] == cols:
            blocks[-1][1].append(name)
        else:
            blocks.append((cols, [name]))
    out = []
    repeats = doc["repeats"] > 1
    for cols, names in blocks:
        head = "| case | " + " | ".join(f"{SET_LABELS[s]} {sig}" for s, sig in cols) + " |"
        rule = "|---|" + "---:|" * len(cols)
        rows = []
        for name in names:
            case = doc["cases"][name]
            cells = []
            for s, sig in cols:
                v = case["mffe"][s][sig]
                cell = fmt(v, digits)
                if repeats:
                    cell += f" ± {fmt(case['mffe_std'][s][sig], digits)}"
                cells.append(cell)
            rows.append(f"| {name} | " + " | ".join(cells) + " |")
        out.append("\n".join([head, rule, *rows]))
    return "\n\n".join(out)


def _best_row(b: Mapping[str, Any]) -> list[str]:
    value = b["value"]
    value = f"{value:.4g}" if isinstance(value, float) else str(value)
    return [
        b["regressor"],
        b["merge"],
        f"{b['window_length_s']:.3g}",
        str(b["window_size"]),
        str(b["stride"]),
        f"{b['overlap']:.3f}",
        f"{'L' if b['regularisation'] == 'n_components' else b['regularisation']} = {value}",
        str(b["max_components"]),
        fmt(b["cost"]),
        " / ".join(fmt(v) for v in b["val_mffe"].values()) if "val_mffe" in b else "-",
    ]


def hyper_table(doc: Mapping[str, Any]) -> str:
    """Markdown table of the chosen hyper-parameters (cf. Tables 5.6, 5.9, 5.12)."""
    head = (
        "| case | regressor | merge | T_w [s] | s_w | stride | overlap γ | regularisation | "
        "L_max | val cost [%] | val per sensor [%] | time [s] |"
    )
    rule = "|---|---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|"
    rows = []
    for name, case in doc["cases"].items():
        for r, (b, t) in enumerate(zip(case["best"], case["timings"])):
            label = name if len(case["best"]) == 1 else f"{name} #{r}"
            cells = [*_best_row(b), f"{t['case_total']:.1f}"]
            rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join([head, rule, *rows])


def markdown(doc: Mapping[str, Any], config: Mapping[str, Any]) -> str:
    """The study's ``results.md``."""
    lines = [f"# {doc['title'] or doc['study']}", ""]
    if doc["reference"]:
        lines += [f"Dissertation reference: {doc['reference']}.", ""]
    if config.get("description"):
        lines += [config["description"].strip(), ""]
    sets = ", ".join(config["table"]["sets"])
    what = (
        "mean ± standard deviation over " + f"{doc['repeats']} repeats"
        if doc["repeats"] > 1
        else "one run"
    )
    lines += [
        f"## MFFE [%] ({sets}; dead time excluded; {what})",
        "",
        mffe_tables(doc, config["table"]),
        "",
    ]
    floors = {n: c["noise_floor"] for n, c in doc["cases"].items() if c["noise_floor"]}
    if floors:
        lines += [
            "Noise floor (section 7.2's baseline), MFFE [%] of the noisy against the noise-free "
            "recordings, mean over the repeats:",
            "",
        ]
        for name, floor in floors.items():
            parts = [f"{s} {sig} {fmt(v)}" for s, row in floor.items() for sig, v in row.items()]
            lines.append(f"- {name}: " + ", ".join(parts))
        lines.append("")
    paired = {n: c for n, c in doc["cases"].items() if "p_beats_baseline" in c}
    if paired:
        lines += [
            "P(test MFFE < MFFE of the baseline case) over paired repeats "
            f"({doc['repeats']} pairs; repeats redraw {_reseed_words(doc)}):",
            "",
        ]
        for name, case in paired.items():
            row = case["p_beats_baseline"]["test"]
            lines.append(
                f"- {name} (vs {case['baseline']}): "
                + ", ".join(f"{k} {v:.2f}" for k, v in row.items())
            )
        lines.append("")
    lines += [
        "## Chosen hyper-parameters",
        "",
        hyper_table(doc),
        "",
        "The val cost and the val per sensor are the search's: the chosen cell fitted on the "
        "training record alone and scored on validation (section 4.4.2). The MFFE table's "
        "val is the final model's, refit as `refit` below says (section 4.4.3).",
        "",
    ]
    lines += ["## Settings", ""]
    if doc["reduced"]:
        label = "Scale (--full)" if doc.get("full") else "Reduced from the dissertation"
        lines += [f"{label}: {doc['reduced'].strip()}", ""]
    first = next(iter(doc["settings"].values()))
    rig = first["rig"]
    lines += [
        f"- rig: {rig['kind']}, fs = {rig['fs']} Hz, linear = {rig['linear']}, "
        f"mismatch = {rig['mismatch']} %, params = {rig['params'] or 'Table 2.1 defaults'}",
        f"- model rate: {first['fs_model'] or rig['fs']} Hz",
        f"- grid: {first['grid']}",
        f"- signals: {first['signals']}",
        f"- noise: {first['noise']}",
        f"- refit (section 4.4.3) on: {first['refit']}",
        f"- wall time: {doc['wall_time_s']:.1f} s"
        + (" (quick mode)" if doc["quick"] else "")
        + (" (full scale, --full)" if doc.get("full") else ""),
        "",
        "Per-case overrides are in `results.json` (`settings`).",
        "",
    ]
    return "\n".join(lines)


def _reseed_words(doc: Mapping[str, Any]) -> str:
    return "every signal and noise seed" if doc.get("reseed") == "all" else "the noise only"


def results_csv(doc: Mapping[str, Any]) -> str:
    """Long-format CSV: one row per case, set and signal."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["case", "set", "signal", "mffe", "mffe_std", "mffe_clean", "repeats"])
    for name, case in doc["cases"].items():
        for set_name, row in case["mffe"].items():
            for signal, value in row.items():
                writer.writerow(
                    [
                        name,
                        set_name,
                        signal,
                        repr(value),
                        repr(case["mffe_std"][set_name][signal]),
                        repr(case["mffe_clean"][set_name][signal]),
                        doc["repeats"],
                    ]
                )
    return buf.getvalue()


def grid_csv(table: list[Mapping[str, Any]], fs_model: float) -> str:
    """Every grid cell of one case: window, stride, merge, regularisation, validation MFFE."""
    rows = [{**row, "window_length_s": row["window_size"] / fs_model} for row in table]
    return rows_to_csv(flat_rows(rows))


def write_all(
    out_dir: Path,
    config: Mapping[str, Any],
    doc: dict[str, Any],
    results: Mapping[str, list[dict[str, Any]]],
) -> list[Path]:
    """Write every output of a study into ``out_dir``; returns the paths written."""
    out_dir = Path(out_dir)
    files = [
        write_text(out_dir / "results.md", markdown(doc, config)),
        write_text(out_dir / "results.csv", results_csv(doc)),
        write_json(out_dir / "results.json", doc),
    ]
    hyper = {
        "study": doc["study"],
        "wall_time_s": doc["wall_time_s"],
        "cases": {
            name: {"best": case["best"], "timings": case["timings"]}
            for name, case in doc["cases"].items()
        },
    }
    files.append(write_json(out_dir / "hyperparameters.json", hyper))
    for name, runs in results.items():
        files.append(
            write_text(
                out_dir / f"grid_{slug(name)}.csv", grid_csv(runs[0]["table"], runs[0]["fs_model"])
            )
        )
    files.extend(figures.write_figures(out_dir, config, results))
    return files
