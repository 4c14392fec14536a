"""Loading and validating study configs (schema: see :mod:`torchrr.experiments`)."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

#: Top-level keys of a study config and their defaults (``...`` marks a required key).
TOP_LEVEL: dict[str, Any] = {
    "name": ...,
    "title": "",
    "reference": "",
    "description": "",
    "reduced": "",
    "seed": 0,
    "rig": {},
    "sensors": ["sprung_acc", "spring_defl"],
    "fs_model": None,
    "signals": {},
    "noise": {},
    "transform": None,
    "sources": {},
    "grid": {},
    "cost": None,
    "refit": "train+val",
    "cases": ...,
    "repeats": 1,
    "reseed": "noise",
    "baseline": None,
    "table": {},
    "figures": {},
    "quick": {},
    "out": None,
}

#: Keys a case may override (everything that defines one run of the procedure).
CASE_KEYS = (
    "rig",
    "sensors",
    "fs_model",
    "signals",
    "noise",
    "transform",
    "sources",
    "grid",
    "cost",
    "refit",
)

#: Keys of a case that are not run settings: its table row name and its baseline group.
CASE_ONLY = ("name", "group", "baseline")

#: What a refit (section 4.4.3) is trained on.
REFIT_CHOICES = ("train+val", "train")

#: What a repeat redraws: the measurement noise alone, or every signal and noise seed.
RESEED_CHOICES = ("noise", "all")

#: Decompositions of the PCR and Ridge paths (``None``: the regressor's default).
DECOMPOSITIONS = (None, "svd", "gram")

RIG: dict[str, Any] = {
    "kind": "quarter_car",
    "fs": 100.0,
    "params": {},
    "linear": False,
    "mismatch": 0.0,
    "substeps": None,
    "A": None,
    "B": None,
    "C": None,
    "D": None,
}
RIG_KINDS = ("quarter_car", "linear")

SIGNALS: dict[str, Any] = {
    "dead_time": 1.0,
    "train": {"kind": "aprbs", "duration": 26.3, "seed": 0},
    "val": {"kind": "aprbs", "duration": 15.9, "seed": 1},
    "test": {"kind": "iso8608", "duration": 10.0, "seed": 2},
}
SETS = ("train", "val", "test")

NOISE: dict[str, Any] = {"percent": 0.0, "seed": 100, "sets": list(SETS)}

TRANSFORM: dict[str, Any] = {"integrate": 1, "detrend": "none"}

SOURCES: dict[str, Any] = {"val": "lab", "test": "lab"}
SOURCE_CHOICES = ("lab", "field")

GRID: dict[str, Any] = {
    "window_lengths": [1.0],
    "strides": [1],
    "overlaps": None,
    "merges": ["ada"],
    "regressors": ["sbtr"],
    "latent_grid": "eq5.1",
    "alpha_grid": "dissertation",
    "rig_batch": 16,
    "decomposition": None,
}

TABLE: dict[str, Any] = {"sets": list(SETS), "signals": None, "digits": 2}

FIGURES: dict[str, Any] = {
    "test": True,
    "map": True,
    "latent": True,
    "zoom": None,
    "dpi": 110,
}

#: What ``--quick`` does on top of a config's own ``quick`` section.
QUICK_DEFAULTS = {"max_window_lengths": 2, "max_strides": 2, "max_latent": 6}


def check_keys(mapping: Any, valid: Mapping[str, Any] | tuple[str, ...], where: str) -> None:
    """Raise ``ValueError`` naming the unknown keys of ``mapping`` and listing the valid ones."""
    if not isinstance(mapping, Mapping):
        raise ValueError(f"{where} must be a mapping, got {type(mapping).__name__}: {mapping!r}.")
    unknown = [k for k in mapping if k not in valid]
    if unknown:
        raise ValueError(
            f"Unknown key(s) {', '.join(map(repr, unknown))} in {where}; valid keys: "
            f"{', '.join(valid)}."
        )


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``override``; nested mappings merge, everything else replaces."""
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _with_defaults(value: Any, defaults: dict[str, Any], where: str) -> dict[str, Any]:
    value = {} if value is None else value
    check_keys(value, defaults, where)
    return deep_merge(defaults, value)


def _number(value: Any, where: str, *, positive: bool = False, allow_zero: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where} must be a finite number, got {value!r}.")
    if positive and (value < 0 or (value == 0 and not allow_zero)):
        raise ValueError(f"{where} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}.")
    return float(value)


def _str_list(value: Any, where: str) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{where} must be a non-empty list of names, got {value!r}.")
    return list(value)


def window_lengths(spec: Any, where: str = "grid.window_lengths") -> list[float]:
    """Window lengths in seconds from a list or ``{start, stop, num}`` (inclusive linspace)."""
    if isinstance(spec, Mapping):
        check_keys(spec, ("start", "stop", "num"), where)
        missing = [k for k in ("start", "stop", "num") if k not in spec]
        if missing:
            raise ValueError(f"{where} needs start, stop and num; missing {', '.join(missing)}.")
        start = _number(spec["start"], f"{where}.start", positive=True, allow_zero=False)
        stop = _number(spec["stop"], f"{where}.stop", positive=True, allow_zero=False)
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ValueError(f"{where}.num must be an integer >= 1, got {num!r}.")
        if num == 1:
            return [start]
        return [start + (stop - start) * i / (num - 1) for i in range(num)]
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        spec = [spec]
    if not isinstance(spec, list) or not spec:
        raise ValueError(
            f"{where} must be a non-empty list of seconds or {{start, stop, num}}, got {spec!r}."
        )
    return [
        _number(v, f"{where}[{i}]", positive=True, allow_zero=False) for i, v in enumerate(spec)
    ]


def _check_grid(grid: dict[str, Any], where: str) -> None:
    window_lengths(grid["window_lengths"], f"{where}.window_lengths")
    if grid["overlaps"] is not None:
        ov = grid["overlaps"]
        if not isinstance(ov, list) or not ov:
            raise ValueError(f"{where}.overlaps must be a non-empty list of proportions.")
        for i, g in enumerate(ov):
            g = _number(g, f"{where}.overlaps[{i}]")
            if not 0.0 <= g < 1.0:
                raise ValueError(f"{where}.overlaps[{i}] must be in [0, 1) (eq. 5.2), got {g}.")
    strides = grid["strides"]
    if not isinstance(strides, list) or not strides:
        raise ValueError(f"{where}.strides must be a non-empty list of sample counts.")
    for i, s in enumerate(strides):
        if isinstance(s, bool) or not isinstance(s, int) or s < 1:
            raise ValueError(f"{where}.strides[{i}] must be an integer >= 1, got {s!r}.")
    _str_list(grid["merges"], f"{where}.merges")
    _str_list(grid["regressors"], f"{where}.regressors")
    for key, word in (("latent_grid", "eq5.1"), ("alpha_grid", "dissertation")):
        value = grid[key]
        if isinstance(value, str):
            if value != word:
                raise ValueError(f"{where}.{key} must be {word!r} or a list, got {value!r}.")
        elif not isinstance(value, list) or not value:
            raise ValueError(f"{where}.{key} must be {word!r} or a non-empty list, got {value!r}.")
    if grid["decomposition"] not in DECOMPOSITIONS:
        raise ValueError(
            f"{where}.decomposition must be null, 'svd' or 'gram', got {grid['decomposition']!r}."
        )


def resolve_run(study: Mapping[str, Any], case: Mapping[str, Any]) -> dict[str, Any]:
    """The complete settings of one case: study settings with the case's overrides, defaults
    filled in and every section validated.
    """
    where = f"case {case['name']!r}"
    run = {k: copy.deepcopy(study[k]) for k in CASE_KEYS}
    run = deep_merge(run, {k: v for k, v in case.items() if k not in CASE_ONLY})
    run["rig"] = _with_defaults(run["rig"], RIG, f"{where}: rig")
    rig = run["rig"]
    if rig["kind"] not in RIG_KINDS:
        raise ValueError(
            f"{where}: unknown rig.kind {rig['kind']!r}; valid kinds: {', '.join(RIG_KINDS)}."
        )
    _number(rig["fs"], f"{where}: rig.fs", positive=True, allow_zero=False)
    mismatch = _number(rig["mismatch"], f"{where}: rig.mismatch", positive=True)
    if mismatch >= 100:
        raise ValueError(f"{where}: rig.mismatch is a percentage < 100, got {mismatch}.")
    if not isinstance(rig["params"], Mapping):
        raise ValueError(f"{where}: rig.params must be a mapping of QuarterCarParams fields.")
    if rig["kind"] == "linear" and any(rig[m] is None for m in "ABCD"):
        raise ValueError(f"{where}: rig.kind 'linear' needs the matrices A, B, C and D.")
    run["sensors"] = _str_list(run["sensors"], f"{where}: sensors")
    if run["fs_model"] is not None:
        _number(run["fs_model"], f"{where}: fs_model", positive=True, allow_zero=False)

    signals = run["signals"] or {}
    check_keys(signals, SIGNALS, f"{where}: signals")
    merged = {"dead_time": signals.get("dead_time", SIGNALS["dead_time"])}
    for name in SETS:
        spec = signals.get(name, {})
        if not isinstance(spec, Mapping):
            raise ValueError(f"{where}: signals.{name} must be a mapping.")
        # A set's kind change resets its defaults: APRBS keywords mean nothing to a road.
        base = (
            SIGNALS[name]
            if spec.get("kind", SIGNALS[name]["kind"]) == SIGNALS[name]["kind"]
            else {}
        )
        merged[name] = deep_merge(base, spec)
        if "kind" not in merged[name] or "duration" not in merged[name]:
            raise ValueError(f"{where}: signals.{name} needs a kind and a duration.")
    dead = merged["dead_time"]
    if dead != "auto":
        _number(dead, f"{where}: signals.dead_time", positive=True)
    run["signals"] = merged

    run["noise"] = _with_defaults(run["noise"], NOISE, f"{where}: noise")
    _number(run["noise"]["percent"], f"{where}: noise.percent", positive=True)
    for s in _str_list(run["noise"]["sets"], f"{where}: noise.sets"):
        if s not in SETS:
            raise ValueError(f"{where}: noise.sets entry {s!r}; valid sets: {', '.join(SETS)}.")
    if run["transform"] is not None:
        run["transform"] = _with_defaults(run["transform"], TRANSFORM, f"{where}: transform")
        order = run["transform"]["integrate"]
        if isinstance(order, bool) or not isinstance(order, int) or order not in (1, 2):
            raise ValueError(f"{where}: transform.integrate must be 1 or 2, got {order!r}.")
    run["sources"] = _with_defaults(run["sources"], SOURCES, f"{where}: sources")
    for key, value in run["sources"].items():
        if value not in SOURCE_CHOICES:
            raise ValueError(
                f"{where}: sources.{key} must be one of {', '.join(SOURCE_CHOICES)}, got {value!r}."
            )
    run["grid"] = _with_defaults(run["grid"], GRID, f"{where}: grid")
    _check_grid(run["grid"], f"{where}: grid")
    if run["cost"] is not None:
        run["cost"] = _str_list(run["cost"], f"{where}: cost")
    if run["refit"] not in REFIT_CHOICES:
        raise ValueError(
            f"{where}: refit must be one of {', '.join(REFIT_CHOICES)}, got {run['refit']!r}."
        )
    return run


def resolve_baselines(config: Mapping[str, Any]) -> dict[str, str | None]:
    """The baseline case of every case (``None``: no P(MFFE < MFFE_baseline) for it).

    Either the top-level ``baseline`` names one case for the whole study, or cases carry a
    ``group`` label and one case per group is marked ``baseline: true`` (section 7.2 pairs
    each method with SBTR at the same rig and noise level). Within a group every case must
    share its baseline's ``rig`` and ``noise`` settings, so that paired repeats see the same
    rig and the same noise draws.
    """
    cases = config["cases"]
    names = [c["name"] for c in cases]
    flagged = [c["name"] for c in cases if c.get("baseline")]
    if config["baseline"] is not None:
        if flagged:
            raise ValueError(
                "Give either the top-level baseline (one case for the whole study) or "
                "per-case 'baseline: true' with groups, not both; cases marked: "
                f"{', '.join(flagged)}."
            )
        base = config["baseline"]
        return {n: (base if n != base else None) for n in names}
    if not flagged:
        return dict.fromkeys(names)
    groups: dict[str, list[str]] = {}
    for case in cases:
        group = case.get("group")
        if group is None:
            raise ValueError(
                f"case {case['name']!r} has no group; with per-case baselines every case needs "
                "a group label (e.g. 'linear eta=2') and each group one 'baseline: true' case."
            )
        groups.setdefault(group, []).append(case["name"])
    out: dict[str, str | None] = {}
    for group, members in groups.items():
        bases = [n for n in members if n in flagged]
        if len(bases) != 1:
            raise ValueError(
                f"group {group!r} needs exactly one 'baseline: true' case, got "
                f"{len(bases)}{': ' + ', '.join(bases) if bases else ''}; members: "
                f"{', '.join(members)}."
            )
        base = bases[0]
        for name in members:
            for key in ("rig", "noise"):
                if config["runs"][name][key] != config["runs"][base][key]:
                    raise ValueError(
                        f"case {name!r} differs from its group {group!r} baseline {base!r} in "
                        f"{key}; a group shares rig and noise (move the case to its own group)."
                    )
            out[name] = base if name != base else None
    return out


def _apply_quick(config: dict[str, Any]) -> dict[str, Any]:
    """Shrink grids for smoke runs: the config's ``quick`` section, then generic caps."""
    quick = config.get("quick") or {}
    config = deep_merge(config, quick)
    caps = QUICK_DEFAULTS
    quick_lengths = (quick.get("grid") or {}).get("window_lengths")

    def shrink(grid: Mapping[str, Any] | None) -> dict[str, Any] | None:
        if not grid:
            return None
        out = dict(grid)
        if "window_lengths" in out:
            lengths = window_lengths(out["window_lengths"])
            keep = caps["max_window_lengths"]
            out["window_lengths"] = lengths[:keep] if len(lengths) > keep else lengths
        for key in ("strides", "overlaps"):
            if isinstance(out.get(key), list):
                out[key] = out[key][-caps["max_strides"] :]
        for key in ("latent_grid", "alpha_grid"):
            if isinstance(out.get(key), list):
                out[key] = out[key][: caps["max_latent"]]
        return out

    if shrink(config["grid"]) is not None:
        config["grid"] = shrink(config["grid"])
    if config["grid"].get("latent_grid", "eq5.1") == "eq5.1":
        config["grid"]["latent_grid"] = [1, 2, 4, 8, 16, 32][: caps["max_latent"]]
    for case in config["cases"]:
        if isinstance(case.get("grid"), Mapping):
            if quick_lengths is not None and "window_lengths" in case["grid"]:
                # The quick section's window lengths win over the cases' own.
                case["grid"] = {**case["grid"], "window_lengths": quick_lengths}
            case["grid"] = shrink(case["grid"])
    config["repeats"] = 1
    return config


def validate(config: Any, *, quick: bool = False) -> dict[str, Any]:
    """Check a parsed config, fill in defaults and resolve every case.

    Returns:
        The config with defaults, plus ``runs``: the resolved settings of each case.

    Raises:
        ValueError: for unknown keys (the message lists the valid ones), missing required
            keys, bad values, duplicate case names or an unknown baseline.
    """
    check_keys(config, TOP_LEVEL, "the study config")
    missing = [k for k, v in TOP_LEVEL.items() if v is ... and k not in config]
    if missing:
        raise ValueError(f"The study config is missing required key(s): {', '.join(missing)}.")
    config = deep_merge({k: v for k, v in TOP_LEVEL.items() if v is not ...}, config)
    if not isinstance(config["name"], str) or not config["name"].strip():
        raise ValueError(f"name must be a non-empty string, got {config['name']!r}.")
    cases = config["cases"]
    if not isinstance(cases, list) or not cases:
        raise ValueError("cases must be a non-empty list of {name: ..., <overrides>}.")
    names = []
    for i, case in enumerate(cases):
        check_keys(case, (*CASE_ONLY, *CASE_KEYS), f"cases[{i}]")
        if not isinstance(case.get("name"), str) or not case["name"]:
            raise ValueError(f"cases[{i}] needs a non-empty string name.")
        group = case.get("group")
        if group is not None and (not isinstance(group, str) or not group):
            raise ValueError(f"cases[{i}].group must be a non-empty string, got {group!r}.")
        if not isinstance(case.get("baseline", False), bool):
            raise ValueError(
                f"cases[{i}].baseline must be true or false (mark the group's baseline case), "
                f"got {case['baseline']!r}; the top-level baseline takes a case name."
            )
        names.append(case["name"])
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"Case names must be unique; repeated: {', '.join(dupes)}.")
    repeats = config["repeats"]
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, got {repeats!r}.")
    if config["reseed"] not in RESEED_CHOICES:
        raise ValueError(
            f"reseed must be one of {', '.join(RESEED_CHOICES)}, got {config['reseed']!r}."
        )
    if config["baseline"] is not None and config["baseline"] not in names:
        raise ValueError(
            f"baseline {config['baseline']!r} is not a case; cases: {', '.join(names)}."
        )
    check_keys(config["quick"], TOP_LEVEL, "quick")
    config["table"] = _with_defaults(config["table"], TABLE, "table")
    for s in config["table"]["sets"]:
        if s not in SETS:
            raise ValueError(f"table.sets entry {s!r}; valid sets: {', '.join(SETS)}.")
    config["figures"] = _with_defaults(config["figures"], FIGURES, "figures")
    if quick:
        config = _apply_quick(config)
    config["runs"] = {case["name"]: resolve_run(config, case) for case in config["cases"]}
    config["baselines"] = resolve_baselines(config)
    return config


def load_config(path: str | Path, *, quick: bool = False) -> dict[str, Any]:
    """Read a study config with ``yaml.safe_load`` and validate it (see :func:`validate`).

    Args:
        path: the YAML file.
        quick: apply the config's ``quick`` section and shrink the grids for a smoke run.

    Raises:
        FileNotFoundError: when ``path`` does not exist.
        ValueError: for YAML syntax errors or an invalid config.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Study config {str(path)!r} not found.")
    try:
        config = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise ValueError(f"{path}: not valid YAML: {err}") from err
    if config is None:
        raise ValueError(f"{path} is empty; a study needs at least a name and cases.")
    config = validate(config, quick=quick)
    config["source"] = str(path)
    return config
