"""The dissertation's studies, run from YAML configs.

Run a study with ``python -m torchrr.experiments configs/merge_methods.yaml [--out DIR]
[--quick | --full] [--quiet] [--case NAME ...] [--workers N] [--overwrite | --resume]`` or the
``torchrr`` console script (``--workers N``: the window configurations of each search are
scored in ``N`` worker processes, one torch thread each, with the serial run's results).
Each case follows
the procedure of section 4.6: APRBS training and validation drives and an ISO 8608 test road
(section 4.1), padded with dead time (section 4.1.4) and passed through the rig; a grid
search over window configurations and the regularisation path, scored by validation output
MFFE through the rig (:func:`torchrr.selection.grid_search`, sections 4.2-4.4); the refit
model (section 4.4.3) is then scored on every set by input and output MFFE (eq. 4.2), dead
time excluded.

Outputs, in ``--out`` (default: the config's ``out``, else ``runs/<name>``), all written
atomically and nowhere else (case names become file names through a slug; a study ``name``
must be a plain folder name). The folder is checked before anything is computed: it must be
writable and, if it exists and is not empty, the run needs ``--overwrite`` (the earlier run's
files are removed first) or ``--resume`` (cases recorded with the same settings are kept).
Each case is recorded in ``cases/<slug>.json`` as soon as it finishes, so a run that fails
or is killed keeps its finished cases, and ``--resume`` runs only the rest:

- ``results.md``: the MFFE table (rows: cases, columns: set x signal), the chosen
  hyper-parameters and the settings; ``results.csv`` (long format) and ``results.json``
  (everything, including per-case resolved settings, each case's baseline and, under
  ``cases.<name>.repeats``, the per-repeat ``mffe``, ``mffe_clean`` and ``noise_floor``, so
  that P can be recomputed for any other pairing);
- ``hyperparameters.json``: chosen window, stride, merge, regressor, regularisation and
  timings per case; ``grid_<case>.csv``: every grid cell's validation MFFE;
- ``test_reconstruction*.png`` (cf. Figs. 5.13, 7.3), ``mffe_map.png`` (validation cost over
  window length x regularisation, or x overlap when strides vary; cf. Fig. 5.14) and
  ``latent_curves.png`` (validation cost along the path at the chosen window; cf. Fig. 5.16).

Config schema: YAML read with a safe loader that also refuses duplicate keys and alias bombs
(:class:`~torchrr.experiments.config.ConfigLoader`), then typed configs read by jsonargparse
(the library of ``torchrr-train``). The dataclasses of :mod:`torchrr.experiments.config` are
the single source of truth: each key is declared once there, with its type, its default and
its meaning. Unknown keys (the message lists the valid ones; rig parameters, signal keywords,
merge and regressor names included), wrong types (it says the expected one), bad choices (it
lists them), missing required keys and sizes that would exhaust memory raise ``ValueError``
before anything is computed. Top level (:class:`~torchrr.experiments.config.StudyConfig`):

``name`` (required), ``title``, ``reference``, ``description``, ``reduced``, ``seed``
    Study id (the default output folder is ``runs/<name>``, so a plain folder name: no
    ``/``, ``\\`` or ``..``) and free text for the report;
    ``reduced`` says what was scaled down from the dissertation.
``rig``, ``sensors``, ``fs_model``, ``signals``, ``noise``, ``transform``, ``sources``, ...
    The study's run settings (:class:`~torchrr.experiments.config.RunConfig`, also ``grid``,
    ``cost`` and ``refit``): the rig (``RigConfig``), physical sensor names, the model rate,
    dead time and drives (``SignalsConfig``; each set is an open ``{kind, duration, seed,
    <generator keywords>}`` mapping), measurement noise (``NoiseConfig``), numerical
    integration (``TransformConfig`` or ``null``), lab or field targets (``SourcesConfig``),
    the grid search (``GridConfig``; ``window_lengths`` a list or ``{start, stop, num}``),
    the cost sensors and what the final model is refit on.
``cases`` (required)
    A non-empty list of :class:`~torchrr.experiments.config.CaseConfig`: ``{name: ...,
    group: ..., baseline: ..., <overrides>}``. Each case deep-merges its overrides of any
    run setting over the study's; the merged settings are read as a ``RunConfig`` again, with
    its defaults filled in, and are what the runner gets (``config["runs"][name]``). Cases
    are the table's rows.
``repeats``, ``reseed``, ``baseline``
    Repeat every case (tables show mean ± standard deviation); ``reseed: noise`` (default)
    redraws only the measurement noise, ``all`` the signals too. P(MFFE < MFFE_baseline)
    over paired repeats (section 7.2) is reported against the top-level ``baseline`` (a case
    name) or, per group, against the one case of each ``group`` marked ``baseline: true``.
``table``, ``figures``
    ``TableConfig`` (column sets, signals, digits) and ``FiguresConfig`` (which figures,
    zoom, dpi).
``quick``
    A partial study config applied with ``--quick`` on top of generic caps (at most two
    window lengths and strides, a short explicit latent grid, one repeat), for smoke runs
    and tests. It is type-checked whether or not it is applied.
``full``, ``full_note``
    A partial study config applied with ``--full``: the dissertation's sampling rate and
    grid, for a study whose default is reduced so that it runs in minutes; ``full_note``
    says what still differs. Results go to ``runs/<name>-full`` by default. Type-checked
    whether or not it is applied.
``out``
    Default output folder.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from torchrr.experiments import folder
from torchrr.experiments.config import load_config, validate
from torchrr.experiments.runner import CaseFailedError, output_folder, run_case, run_study

__all__ = ["CaseFailedError", "load_config", "main", "run_case", "run_study", "validate"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="torchrr",
        description="Run dissertation studies from YAML configs (see torchrr.experiments).",
    )
    parser.add_argument("configs", nargs="+", type=Path, help="study config file(s)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (one config)")
    scale = parser.add_mutually_exclusive_group()
    scale.add_argument("--quick", action="store_true", help="tiny grids, for smoke runs")
    scale.add_argument(
        "--full", action="store_true", help="the dissertation's rate and grid (the full section)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("--case", action="append", default=None, help="run only this case")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="score window configurations in this many worker processes (one thread each)",
    )
    again = parser.add_mutually_exclusive_group()
    again.add_argument(
        "--overwrite",
        action="store_true",
        help="reuse a non-empty output folder: remove the earlier run's files, run every case",
    )
    again.add_argument(
        "--resume",
        action="store_true",
        help="reuse a non-empty output folder: keep its finished cases, run the rest",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Command line: run one or more study configs. Returns the exit status.

    Exit status 2: a config, an option or an output folder was refused before anything was
    computed; 1: a case failed (the cases finished before it are recorded, see ``--resume``).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if args.out is not None and len(args.configs) > 1:
        parser.error("--out takes one config; omit it to use runs/<name> per study.")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be at least 1, got {args.workers}.")
    try:
        # Every config and output folder is checked before any study runs.
        configs = [load_config(path, quick=args.quick, full=args.full) for path in args.configs]
        for config in configs:
            folder.check(
                output_folder(config, args.out), overwrite=args.overwrite, resume=args.resume
            )
    except (FileNotFoundError, ValueError) as err:
        print(f"torchrr: {err}", file=sys.stderr)
        return 2
    with contextlib.ExitStack() as stack:
        pool = None
        if args.workers is not None:
            pool = stack.enter_context(ProcessPoolExecutor(args.workers))
        return _run_configs(configs, args, pool)


def _run_configs(configs: list, args: argparse.Namespace, pool: ProcessPoolExecutor | None) -> int:
    for config in configs:
        try:
            doc = run_study(
                config,
                out=args.out,
                quick=args.quick,
                full=args.full,
                verbose=not args.quiet,
                cases=args.case,
                overwrite=args.overwrite,
                resume=args.resume,
                executor=pool,
            )
        except ValueError as err:
            print(f"torchrr: {config['name']}: {err}", file=sys.stderr)
            return 2
        except CaseFailedError as err:
            traceback.print_exception(err.__cause__, file=sys.stderr)
            print(f"torchrr: {config['name']}: {err}", file=sys.stderr)
            return 1
        if not args.quiet:
            out_dir = Path(doc["files"][0]).parent
            print(f"{config['name']}: {doc['wall_time_s']:.1f} s, results in {out_dir}")
    return 0
