"""The dissertation's studies, run from YAML configs.

Run a study with ``python -m torchrr.experiments configs/merge_methods.yaml [--out DIR]
[--quick] [--quiet] [--case NAME ...]`` or the ``torchrr`` console script. Each case follows
the procedure of section 4.6: APRBS training and validation drives and an ISO 8608 test road
(section 4.1), padded with dead time (section 4.1.4) and passed through the rig; a grid
search over window configurations and the regularisation path, scored by validation output
MFFE through the rig (:func:`torchrr.selection.grid_search`, sections 4.2-4.4); the refit
model (section 4.4.3) is then scored on every set by input and output MFFE (eq. 4.2), dead
time excluded.

Outputs, in ``--out`` (default: the config's ``out``, else ``runs/<name>``), all written
atomically:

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

Config schema (YAML, read with ``yaml.safe_load``; unknown keys raise ``ValueError`` listing
the valid ones). Top level:

``name`` (required)
    Study id; the default output folder is ``runs/<name>``.
``title``, ``reference``, ``description``, ``reduced``
    Free text for the report; ``reduced`` says what was scaled down from the dissertation.
``seed``
    Unused by the runner itself; signal and noise seeds are set per set (below).
``rig``
    The laboratory rig: ``kind`` (``quarter_car`` | ``linear``), ``fs`` [Hz] (default 100),
    ``params`` (``QuarterCarParams`` field overrides, Table 2.1), ``linear`` (k_NL = 0),
    ``mismatch`` (percent, eqs. 7.1-7.5; applied to the lab rig only, the field system keeps
    ``params``), ``substeps`` (RK4 steps per sample), and ``A, B, C, D`` (nested lists) for
    ``kind: linear``.
``sensors``
    Physical sensor names of the rig (default ``[sprung_acc, spring_defl]``, eq. 2.6).
``fs_model``
    Model rate [Hz] when lower than the rig's (section 6.1.1); default: the rig rate.
``signals``
    ``dead_time`` [s] or ``auto`` (the longest window, so first/middle/last merges cover the
    scored samples), and ``train`` / ``val`` / ``test``: ``{kind, duration, seed, ...}`` where
    ``kind`` is ``aprbs`` | ``iso8608`` | ``sweep`` | ``step`` and the other keys are that
    generator's keywords (e.g. ``hold``, ``max_rate``, ``low``, ``high``, ``batch`` for
    APRBS; ``road_class``, ``speed``, ``band`` for roads). Defaults: Table 5.1 APRBS of
    26.3 s (seed 0) and 15.9 s (seed 1), and a 10 s class C road (seed 2).
``noise``
    ``percent`` (eq. 5.25, of each channel's standard deviation), ``seed``, ``sets``
    (default all three). Noise corrupts the recorded physical sensors (the model's inputs
    and the scoring targets); the rig in the validation loop is noise-free.
``transform``
    ``null`` or ``{integrate: 1 | 2, detrend: none | mean | linear | [per stage]}``: the
    recorded accelerations are integrated numerically (section 5.6,
    :func:`torchrr.signals.integrate.integrate`), for the targets and for the rig in the loop
    alike; sensor names become ``*_vel`` / ``*_disp``.
``sources``
    ``{val: lab | field, test: lab | field}``: which system records the validation and test
    targets (section 7.3's laboratory and real-world validation). Default ``lab``.
``grid``
    ``window_lengths`` (seconds: a list or ``{start, stop, num}``, converted to samples at
    the model rate), ``strides`` (samples) or ``overlaps`` (proportions gamma, eqs. 5.2-5.3,
    giving a stride per window length), ``merges`` (none, first, middle, last, average,
    sigmoid, ada), ``regressors`` (pcr, ridge, plssvd, sbtr, ...), ``latent_grid``
    (``eq5.1`` or a list), ``alpha_grid`` (``dissertation`` or a list), ``rig_batch``,
    ``decomposition`` (``null`` | ``svd`` | ``gram``, PCR and Ridge paths only; ``gram``
    eigendecomposes ``X'X``: faster when windows far outnumber columns, but it squares the
    condition number, so singular values below about ``1e-8 s_max`` lose their accuracy).
``cost``
    Sensor name(s) whose mean validation MFFE is minimised; default as section 5.1.
``refit``
    What the final model (section 4.4.3) is refit on: ``train+val`` (default, the
    dissertation's procedure: training and validation recordings concatenated) or ``train``
    (training recordings alone). With ``sources.val: field`` the validation pairs come from
    the real-world system; ``train`` keeps them out of the model of the lab rig, so that they
    only choose the hyper-parameters.
``cases`` (required)
    A list of ``{name: ..., group: ..., baseline: ..., <overrides>}``: each case deep-merges
    any of ``rig, sensors, fs_model, signals, noise, transform, sources, grid, cost, refit``
    over the study settings. Cases are the table's rows. ``group`` (a label) and
    ``baseline: true`` (one case per group) define per-group baselines, below.
``repeats``, ``reseed``, ``baseline``
    Repeat every case; tables show mean ± standard deviation. ``reseed: noise`` (default)
    offsets only the noise seeds by ``1000 * repeat`` and keeps the drives and the road, as
    the repeats of section 7.2 do (Table 7.2 fixes the Table 5.1 APRBS and the road; only the
    measurement noise is stochastic); ``reseed: all`` offsets the signal seeds too.
    P(MFFE < MFFE_baseline) over paired repeats (section 7.2) is reported for every case
    that has a baseline: either the top-level ``baseline`` (a case name, one baseline for
    the whole study), or per group: every case has a ``group`` and each group marks exactly
    one case ``baseline: true``; the cases of a group must share the baseline's ``rig`` and
    ``noise`` settings (e.g. Tables 7.3-7.4: one group per rig and noise level, SBTR as the
    baseline). The two forms are exclusive. Noise floors are averaged over the repeats.
``table``
    ``sets`` (columns, default train, val, test), ``signals`` (subset and order of columns),
    ``digits``.
``figures``
    ``test``, ``map``, ``latent`` (booleans), ``zoom`` ([t0, t1] seconds of the scored test
    record), ``dpi``.
``quick``
    Overrides applied with ``--quick`` (on top of generic caps: at most two window lengths
    and strides, a short explicit latent grid, one repeat), for smoke runs and tests.
``out``
    Default output folder.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from torchrr.experiments.config import load_config, validate
from torchrr.experiments.runner import run_case, run_study

__all__ = ["load_config", "main", "run_case", "run_study", "validate"]


def main(argv: list[str] | None = None) -> int:
    """Command line: run one or more study configs. Returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="torchrr",
        description="Run dissertation studies from YAML configs (see torchrr.experiments).",
    )
    parser.add_argument("configs", nargs="+", type=Path, help="study config file(s)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (one config)")
    parser.add_argument("--quick", action="store_true", help="tiny grids, for smoke runs")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument("--case", action="append", default=None, help="run only this case")
    args = parser.parse_args(argv)
    if args.out is not None and len(args.configs) > 1:
        parser.error("--out takes one config; omit it to use runs/<name> per study.")
    for path in args.configs:
        try:
            config = load_config(path, quick=args.quick)
        except (FileNotFoundError, ValueError) as err:
            print(f"torchrr: {err}", file=sys.stderr)
            return 2
        doc = run_study(
            config, out=args.out, quick=args.quick, verbose=not args.quiet, cases=args.case
        )
        if not args.quiet:
            out_dir = Path(doc["files"][0]).parent
            print(f"{config['name']}: {doc['wall_time_s']:.1f} s, results in {out_dir}")
    return 0
