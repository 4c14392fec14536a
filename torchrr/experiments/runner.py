"""The study runner: the procedure of section 4.6 for every case of a config."""

from __future__ import annotations

import dataclasses
import functools
import math
import statistics
import time
import warnings
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

import torchrr.experiments.config as cfg
import torchrr.experiments.folder as folder
import torchrr.experiments.outputs as outputs
from torchrr.experiments.files import jsonable
from torchrr.functional import mffe
from torchrr.limits import DriveLimits, worst_status
from torchrr.rig import FunctionRig, LinearRig, QuarterCar, QuarterCarParams, section_5_1_cost
from torchrr.scoring import evaluate
from torchrr.selection import (
    SkippedCellsWarning,
    choose,
    grid_search,
    plan_search,
    refit_best,
    regressor_templates,
    template_for,
)
from torchrr.signals import add_noise, pad
from torchrr.signals.integrate import integrate

#: Sensor names after one integration (section 5.6: acceleration -> velocity -> displacement).
_INTEGRATED = {
    "sprung_acc": "sprung_vel",
    "unsprung_acc": "unsprung_vel",
    "sprung_vel": "sprung_disp",
    "unsprung_vel": "unsprung_disp",
}


@dataclasses.dataclass
class Systems:
    """The rig in the loop and the systems that record each set's targets.

    ``lab`` trains the model, scores validation candidates and reproduces the test drive.
    ``field`` is the real-world system (the rig without mismatch, section 7.3); the
    ``sources`` section picks which one records the validation and test targets.
    """

    lab: Any
    field: Any
    lab_physical: Any
    field_physical: Any
    sensors: tuple[str, ...]
    chain: Callable[[Tensor], Tensor]


def _unchanged(z: Tensor) -> Tensor:
    return z


@dataclasses.dataclass(frozen=True)
class _Chained:
    """A system followed by the sensor chain, as one callable. Module-level and built from
    picklable parts, so that a process pool (``--workers``) can send the wrapped rig."""

    system: Any
    chain: Callable[[Tensor], Tensor]

    def __call__(self, u: Tensor) -> Tensor:
        return self.chain(self.system(u))


def _quarter_car(rig: Mapping[str, Any], sensors: tuple[str, ...], mismatch: float) -> Any:
    fields = [f.name for f in dataclasses.fields(QuarterCarParams)]
    cfg.check_keys(rig["params"], fields, "rig.params")
    params = QuarterCarParams(**rig["params"])
    if rig["linear"]:
        params = params.linear()
    if mismatch:
        params = params.mismatched(mismatch)  # eqs. 7.1-7.5
    kwargs = {} if rig["substeps"] is None else {"substeps": int(rig["substeps"])}
    if rig.get("method", "auto") == "rk45":
        kwargs.update(rtol=float(rig["rtol"]), atol=float(rig["atol"]), max_step=rig["max_step"])
    if rig.get("method", "auto") != "auto":
        kwargs["method"] = rig["method"]
    return QuarterCar(params, sensors=sensors, fs=float(rig["fs"]), **kwargs)


def _linear_rig(rig: Mapping[str, Any], sensors: tuple[str, ...]) -> Any:
    mats = [torch.as_tensor(rig[m], dtype=torch.float64) for m in "ABCD"]
    mats = [m.reshape(1, 1) if m.ndim == 0 else m for m in mats]
    return LinearRig(*mats, fs=float(rig["fs"]), sensors=sensors)


def build_systems(run: Mapping[str, Any]) -> Systems:
    """Lab rig and field system of one case, with the sensor chain (e.g. integration)."""
    rig = run["rig"]
    physical = tuple(run["sensors"])
    fs = float(rig["fs"])
    if rig["kind"] == "quarter_car":
        lab = _quarter_car(rig, physical, float(rig["mismatch"]))
        field = _quarter_car(rig, physical, 0.0) if rig["mismatch"] else lab
    else:
        if rig["mismatch"]:
            raise ValueError("rig.mismatch needs rig.kind 'quarter_car' (eqs. 7.1-7.5).")
        lab = field = _linear_rig(rig, physical)

    transform = run["transform"]
    if transform is None:
        return Systems(lab, field, lab, field, physical, chain=_unchanged)
    order, detrend, rule = transform["integrate"], transform["detrend"], transform["rule"]
    sensors = list(physical)
    for _ in range(order):
        bad = [s for s in sensors if s not in _INTEGRATED]
        if bad:
            raise ValueError(
                f"transform.integrate={order} needs acceleration or velocity sensors; cannot "
                f"integrate {', '.join(bad)} (valid: {', '.join(_INTEGRATED)})."
            )
        sensors = [_INTEGRATED[s] for s in sensors]

    chain = functools.partial(integrate, fs=fs, order=order, detrend=detrend, rule=rule)

    def wrap(system: Any) -> Any:
        return FunctionRig(
            _Chained(system, chain),
            fs=fs,
            n_inputs=system.n_inputs,
            sensors=tuple(sensors),
            default_cost=section_5_1_cost(sensors),
        )

    lab_t = wrap(lab)
    field_t = lab_t if field is lab else wrap(field)
    return Systems(lab_t, field_t, lab, field, tuple(sensors), chain=chain)


def make_drive(spec: Mapping[str, Any], fs: float, where: str, seed_offset: int) -> Tensor:
    """A drive ``(B, 1, m)`` from ``{kind, duration, seed, <generator keywords>}``."""
    fn, duration, kwargs = cfg.drive_call(spec, where)
    if kwargs.get("seed") is not None:
        kwargs["seed"] = int(kwargs["seed"]) + seed_offset
    return fn(duration, fs, **kwargs)


def window_samples(lengths_s: list[float], fs_model: float) -> list[int]:
    """Window lengths in seconds to distinct sample counts at the model rate."""
    return list(dict.fromkeys(max(1, round(t * fs_model)) for t in lengths_s))


def _strides_for(size: int, grid: Mapping[str, Any]) -> list[int]:
    if grid["overlaps"] is None:
        return [int(s) for s in grid["strides"]]
    # eqs. 5.2-5.3: overlap s_gamma = floor(gamma s_w), stride s_tau = s_w - s_gamma
    return sorted({max(1, size - math.floor(g * size)) for g in grid["overlaps"]}, reverse=True)


def _grid_value(value: Any) -> Any:
    return value if isinstance(value, (int, float, str)) else float(value)


def refit_model(
    rig: Any,
    best: Mapping[str, Any],
    regressor: Any,
    sets: Mapping[str, Mapping[str, Tensor]],
    *,
    data: str = "train+val",
    fs_model: float | None = None,
) -> Any:
    """The final model of section 4.4.3: the winning cell refit on ``data``.

    ``"train+val"`` concatenates the training and validation recordings, as section 4.4.3
    does (the same fit as ``grid_search(refit=True)``); ``"train"`` refits on the training
    recordings alone, so that a validation set recorded on another system (``sources.val:
    field``, section 7.3) only chooses the hyper-parameters and never enters the model of the
    lab rig.
    """
    names = ("train", "val") if data == "train+val" else ("train",)
    return refit_best(
        best,
        regressor,
        [sets[n]["u"] for n in names],
        [sets[n]["z"] for n in names],
        fs_rig=float(rig.fs),
        fs_model=fs_model,
    )


def simulate_sets(
    run: Mapping[str, Any], systems: Systems, dead: float, seed_offset: int, signal_offset: int
) -> dict[str, dict[str, Tensor]]:
    """Drives padded with ``dead`` seconds of rest (the sets in ``signals.padded``) and the
    recorded (noisy) targets per set.

    Returns:
        ``{set: {"u", "z", "z_clean", "mask"}}``.
    """
    fs = float(run["rig"]["fs"])
    sets: dict[str, dict[str, Tensor]] = {}
    for name in cfg.SETS:
        u = make_drive(run["signals"][name], fs, f"signals.{name}", signal_offset)
        u, mask = pad(u, dead if name in run["signals"]["padded"] else 0.0, fs)
        z, z_clean = record_set(run, systems, name, u, seed_offset, mask=mask)
        sets[name] = {"u": u, "z": z, "z_clean": z_clean, "mask": mask}
    return sets


def record_set(
    run: Mapping[str, Any],
    systems: Systems,
    name: str,
    u: Tensor,
    seed_offset: int = 0,
    *,
    mask: Tensor | None = None,
) -> tuple[Tensor, Tensor]:
    """The recorded (noisy) and the noise-free targets of set ``name`` for the drive ``u``:
    played on the system its ``sources`` entry names, with the study's noise.

    Args:
        run: one case's validated run (``load_config(...)["runs"][case]``).
        systems: its rigs, from :func:`build_systems`.
        name: ``"train"``, ``"val"`` or ``"test"``; the training set is always the lab's.
        u: the drive, ``(B, q, m)``; any drive, e.g. a scaled test road.
        seed_offset: added to the noise seed, as the repeats do.
        mask: the scored samples, ``(m,)``; needed when ``noise.deviation`` is ``scored``.

    Returns:
        ``(z, z_clean)``; the same tensor twice when the set is recorded without noise.

    Raises:
        ValueError: for ``noise.deviation: scored`` without ``mask``.
    """
    noise = run["noise"]
    source = "lab" if name == "train" else run["sources"][name]
    physical = systems.lab_physical if source == "lab" else systems.field_physical
    with torch.no_grad():
        raw = physical(u)
    z_clean = systems.chain(raw)
    if not (noise["percent"] and name in noise["sets"]):
        return z_clean, z_clean
    # Noise corrupts the physical sensors, before any integration (section 5.6.1).
    seed = int(noise["seed"]) + seed_offset + cfg.SETS.index(name)
    scored = noise["deviation"] == "scored"
    if scored and mask is None:
        raise ValueError(
            f"noise.deviation: scored scales the noise of set {name!r} on its scored "
            "samples; pass that set's mask."
        )
    noisy = add_noise(raw, noise["percent"], seed=seed, mask=mask if scored else None)
    return systems.chain(noisy), z_clean


def search_case(
    run: Mapping[str, Any],
    systems: Systems,
    sets: Mapping[str, Mapping[str, Tensor]],
    sizes: list[int],
    templates: list[Any],
    verbose: bool,
    executor: Executor | None = None,
) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """Every grid cell of one case scored through the lab rig (no refit), on ``executor``
    when one is given (see :func:`~torchrr.selection.grid_search`)."""
    grid = run["grid"]
    common = dict(
        train=(sets["train"]["u"], sets["train"]["z"]),
        val=(sets["val"]["u"], sets["val"]["z"]),
        merges=list(grid["merges"]),
        fill=grid["fill"],
        regressors=templates,
        cost=run["cost"],
        latent_grid=grid["latent_grid"],
        alpha_grid=grid["alpha_grid"],
        param_grid=grid.get("param_grid"),
        val_mask=sets["val"]["mask"],
        fs_model=run["fs_model"],
        rig_batch=int(grid["rig_batch"]),
        limits=drive_limits(run),
        verbose=verbose,
        executor=executor,
    )
    groups = (
        [(sizes, _strides_for(sizes[0], grid))]
        if grid["overlaps"] is None
        else [([s], _strides_for(s, grid)) for s in sizes]
    )
    ignored = ("cost", "rig_batch", "limits", "verbose", "executor")
    checks = {k: v for k, v in common.items() if k not in ignored}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SkippedCellsWarning)
        for window_sizes, strides in groups:  # every group is checked before the first fit
            plan_search(systems.lab, window_sizes=window_sizes, strides=strides, **checks)
    table: list[dict[str, Any]] = []
    timings: dict[str, float] = {}
    for window_sizes, strides in groups:
        with warnings.catch_warnings():
            # One latent grid spans every window length by design; cells above a window's
            # rank are simply absent from the table.
            warnings.simplefilter("ignore", SkippedCellsWarning)
            found = grid_search(
                systems.lab, window_sizes=window_sizes, strides=strides, refit=False, **common
            )
        table.extend(found.table)
        for key, value in found.timings.items():
            timings[key] = timings.get(key, 0.0) + value
    return table, timings


def drive_limits(run: Mapping[str, Any]) -> DriveLimits | None:
    """The run's drive limits (its ``limits`` section), or ``None``."""
    return None if run.get("limits") is None else DriveLimits(**run["limits"])


def score_sets(
    systems: Systems,
    model: Any,
    sets: Mapping[str, Mapping[str, Tensor]],
    noise: Mapping,
    limits: DriveLimits | None = None,
) -> tuple[dict, dict, dict, dict[str, Tensor], dict[str, str]]:
    """MFFE of the final model on every set: against the recorded and the noise-free targets,
    the noise floor, the test signals for figures, and each set's worst limit status."""
    status: dict[str, str] = {}
    scores: dict[str, dict[str, float]] = {}
    clean: dict[str, dict[str, float]] = {}
    floor: dict[str, dict[str, float]] = {}
    test_signals: dict[str, Tensor] = {}
    for name, s in sets.items():
        res = evaluate(systems.lab, model, s["u"], s["z"], mask=s["mask"], limits=limits)
        scores[name] = {**res["input"], **res["output"]}
        if limits is not None:
            status[name] = worst_status(a.status for a in res["limits"])
        out_clean = mffe(s["z_clean"], res["z_hat"], s["mask"], undefined="nan").nanmean(0)
        clean[name] = {**res["input"], **dict(zip(systems.sensors, map(float, out_clean)))}
        if noise["percent"] and name in noise["sets"]:
            gap = mffe(s["z_clean"], s["z"], s["mask"], undefined="nan").nanmean(0)
            floor[name] = dict(zip(systems.sensors, map(float, gap)))
        if name == "test":
            test_signals = {
                "u": s["u"][0],
                "z": s["z"][0],
                "u_hat": res["u_played" if limits is not None else "u_hat"][0],
                "z_hat": res["z_hat"][0],
                "mask": s["mask"],
            }
    return scores, clean, floor, test_signals, status


def run_case(
    run: Mapping[str, Any],
    *,
    seed_offset: int = 0,
    signal_seed_offset: int | None = None,
    verbose: bool = False,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """One case: simulate the sets, cross-validate through the rig, refit, evaluate.

    Args:
        run: the resolved settings of one case (``config["runs"][name]``).
        seed_offset: added to the noise seeds.
        signal_seed_offset: added to the drive (signal) seeds; default ``seed_offset``.
            A study repeat with ``reseed: noise`` keeps the signals (offset 0) and redraws
            only the noise.
        verbose: progress bars.
        executor: where the search scores its window configurations (a process pool, a
            Dask cluster's executor; see :func:`~torchrr.selection.grid_search`); ``None``:
            one after the other here. The results are those of the serial run.

    Returns:
        ``mffe`` (set -> signal -> MFFE %, against the recorded targets), ``mffe_clean``
        (against noise-free targets; equal without noise), ``noise_floor``, ``best``,
        ``table`` (every grid cell), ``timings`` and the test ``signals`` for figures.
    """
    t0 = time.perf_counter()
    systems = build_systems(run)
    fs = float(run["rig"]["fs"])
    fs_model = float(run["fs_model"] or fs)
    grid = run["grid"]
    lengths = cfg.window_lengths(grid["window_lengths"])
    dead = cfg.dead_time(run)
    signal_offset = seed_offset if signal_seed_offset is None else int(signal_seed_offset)
    sets = simulate_sets(run, systems, dead, seed_offset, signal_offset)
    timings: dict[str, float] = {"data": time.perf_counter() - t0}

    # The templates the search uses, so that the refit keeps every hyper-parameter.
    templates = regressor_templates(grid["regressors"], grid["decomposition"])
    sizes = window_samples(lengths, fs_model)
    table, found = search_case(run, systems, sets, sizes, templates, verbose, executor)
    timings.update(found)
    best = choose(table)
    # The final model (section 4.4.3), refit on the data that ``refit`` names.
    t_refit = time.perf_counter()
    template = template_for(best, templates)
    model = refit_model(
        systems.lab, best, template, sets, data=run["refit"], fs_model=run["fs_model"]
    )
    timings["refit"] = timings.get("refit", 0.0) + time.perf_counter() - t_refit

    t_eval = time.perf_counter()
    scores, clean, floor, test_signals, limited = score_sets(
        systems, model, sets, run["noise"], drive_limits(run)
    )
    timings["evaluate"] = time.perf_counter() - t_eval
    timings["case_total"] = time.perf_counter() - t0
    best = {k: _grid_value(v) if k == "value" else v for k, v in best.items()}
    best["window_length_s"] = best["window_size"] / fs_model
    best["overlap"] = 1.0 - best["stride"] / best["window_size"]
    return {
        "mffe": scores,
        "mffe_clean": clean,
        "noise_floor": floor,
        "best": best,
        "table": table,
        "timings": timings,
        "sensors": list(systems.sensors),
        "inputs": [k for k in scores["train"] if k not in systems.sensors],
        "fs": fs,
        "fs_model": fs_model,
        "dead_time": dead,
        "refit": run["refit"],
        "limits": limited,
        "signals": test_signals,
    }


def _aggregate(runs: list[dict[str, Any]], key: str) -> tuple[dict, dict]:
    mean: dict[str, dict[str, float]] = {}
    std: dict[str, dict[str, float]] = {}
    for set_name, row in runs[0][key].items():
        mean[set_name], std[set_name] = {}, {}
        for signal in row:
            values = [r[key][set_name][signal] for r in runs]
            mean[set_name][signal] = statistics.fmean(values)
            std[set_name][signal] = statistics.stdev(values) if len(values) > 1 else 0.0
    return mean, std


def _beats(case: list[dict], base: list[dict]) -> dict[str, dict[str, float]]:
    """P(MFFE_case < MFFE_baseline) over paired repeats, per set and signal (section 7.2)."""
    out: dict[str, dict[str, float]] = {}
    for set_name, row in case[0]["mffe"].items():
        out[set_name] = {}
        for signal in row:
            pairs = [
                (c["mffe"][set_name][signal], b["mffe"][set_name].get(signal, math.nan))
                for c, b in zip(case, base)
            ]
            out[set_name][signal] = sum(c < b for c, b in pairs) / len(pairs)
    return out


def _summary(
    runs: list[dict[str, Any]], results: Mapping[str, list[dict[str, Any]]], base: str | None
) -> dict[str, Any]:
    """One case's row of the results document: means, spreads, repeats and baseline odds."""
    mean, std = _aggregate(runs, "mffe")
    clean, _ = _aggregate(runs, "mffe_clean")
    floor, floor_std = _aggregate(runs, "noise_floor")
    out = {
        "mffe": mean,
        "mffe_std": std,
        "mffe_clean": clean,
        # Section 7.2's baseline: the noise floor averaged over the repeats.
        "noise_floor": floor,
        "noise_floor_std": floor_std,
        "repeats": {
            "mffe": [r["mffe"] for r in runs],
            "mffe_clean": [r["mffe_clean"] for r in runs],
            "noise_floor": [r["noise_floor"] for r in runs],
        },
        "refit": runs[0]["refit"],
        "best": [r["best"] for r in runs],
        "timings": [r["timings"] for r in runs],
        "sensors": runs[0]["sensors"],
        "inputs": runs[0]["inputs"],
    }
    if base is not None and base in results:
        out["baseline"] = base
        out["p_beats_baseline"] = _beats(runs, results[base])
    return out


class CaseFailedError(RuntimeError):
    """A case of a study failed; the cases finished before it are recorded in its folder.

    Attributes:
        case: the name of the case that failed (its exception is ``__cause__``).
        finished: the cases recorded in ``folder / "cases"``, this run's and earlier ones'.
        folder: the study's output folder.
    """

    def __init__(self, case: str, finished: list[str], folder: Path, err: BaseException):
        self.case, self.finished, self.folder = case, finished, folder
        kept = (
            f"the {len(finished)} finished case(s) ({', '.join(finished)}) are recorded in "
            f"{str(folder / 'cases')!r}"
            if finished
            else "no case had finished"
        )
        super().__init__(
            f"case {case!r} failed ({type(err).__name__}: {err}); {kept}. Fix the cause and "
            "rerun with --resume (resume=True) to run only the cases that did not finish."
        )


def _selected(config: Mapping[str, Any], cases: list[str] | None) -> list[str]:
    names = [c["name"] for c in config["cases"]]
    if cases:
        unknown = [c for c in cases if c not in names]
        if unknown:
            raise ValueError(f"Unknown case(s) {', '.join(unknown)}; cases: {', '.join(names)}.")
        names = [n for n in names if n in cases]
    return names


def output_folder(config: Mapping[str, Any], out: str | Path | None = None) -> Path:
    """The study's output folder: ``out``, else the config's ``out``, else ``runs/<name>``."""
    default = Path("runs") / (config["name"] + ("-full" if config.get("_full") else ""))
    return Path(out or config["out"] or default)


def _case_settings(config: Mapping[str, Any], name: str) -> dict[str, Any]:
    """What a case record must match to be resumed: the run settings and the repeats."""
    return {
        **config["runs"][name],
        "repeats": config["repeats"],
        "reseed": config.get("reseed", "noise"),
    }


def _run_repeats(
    config: Mapping[str, Any], name: str, verbose: bool, executor: Executor | None
) -> list[dict[str, Any]]:
    """Every repeat of one case (section 7.2's paired repeats)."""
    runs = []
    reseed = config.get("reseed", "noise")
    for r in range(config["repeats"]):
        res = run_case(
            config["runs"][name],
            seed_offset=1000 * r,
            signal_seed_offset=1000 * r if reseed == "all" else 0,
            verbose=verbose,
            executor=executor,
        )
        runs.append(res)
        if verbose:
            b = res["best"]
            print(
                f"[{config['name']}] {name} (repeat {r}): T_w={b['window_length_s']:.3g} s, "
                f"stride={b['stride']}, {b['regularisation']}={b['value']:.4g}, "
                f"{res['timings']['case_total']:.1f} s",
                flush=True,
            )
    return runs


def _run_cases(
    config: Mapping[str, Any],
    names: list[str],
    out_dir: Path,
    resume: bool,
    verbose: bool,
    executor: Executor | None,
) -> dict[str, list[dict[str, Any]]]:
    """Run (or, resuming, load) every case, recording each one as soon as it finishes."""
    results: dict[str, list[dict[str, Any]]] = {}
    for name in names:
        settings = _case_settings(config, name)
        runs = folder.read_case(out_dir, name, settings) if resume else None
        if runs is not None:
            if verbose:
                print(f"[{config['name']}] {name}: finished by an earlier run, kept", flush=True)
        else:
            try:
                runs = _run_repeats(config, name, verbose, executor)
            except Exception as err:
                raise CaseFailedError(name, list(results), out_dir, err) from err
            folder.write_case(out_dir, name, runs, settings)
        results[name] = runs
    return results


def run_study(
    config: Mapping[str, Any] | str | Path,
    *,
    out: str | Path | None = None,
    quick: bool = False,
    full: bool = False,
    verbose: bool = False,
    cases: list[str] | None = None,
    overwrite: bool = False,
    resume: bool = False,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Run every case of a study and write its tables, hyper-parameters and figures.

    Before anything is computed, the config is validated, every case's rig is built and the
    output folder is checked (:func:`torchrr.experiments.folder.prepare`): it must be a
    writable folder, and an existing non-empty one needs ``overwrite`` or ``resume``. Each
    case is recorded in ``cases/<slug>.json`` as soon as it finishes.

    Args:
        config: a validated config (:func:`~torchrr.experiments.load_config`) or a YAML path.
        out: output folder; default the config's ``out``, else ``runs/<name>``.
        quick: shrink the grids (only when ``config`` is a path; pass ``quick`` to
            ``load_config`` otherwise).
        verbose: progress bars and one line per case.
        cases: run only these case names.
        overwrite: reuse a non-empty folder, removing the files of the earlier run first.
        resume: reuse a non-empty folder, keeping the cases its records hold (recorded
            with the same settings) and running only the others.
        executor: scores each case's window configurations (see :func:`run_case`); the
            caller owns it and shuts it down.

    Returns:
        The results document that is also written to ``results.json``, with ``files``: the
        paths written.

    Raises:
        ValueError: before anything is computed, for an invalid config, an unknown case, a
            rig that cannot be built, or an output folder that cannot take the results.
        CaseFailedError: when a case fails; the finished cases stay recorded.
    """
    if not isinstance(config, Mapping):
        config = cfg.load_config(config, quick=quick, full=full)
    elif "runs" not in config:
        config = cfg.validate(dict(config), quick=quick, full=full)
    names = _selected(config, cases)
    for name in names:
        build_systems(config["runs"][name])  # sensor names, integration: refused up front
    out_dir = output_folder(config, out)
    folder.prepare(out_dir, overwrite=overwrite, resume=resume)
    t0 = time.perf_counter()
    results = _run_cases(config, names, out_dir, resume, verbose, executor)
    wall = time.perf_counter() - t0

    reseed = config.get("reseed", "noise")
    baselines = config.get("baselines") or cfg.resolve_baselines(config)
    summary = {name: _summary(runs, results, baselines.get(name)) for name, runs in results.items()}
    doc = {
        "study": config["name"],
        "title": config["title"],
        "reference": config["reference"],
        "reduced": config["reduced"],
        "quick": bool(quick or config.get("_quick", False)),
        "full": bool(full or config.get("_full", False)),
        "repeats": config["repeats"],
        "reseed": reseed,
        "baseline": config["baseline"],
        "baselines": {n: b for n, b in baselines.items() if n in results},
        "wall_time_s": wall,
        "cases": summary,
        "settings": {n: jsonable(config["runs"][n]) for n in names},
        "source": config.get("source"),
    }
    files = outputs.write_all(out_dir, config, doc, results)
    folder.remove_stale(out_dir, files)
    doc["files"] = [str(f) for f in files]
    return doc
