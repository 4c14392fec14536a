"""``torchrr``: the lab workflow on files, from the command line.

Subcommands (``torchrr <command> --help`` lists each one's options)::

    torchrr identify     --drive sysid.drv --response sysid.rsp --taps 256 --out rig.pt
    torchrr fit          --train-drive ... --train-response ... --val-drive ... \\
                         --val-response ... --rig rig.pt --window-sizes 50 100 --out model.pt
    torchrr reconstruct  --model model.pt --target road.rsp --out road.drv
    torchrr iterate      --model model.pt --target road.rsp --workdir exchange \
                         --command '[controller, play, "{drive}", "{response}"]' --out road.drv
    torchrr report       --target road.rsp --achieved played.rsp --out report
    torchrr study        configs/merge_methods.yaml [--quick] [--out DIR] [--resume]

``identify`` fits a stand-in rig to a system-identification run (:mod:`torchrr.sysid`);
``fit`` selects and fits a reconstructor by output MFFE through a rig (a rig file written by
``identify`` or a ``{class_path, init_args}`` mapping such as
``'{class_path: torchrr.rig.QuarterCar, init_args: {fs: 100.0}}'``) and writes the model and
a report; ``reconstruct`` turns a measured target into a drive file; ``iterate`` corrects
that drive on the rig through files (:func:`torchrr.iterate.iterate` around
:class:`torchrr.hil.FileExchangeRig`, with drive limits checked before every play);
``report`` writes the durability comparison (:func:`torchrr.metrics.compare`) of what the
rig achieved; ``study`` runs the dissertation's studies (:mod:`torchrr.experiments`).
Options are parsed by jsonargparse (``--config`` takes a YAML file of them). Bad input
ends with a one-line message and exit status 2; a controller command that fails or times
out ends with exit status 1.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any, Literal

import yaml
from jsonargparse import ArgumentParser

from torchrr import io
from torchrr._files import atomic_write
from torchrr.persist import build, load_model, save_model
from torchrr.recording import Recording

__all__ = ["build_parser", "main"]

#: Exceptions that mean bad input (a one-line message, exit status 2), not a bug.
_BAD_INPUT = (ValueError, TypeError, FileNotFoundError, FileExistsError, KeyError)


def _subparser(description: str) -> ArgumentParser:
    parser = ArgumentParser(description=description, exit_on_error=True)
    parser.add_argument("--config", action="config", help="a YAML file of these options")
    return parser


def _identify_parser() -> ArgumentParser:
    p = _subparser("Fit a stand-in FIR rig to a recorded identification run.")
    p.add_argument("--drive", type=Path, required=True, help="drive file of the run")
    p.add_argument("--response", type=Path, required=True, help="response file of the run")
    p.add_argument("--taps", type=int, required=True, help="FIR length in samples")
    p.add_argument("--delay", type=int, default=0, help="taps ahead of the current sample")
    p.add_argument("--alpha", type=float, default=0.0, help="ridge constant")
    p.add_argument("--out", type=Path, required=True, help="rig file to write (.pt)")
    p.add_argument("--frf-plot", type=Path, default=None, help="H1 FRF figure to write")
    p.add_argument("--overwrite", type=bool, default=False)
    return p


def _fit_parser() -> ArgumentParser:
    p = _subparser("Select and fit a reconstructor by validation output MFFE through a rig.")
    for name in ("train-drive", "train-response", "val-drive", "val-response"):
        p.add_argument(f"--{name}", type=Path, required=True)
    p.add_argument("--rig", type=str, required=True, help="rig file or {class_path, init_args}")
    p.add_argument("--window-sizes", type=list[int], required=True, help="window lengths")
    p.add_argument("--strides", type=list[int], default=[1])
    p.add_argument("--merges", type=list[str], default=["ada"])
    p.add_argument(
        "--fill",
        type=float | Literal["edge"],
        default=0.0,
        help="drive samples no window's merge gives: a value, or edge (the outermost windows)",
    )
    p.add_argument("--regressors", type=list[str], default=["ridge"])
    p.add_argument("--cost", type=list[str] | None, default=None, help="cost sensors")
    p.add_argument("--out", type=Path, required=True, help="model file to write (.pt)")
    p.add_argument("--report", type=Path, default=None, help="grid CSV to write")
    p.add_argument("--overwrite", type=bool, default=False)
    p.add_argument("--quiet", type=bool, default=False)
    return p


def _reconstruct_parser() -> ArgumentParser:
    p = _subparser("Reconstruct the drive of a measured target with a fitted model.")
    p.add_argument("--model", type=Path, required=True)
    p.add_argument("--target", type=Path, required=True, help="measured responses")
    p.add_argument("--out", type=Path, required=True, help="drive file to write")
    p.add_argument("--overwrite", type=bool, default=False)
    return p


def _iterate_parser() -> ArgumentParser:
    p = _subparser("Correct a drive iteratively on a rig behind a file exchange.")
    p.add_argument("--model", type=Path, required=True)
    p.add_argument("--target", type=Path, required=True, help="measured responses")
    p.add_argument(
        "--command",
        type=list[str],
        required=True,
        help="argument list that plays {drive} and records {response} (no shell)",
    )
    p.add_argument("--workdir", type=Path, required=True, help="folder of exchanged files")
    p.add_argument("--drive", type=Path, default=None, help="start drive (default: reconstructed)")
    p.add_argument("--dead-time", type=float, default=0.0, help="seconds left out at each end")
    p.add_argument("--gain", type=float, default=1.0)
    p.add_argument("--max-iter", type=int, default=5)
    p.add_argument("--target-mffe", type=float, default=0.5, help="stop below this MFFE [%%]")
    p.add_argument("--limit-displacement", type=float | None, default=None, help="peak |u|")
    p.add_argument("--limit-velocity", type=float | None, default=None, help="peak |du/dt|")
    p.add_argument("--limit-policy", type=str, default="refuse", help="refuse, scale or clip")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per played drive")
    p.add_argument(
        "--rig-model",
        type=str | None,
        default=None,
        help="differentiable model of the rig (.pt rig file, e.g. from identify, or "
        "{class_path, init_args}): correct by least squares on it",
    )
    p.add_argument("--model-steps", type=int, default=10, help="L-BFGS steps per correction")
    p.add_argument("--out", type=Path, required=True, help="best drive file to write")
    p.add_argument("--history", type=Path, default=None, help="Markdown history to write")
    p.add_argument("--overwrite", type=bool, default=False)
    return p


def _report_parser() -> ArgumentParser:
    p = _subparser("Compare achieved responses with their target by durability measures.")
    p.add_argument("--target", type=Path, required=True)
    p.add_argument("--achieved", type=Path, required=True)
    p.add_argument("--dead-time", type=float, default=0.0, help="seconds left out at each end")
    p.add_argument("--out", type=Path, required=True, help="report folder")
    p.add_argument("--overwrite", type=bool, default=False)
    return p


def _study_parser() -> ArgumentParser:
    # Listed for --help; main() hands "study" and what follows to torchrr.experiments.
    return _subparser("Run dissertation studies: torchrr study CONFIG... [--quick] [--out DIR].")


#: Each subcommand's parser, in the order ``--help`` lists them.
_SUBCOMMANDS = {
    "identify": _identify_parser,
    "fit": _fit_parser,
    "reconstruct": _reconstruct_parser,
    "iterate": _iterate_parser,
    "report": _report_parser,
    "study": _study_parser,
}


def build_parser() -> ArgumentParser:
    """The ``torchrr`` parser with its subcommands."""
    parser = ArgumentParser(prog="torchrr", description="The lab workflow on files.")
    sub = parser.add_subcommands(required=True, dest="command")
    for name, make in _SUBCOMMANDS.items():
        sub.add_subcommand(name, make())
    return parser


def load_rig(spec: str, option: str = "--rig") -> Any:
    """A rig from a rig file (``.pt``) or a YAML ``{class_path, init_args}`` mapping."""
    if spec.endswith(".pt"):
        return load_model(spec)[0]
    try:
        description = yaml.safe_load(spec)
    except yaml.YAMLError as err:
        raise ValueError(f"{option} is neither a .pt rig file nor YAML: {err}") from None
    if not isinstance(description, dict) or "class_path" not in description:
        raise ValueError(
            f"{option} must be a .pt rig file or a {{class_path, init_args}} mapping, got {spec!r}."
        )
    return build(description)


def identify(args: Any) -> None:
    """``torchrr identify``: a stand-in rig from a recorded run."""
    from torchrr.sysid import frf_h1, identify, plot_frf

    u, z = io.load(args.drive), io.load(args.response)
    rig = identify(u, z, n_taps=args.taps, delay=args.delay, alpha=args.alpha)
    save_model(args.out, rig, metadata={"drives": list(u.channels)}, overwrite=args.overwrite)
    if args.frf_plot is not None:
        plot_frf(frf_h1(u, z), args.frf_plot, drives=u.channels, sensors=z.channels)
    print(f"identified {rig} -> {args.out}")


def fit(args: Any) -> None:
    """``torchrr fit``: the search of chapter 4 on files, then the refit model."""
    from torchrr.selection import grid_search

    rig = load_rig(args.rig)
    sets = {}
    for name in ("train", "val"):
        u = io.load(getattr(args, f"{name}_drive")).check_drives(rig)
        z = io.load(getattr(args, f"{name}_response")).select(rig.sensors).check_responses(rig)
        sets[name] = (u, z)
    found = grid_search(
        rig,
        train=(sets["train"][0].data, sets["train"][1].data),
        val=(sets["val"][0].data, sets["val"][1].data),
        window_sizes=args.window_sizes,
        strides=args.strides,
        merges=args.merges,
        fill=args.fill,
        regressors=args.regressors,
        cost=args.cost,
        verbose=not args.quiet,
    )
    u_train = sets["train"][0]
    metadata = {
        "fs": float(rig.fs),
        "drives": list(u_train.channels),
        "drive_units": list(u_train.units),
        "sensors": list(rig.sensors),
        "best": {k: v for k, v in found.best.items() if k not in ("val_mffe", "val_input_mffe")},
        "val_mffe": found.best["val_mffe"],
    }
    save_model(args.out, found.model, metadata=metadata, overwrite=args.overwrite)
    if args.report is not None:
        if args.report.exists() and not args.overwrite:
            raise FileExistsError(f"{args.report} exists; pass --overwrite true.")
        atomic_write(args.report, lambda tmp: tmp.write_text(found.to_csv()))
    b = found.best
    print(
        f"chosen: window {b['window_size']}, stride {b['stride']}, {b['merge']}, "
        f"{b['regressor']} {b['regularisation']}={b['value']:.4g}; validation MFFE "
        + ", ".join(f"{s} {v:.3g} %" for s, v in b["val_mffe"].items())
        + f" -> {args.out}"
    )


def reconstruct(args: Any) -> None:
    """``torchrr reconstruct``: a measured target to a drive file."""
    import torch

    model, meta = load_model(args.model)
    target = io.load(args.target).check_rate(meta["fs"], "the model")
    z = target.select(meta["sensors"])
    with torch.no_grad():
        u_hat = model(z.data)
    drive = Recording(u_hat, meta["fs"], tuple(meta["drives"]), tuple(meta["drive_units"]))
    io.save(args.out, drive, overwrite=args.overwrite)
    print(f"drive {drive.channels} of {drive.duration:g} s -> {args.out}")


def _scored(m: int, fs: float, dead_time: float) -> Any:
    """Mask of the samples left after ``dead_time`` seconds at each end."""
    import torch

    k = round(dead_time * fs)
    if 2 * k >= m:
        raise ValueError(f"--dead-time {dead_time:g} s leaves nothing of {m / fs:g} s.")
    mask = torch.zeros(m, dtype=torch.bool)
    mask[k : m - k] = True
    return mask


def _fresh(path: Path, overwrite: bool) -> Path:
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass --overwrite true.")
    return path


def iterate(args: Any) -> None:
    """``torchrr iterate``: play, measure, correct, on a controller behind files."""
    from torchrr.hil import FileExchangeRig
    from torchrr.iterate import iterate as correct
    from torchrr.limits import DriveLimits

    model, meta = load_model(args.model)
    target = io.load(args.target).check_rate(meta["fs"], "the model").select(meta["sensors"])
    limits = None
    if args.limit_displacement is not None or args.limit_velocity is not None:
        limits = DriveLimits(
            displacement=args.limit_displacement,
            velocity=args.limit_velocity,
            policy=args.limit_policy,
        )
    rig = FileExchangeRig(
        args.workdir,
        fs=meta["fs"],
        n_inputs=len(meta["drives"]),
        sensors=meta["sensors"],
        drive_channels=meta["drives"],
        command=args.command,
        timeout=args.timeout,
        poll=0.05,
    )
    u0 = None if args.drive is None else io.load(args.drive).check_drives(rig).data
    _fresh(args.out, args.overwrite)
    result = correct(
        rig,
        model,
        target.data,
        u0=u0,
        gain=args.gain,
        limits=limits,
        mask=_scored(target.n_samples, meta["fs"], args.dead_time),
        target_mffe=args.target_mffe,
        max_iter=args.max_iter,
        model=None if args.rig_model is None else load_rig(args.rig_model, "--rig-model"),
        model_steps=args.model_steps,
    )
    drive = Recording(result.drive, meta["fs"], tuple(meta["drives"]), tuple(meta["drive_units"]))
    io.save(args.out, drive, overwrite=args.overwrite)
    if args.history is not None:
        text = result.history.to_markdown()
        atomic_write(_fresh(args.history, args.overwrite), lambda tmp: tmp.write_text(text))
    print(
        f"best drive of iteration {result.iteration} ({result.reason}): "
        + ", ".join(f"{s} {v:.3g} %" for s, v in result.mffe.items())
        + f" -> {args.out}"
    )


def report(args: Any) -> None:
    """``torchrr report``: durability measures of achieved against target, as files."""
    from torchrr.metrics import compare

    target, achieved = io.load(args.target), io.load(args.achieved)
    achieved = achieved.check_rate(target.fs, "the target").select(target.channels)
    if achieved.n_samples != target.n_samples:
        raise ValueError(
            f"{args.achieved} has {achieved.n_samples} samples, the target {target.n_samples}."
        )
    mask = _scored(target.n_samples, target.fs, args.dead_time)
    result = compare(target.data, achieved.data, target.fs, mask=mask, sensors=target.channels)
    args.out.mkdir(parents=True, exist_ok=True)
    table = _fresh(args.out / "metrics.md", args.overwrite)
    atomic_write(table, lambda tmp: tmp.write_text(result.to_markdown() + "\n"))
    written = [table]
    try:
        written.append(result.plot(_fresh(args.out / "comparison.png", args.overwrite)))
    except ImportError:
        print("matplotlib is not installed: no figure (pip install 'torchrr[plot]').")
    print(result.to_markdown())
    print("wrote " + ", ".join(map(str, written)))


_COMMANDS = {
    "identify": identify,
    "fit": fit,
    "reconstruct": reconstruct,
    "iterate": iterate,
    "report": report,
}


def main(argv: list[str] | None = None) -> int:
    """The ``torchrr`` console script. Returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["study"]:
        from torchrr.experiments import main as study

        return study(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        _COMMANDS[args.command](args[args.command])
    except _BAD_INPUT as err:
        print(f"torchrr {args.command}: {err}", file=sys.stderr)
        return 2
    except (subprocess.CalledProcessError, TimeoutError) as err:  # the controller failed
        print(f"torchrr {args.command}: the rig failed: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
