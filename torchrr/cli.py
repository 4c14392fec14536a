"""``torchrr``: the lab workflow on files, from the command line.

Subcommands (``torchrr <command> --help`` lists each one's options)::

    torchrr identify     --drive sysid.drv --response sysid.rsp --taps 256 --out rig.pt
    torchrr fit          --train-drive ... --train-response ... --val-drive ... \\
                         --val-response ... --rig rig.pt --window-sizes 50 100 --out model.pt
    torchrr reconstruct  --model model.pt --target road.rsp --out road.drv
    torchrr study        configs/merge_methods.yaml [--quick] [--out DIR] [--resume]

``identify`` fits a stand-in rig to a system-identification run (:mod:`torchrr.sysid`);
``fit`` selects and fits a reconstructor by output MFFE through a rig (a rig file written by
``identify`` or a ``{class_path, init_args}`` mapping such as
``'{class_path: torchrr.rig.QuarterCar, init_args: {fs: 100.0}}'``) and writes the model and
a report; ``reconstruct`` turns a measured target into a drive file; ``study`` runs the
dissertation's studies (:mod:`torchrr.experiments`). Options are parsed by jsonargparse
(``--config`` takes a YAML file of them). Bad input ends with a one-line message and exit
status 2; a progress bar shows the search.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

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


def build_parser() -> ArgumentParser:
    """The ``torchrr`` parser with its subcommands."""
    parser = ArgumentParser(prog="torchrr", description="The lab workflow on files.")
    sub = parser.add_subcommands(required=True, dest="command")

    p = _subparser("Fit a stand-in FIR rig to a recorded identification run.")
    p.add_argument("--drive", type=Path, required=True, help="drive file of the run")
    p.add_argument("--response", type=Path, required=True, help="response file of the run")
    p.add_argument("--taps", type=int, required=True, help="FIR length in samples")
    p.add_argument("--delay", type=int, default=0, help="taps ahead of the current sample")
    p.add_argument("--alpha", type=float, default=0.0, help="ridge constant")
    p.add_argument("--out", type=Path, required=True, help="rig file to write (.pt)")
    p.add_argument("--frf-plot", type=Path, default=None, help="H1 FRF figure to write")
    p.add_argument("--overwrite", type=bool, default=False)
    sub.add_subcommand("identify", p)

    p = _subparser("Select and fit a reconstructor by validation output MFFE through a rig.")
    for name in ("train-drive", "train-response", "val-drive", "val-response"):
        p.add_argument(f"--{name}", type=Path, required=True)
    p.add_argument("--rig", type=str, required=True, help="rig file or {class_path, init_args}")
    p.add_argument("--window-sizes", type=list[int], required=True, help="window lengths")
    p.add_argument("--strides", type=list[int], default=[1])
    p.add_argument("--merges", type=list[str], default=["ada"])
    p.add_argument("--regressors", type=list[str], default=["ridge"])
    p.add_argument("--cost", type=list[str] | None, default=None, help="cost sensors")
    p.add_argument("--out", type=Path, required=True, help="model file to write (.pt)")
    p.add_argument("--report", type=Path, default=None, help="grid CSV to write")
    p.add_argument("--overwrite", type=bool, default=False)
    p.add_argument("--quiet", type=bool, default=False)
    sub.add_subcommand("fit", p)

    p = _subparser("Reconstruct the drive of a measured target with a fitted model.")
    p.add_argument("--model", type=Path, required=True)
    p.add_argument("--target", type=Path, required=True, help="measured responses")
    p.add_argument("--out", type=Path, required=True, help="drive file to write")
    p.add_argument("--overwrite", type=bool, default=False)
    sub.add_subcommand("reconstruct", p)

    # Listed for --help; main() hands "study" and what follows to torchrr.experiments.
    p = _subparser("Run dissertation studies: torchrr study CONFIG... [--quick] [--out DIR].")
    sub.add_subcommand("study", p)
    return parser


def load_rig(spec: str) -> Any:
    """A rig from a rig file (``.pt``) or a YAML ``{class_path, init_args}`` mapping."""
    if spec.endswith(".pt"):
        return load_model(spec)[0]
    try:
        description = yaml.safe_load(spec)
    except yaml.YAMLError as err:
        raise ValueError(f"--rig is neither a .pt rig file nor YAML: {err}") from None
    if not isinstance(description, dict) or "class_path" not in description:
        raise ValueError(
            f"--rig must be a .pt rig file or a {{class_path, init_args}} mapping, got {spec!r}."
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


_COMMANDS = {"identify": identify, "fit": fit, "reconstruct": reconstruct}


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
    return 0


if __name__ == "__main__":
    sys.exit(main())
