"""Study configs: typed sections read by jsonargparse, and their resolution into runs.

The dataclasses below are the schema of a study config (:class:`StudyConfig` and its
sections): each option is declared once, with its type and its default. A config is read
through ``jsonargparse.ArgumentParser`` instances built from these types, so that an unknown
key, a wrong type or a bad choice is refused before anything is computed:

1. the top level as a :class:`StudyConfig`, whose run sections are partial overrides;
2. every case as a :class:`CaseConfig`: a name, a baseline group and flag, and overrides
   of any :class:`RunConfig` key;
3. every resolved run: the study's run settings with the case's deep-merged over them,
   read as a :class:`RunConfig`, which fills in the defaults. :func:`validate` returns
   these as plain dicts in ``config["runs"]``; the runner consumes them.

A refusal raises ``ValueError`` with the offending key, e.g. ``case 'a': grid.strides[0]
must be an integer >= 1, got 0.``, and for unknown keys the valid ones. The few rules the
types cannot express are checked by hand afterwards: non-empty lists (fields declared with
``metadata={"non_empty": True}``), ``rig.kind: linear`` needs its matrices, every signal set
needs a kind and a duration, unique case names, and the baselines (:func:`resolve_baselines`).
So are the names inside open mappings and lists (rig parameters, signal keywords, merge and
regressor names), the study name (a plain folder name), case names that would share a file
name, and sizes that would exhaust memory (:data:`MAX_WINDOW_LENGTHS`,
:data:`MAX_RECORD_SAMPLES`; :class:`ConfigLoader` bounds YAML alias expansion).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import inspect
import math
import types
import typing
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml
from jsonargparse import ArgumentError, ArgumentParser, Namespace
from jsonargparse.typing import NonNegativeInt, NotEmptyStr, PositiveInt, restricted_number_type

from torchrr.experiments.files import check_folder_name, slug
from torchrr.functional import MERGE_METHODS
from torchrr.limits import POLICIES as LIMIT_POLICIES
from torchrr.limits import DriveLimits
from torchrr.nn.regressors.base import DECOMPOSITIONS
from torchrr.reconstruct import resolve_regressor
from torchrr.rig import QuarterCarParams
from torchrr.signals import GENERATORS, rational_ratio
from torchrr.signals.integrate import DETREND_METHODS, RULES

Finite = restricted_number_type(
    "FiniteFloat", float, [(">", -math.inf), ("<", math.inf)], docstring="A finite float."
)
Positive = restricted_number_type(
    "FinitePositiveFloat", float, [(">", 0.0), ("<", math.inf)], docstring="A finite float > 0."
)
NonNegative = restricted_number_type(
    "FiniteNonNegativeFloat", float, [(">=", 0.0), ("<", math.inf)], docstring="A float >= 0."
)
Proportion = restricted_number_type(
    "OverlapProportion", float, [(">=", 0.0), ("<", 1.0)], docstring="gamma in [0, 1), eq. 5.2."
)
Percentage = restricted_number_type(
    "MismatchPercentage", float, [(">=", 0.0), ("<", 100.0)], docstring="A percentage < 100."
)
SetName = Literal["train", "val", "test"]
Source = Literal["lab", "field"]
Detrend = Literal[DETREND_METHODS]  # type: ignore[valid-type]
Matrix = list[list[float]] | list[float] | float | None

#: The three recordings of a case, in the order they are simulated.
SETS: tuple[str, ...] = typing.get_args(SetName)

#: Bounds that keep a config from exhausting memory before anything runs: window lengths
#: of a ``{start, stop, num}`` range, samples of one padded recording at the rig rate, and
#: nodes of a YAML file with its aliases expanded (the "billion laughs" bomb).
MAX_WINDOW_LENGTHS = 10_000
MAX_RECORD_SAMPLES = 10_000_000
MAX_YAML_NODES = 200_000

#: Drive keywords that the runner sets itself, never a config.
RESERVED_SIGNAL_KEYS = ("duration", "fs", "generator", "dtype", "device")

#: What ``--quick`` does on top of a config's own ``quick`` section.
QUICK_DEFAULTS = {"max_window_lengths": 2, "max_strides": 2, "max_latent": 6}

_NON_EMPTY = {"non_empty": True}


def _listed(*default: Any) -> Any:
    """A list field that must not be empty, with ``default`` as its default."""
    return field(default_factory=lambda: list(default), metadata=_NON_EMPTY)


@dataclass(kw_only=True)
class WindowRange:
    """Window lengths as an inclusive linspace: ``num`` values from ``start`` to ``stop`` [s]."""

    start: Positive
    stop: Positive
    num: PositiveInt


@dataclass(kw_only=True)
class RigConfig:
    """The laboratory rig.

    Attributes:
        kind: the simulated quarter car or a linear state-space model.
        fs: rig sampling rate [Hz].
        params: ``QuarterCarParams`` field overrides (Table 2.1); the runner checks the names.
        linear: drop the cubic stiffness (k_NL = 0).
        mismatch: percent perturbation of the lab rig (eqs. 7.1-7.5, quarter car only); the
            field system keeps ``params``.
        substeps: RK4 steps per sample (default: the rig's).
        method: the quarter car's integration (:class:`~torchrr.rig.QuarterCar`):
            ``auto``, ``rk4``, ``exact`` or ``rk45``, a variable-step solver interpolated at
            the samples, as a block-diagram tool records (the hypothesis of Table 7.8).
        rtol: relative tolerance of ``rk45`` (Simulink's default 1e-3).
        atol: absolute tolerance of ``rk45``.
        max_step: largest ``rk45`` step [s]; default unbounded.
        A: state matrix of ``kind: linear`` as nested lists; likewise ``B``, ``C``, ``D``.
    """

    kind: Literal["quarter_car", "linear"] = "quarter_car"
    fs: Positive = 100.0
    params: dict[str, float] = field(default_factory=dict)
    linear: bool = False
    mismatch: Percentage = 0.0
    substeps: PositiveInt | None = None
    method: Literal["auto", "rk4", "exact", "rk45"] = "auto"
    rtol: Positive = 1e-3
    atol: Positive = 1e-6
    max_step: Positive | None = None
    A: Matrix = None
    B: Matrix = None
    C: Matrix = None
    D: Matrix = None


@dataclass(kw_only=True)
class SignalsConfig:
    """Dead time (section 4.1.4) and the drive of each set (section 4.1).

    Each set is an open mapping ``{kind, duration, seed, <generator keywords>}``: ``kind`` is
    ``aprbs``, ``iso8608``, ``sweep`` or ``step``, ``duration`` is in seconds, and the other
    keys are that generator's keywords (e.g. ``hold``, ``max_rate``, ``low``, ``high`` for
    APRBS; ``road_class``, ``speed``, ``band`` for roads), which the runner checks against
    its signature. A set that keeps the default ``kind`` merges over the default below; a set
    of another kind starts from scratch, since APRBS keywords mean nothing to a road.

    Attributes:
        dead_time: padding [s] around every drive, or ``auto``: as long as the longest
            window, so that first, middle and last merges cover the scored samples.
        padded: the sets that get the dead time. Table 5.12's window count (n = 26306 -
            5754 + 1 at T_w = 5.754 s) shows that the dissertation windowed the training
            record itself; ``padded: [val, test]`` does the same (the APRBS starts from
            rest, so the rig still does). An unpadded set is scored on all its samples,
            its ends included.
        train: training drive (Table 5.1 APRBS, 26.3 s).
        val: validation drive (Table 5.1 APRBS, 15.9 s).
        test: test drive (ISO 8608 class C road, 10 s).
    """

    dead_time: NonNegative | Literal["auto"] = 1.0
    padded: list[SetName] = field(default_factory=lambda: list(SETS))
    train: dict[str, Any] = field(
        default_factory=lambda: {"kind": "aprbs", "duration": 26.3, "seed": 0}
    )
    val: dict[str, Any] = field(
        default_factory=lambda: {"kind": "aprbs", "duration": 15.9, "seed": 1}
    )
    test: dict[str, Any] = field(
        default_factory=lambda: {"kind": "iso8608", "duration": 10.0, "seed": 2}
    )


@dataclass(kw_only=True)
class NoiseConfig:
    """Measurement noise (eq. 5.25).

    Noise corrupts the recorded physical sensors (the model's inputs and the scoring
    targets), before any integration; the rig in the validation loop is noise-free.

    Attributes:
        percent: noise standard deviation in percent of each channel's.
        seed: noise seed, offset per set and per repeat.
        sets: the sets whose recordings are noisy.
        deviation: the samples each channel's deviation is taken over: ``record``, the
            whole recorded record with its dead time (the shipped studies), or ``scored``,
            the scored samples alone, as for a record windowed without dead time (the same
            draw, scaled up; ``examples/noise_floor.py``).
    """

    percent: NonNegative = 0.0
    seed: int = 100
    sets: list[SetName] = _listed(*SETS)
    deviation: Literal["record", "scored"] = "record"


@dataclass(kw_only=True)
class TransformConfig:
    """Numerical integration of the recorded accelerations (section 5.6).

    The targets and the rig in the loop are integrated alike
    (:func:`torchrr.signals.integrate.integrate`); sensor names become ``*_vel`` or
    ``*_disp``.

    Attributes:
        integrate: how many times: 1 (velocity) or 2 (displacement).
        detrend: one method for every stage, or one per stage.
        rule: ``trapezoid`` or ``rectangle`` (see :mod:`torchrr.signals.integrate`).
    """

    integrate: Literal[1, 2] = 1
    detrend: Detrend | list[Detrend] = "none"
    rule: Literal[RULES] = "trapezoid"  # type: ignore[valid-type]


@dataclass(kw_only=True)
class SourcesConfig:
    """Which system records the validation and test targets (section 7.3).

    ``lab`` is the rig that records the training data and is in the validation loop;
    ``field`` is the real-world system (the rig without ``mismatch``).
    """

    val: Source = "lab"
    test: Source = "lab"


@dataclass(kw_only=True)
class GridConfig:
    """The grid search over window configurations and regularisation (sections 4.2-4.4).

    Attributes:
        window_lengths: seconds, a list or a :class:`WindowRange`; converted to samples at
            the model rate.
        strides: window strides in samples.
        overlaps: proportions gamma (eqs. 5.2-5.3), giving a stride per window length; they
            replace ``strides`` when given.
        merges: merge methods (none, first, middle, last, average, sigmoid, ada).
        fill: value of the drive samples that no window's merge rule gives (the ends of
            the block merges), or ``edge``: from the outermost windows' own predictions
            (:func:`torchrr.functional.fill_edges`).
        regressors: registry names (pcr, ridge, plssvd, sbtr, ...), import paths of a
            user's regressor class (``mypackage.MyRegressor``), or ``{class_path,
            init_args}`` mappings (see :func:`torchrr.reconstruct.resolve_regressor`).
        param_grid: explicit values of other swept hyper-parameters by name, for a user's
            regressor whose ``regularisation`` is neither ``n_components`` nor ``alpha``.
        latent_grid: ``eq5.1`` or explicit latent-variable counts.
        alpha_grid: ``dissertation`` or explicit ridge constants.
        rig_batch: candidate drives simulated per rig call.
        decomposition: PCR, Ridge, SBTR and FIR paths only: ``svd``, ``gram``, ``structured`` or
            ``None`` (the regressor's default). ``gram`` eigendecomposes ``X'X``: faster when
            windows far outnumber columns, but it squares the condition number, so singular
            values below about ``1e-8 s_max`` lose their accuracy. ``structured`` does the
            same from ``X'X`` and ``X'Y`` computed on the signals, without forming windows
            (memory ``O(p^2)``), and falls back to the SVD where the Gram is too
            ill-conditioned for its dtype (see ``torchrr.nn.regressors.base.gram_route``).
    """

    window_lengths: list[Positive] | WindowRange = _listed(1.0)
    strides: list[PositiveInt] = _listed(1)
    overlaps: list[Proportion] | None = field(default=None, metadata=_NON_EMPTY)
    merges: list[str] = _listed("ada")
    fill: Finite | Literal["edge"] = 0.0
    regressors: list[str | dict[str, Any]] = _listed("sbtr")
    latent_grid: Literal["eq5.1"] | list[PositiveInt] = field(default="eq5.1", metadata=_NON_EMPTY)
    alpha_grid: Literal["dissertation"] | list[NonNegative] = field(
        default="dissertation", metadata=_NON_EMPTY
    )
    rig_batch: PositiveInt = 16
    decomposition: Literal[DECOMPOSITIONS] | None = None  # type: ignore[valid-type]
    param_grid: dict[str, list[Any]] | None = None


Level = Positive | list[Positive] | None


@dataclass(kw_only=True)
class LimitsConfig:
    """Drive limits of the lab's actuators (:class:`~torchrr.limits.DriveLimits`).

    Every validation drive of the search and every final drive is limited by ``policy``
    before the rig plays it; the search table's ``limits`` column and the result's
    ``limits`` (set -> status) say what was done.

    Attributes:
        displacement: peak ``|u|`` (m), one value or one per drive channel.
        velocity: peak ``|du/dt|`` (m/s).
        acceleration: peak ``|d2u/dt2|`` (m/s^2).
        rms: RMS level of each channel (m).
        policy: ``refuse`` (the cell scores inf), ``scale`` or ``clip`` (with a taper).
        taper: half-length [s] of the gain envelope of ``clip``.
    """

    displacement: Level = None
    velocity: Level = None
    acceleration: Level = None
    rms: Level = None
    policy: Literal[LIMIT_POLICIES] = "scale"  # type: ignore[valid-type]
    taper: Positive = 0.1


@dataclass(kw_only=True)
class RunConfig:
    """Everything that defines one run of the procedure: the keys a case may override.

    Attributes:
        rig: the laboratory rig.
        sensors: physical sensor names of the rig (eq. 2.6).
        fs_model: model rate [Hz] below the rig's (section 6.1.1); default: the rig rate.
        signals: dead time and drives.
        noise: measurement noise.
        transform: ``None`` or the numerical integration of the recordings.
        sources: lab or field targets for validation and test.
        grid: the grid search.
        cost: sensor names whose mean validation MFFE is minimised; default as section 5.1.
        refit: what the final model (section 4.4.3) is refit on: ``train+val`` (the
            dissertation's procedure) or ``train`` alone, so that field validation pairs
            (``sources.val: field``) only choose the hyper-parameters.
        limits: the actuators' drive limits; none by default.
    """

    rig: RigConfig = field(default_factory=RigConfig)
    sensors: list[str] = _listed("sprung_acc", "spring_defl")
    fs_model: Positive | None = None
    signals: SignalsConfig = field(default_factory=SignalsConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    transform: TransformConfig | None = None
    sources: SourcesConfig = field(default_factory=SourcesConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    cost: list[str] | None = field(default=None, metadata=_NON_EMPTY)
    refit: Literal["train+val", "train"] = "train+val"
    limits: LimitsConfig | None = None


@dataclass(kw_only=True)
class _CaseLabel:
    name: NotEmptyStr
    group: NotEmptyStr | None = None
    baseline: bool = False


@dataclass(kw_only=True)
class CaseConfig(RunConfig, _CaseLabel):
    """One row of the table: a name and overrides of any :class:`RunConfig` key.

    The overrides deep-merge over the study's run settings: nested mappings merge, anything
    else replaces.

    Attributes:
        name: the table's row name (unique).
        group: baseline group label, with per-group baselines (see :class:`StudyConfig`).
        baseline: this case is its group's baseline.
    """


@dataclass(kw_only=True)
class TableConfig:
    """The MFFE table: its column ``sets``, the ``signals`` (subset and order), ``digits``."""

    sets: list[SetName] = field(default_factory=lambda: list(SETS))
    signals: list[str] | None = None
    digits: NonNegativeInt = 2


@dataclass(kw_only=True)
class FiguresConfig:
    """The ``test``, ``map`` and ``latent`` figures, the test ``zoom`` [t0, t1] s, ``dpi``."""

    test: bool = True
    map: bool = True
    latent: bool = True
    zoom: list[float] | None = None
    dpi: PositiveInt = 110


@dataclass(kw_only=True)
class _StudyText:
    name: NotEmptyStr
    title: str = ""
    reference: str = ""
    description: str = ""
    reduced: str = ""
    seed: int = 0


@dataclass(kw_only=True)
class StudyConfig(RunConfig, _StudyText):
    """A study config: report text, the study's run settings, and the cases.

    P(MFFE < MFFE_baseline) over paired repeats (section 7.2) is reported for every case
    that has a baseline: either the top-level ``baseline`` (one case for the whole study),
    or per group: every case has a ``group`` and each group marks exactly one case
    ``baseline: true``; the cases of a group must share its baseline's ``rig`` and ``noise``
    (e.g. Tables 7.3-7.4: one group per rig and noise level). The two forms are exclusive.

    Attributes:
        name: study id; the default output folder is ``runs/<name>``.
        title: report title; likewise ``reference``, ``description`` and ``reduced`` (what
            was scaled down from the dissertation) are free text for the report.
        seed: unused by the runner: signal and noise seeds are set per set.
        cases: the table's rows.
        repeats: repeats of every case; tables show mean +- standard deviation.
        reseed: ``noise`` offsets only the noise seeds by ``1000 * repeat``, keeping the
            drives and the road (as the repeats of section 7.2 do); ``all`` offsets the
            signal seeds too.
        baseline: one case name for the whole study.
        table: the MFFE table.
        figures: the figures.
        quick: a partial study config applied with ``--quick``, on top of generic caps
            (:data:`QUICK_DEFAULTS`, a short explicit latent grid, one repeat).
        full: a partial study config applied with ``--full``: the dissertation's sampling
            rate and grid for a study whose default is reduced (its window lengths replace
            those of the cases it inherits, as the quick section's do; cases it lists
            itself keep their own), with ``full_note`` saying what still differs.
        full_note: what a ``--full`` run still changes from the dissertation (it replaces
            ``reduced`` in the report).
        out: default output folder.
    """

    cases: list[CaseConfig] = field(metadata=_NON_EMPTY)
    repeats: PositiveInt = 1
    reseed: Literal["noise", "all"] = "noise"
    baseline: str | None = None
    table: TableConfig = field(default_factory=TableConfig)
    figures: FiguresConfig = field(default_factory=FiguresConfig)
    quick: dict[str, Any] = field(default_factory=dict)
    full: dict[str, Any] = field(default_factory=dict)
    full_note: str = ""
    out: str | None = None


#: Keys a case may override (everything that defines one run of the procedure).
RUN_KEYS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunConfig))

#: Keys of a case that are not run settings: its table row name and its baseline group.
CASE_ONLY: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(_CaseLabel))

#: How the declared types read in error messages: (one, several).
_PHRASES: dict[Any, tuple[str, str]] = {
    str: ("a string", "strings"),
    NotEmptyStr: ("a non-empty string", "non-empty strings"),
    bool: ("true or false", "booleans"),
    int: ("an integer", "integers"),
    float: ("a number", "numbers"),
    PositiveInt: ("an integer >= 1", "integers >= 1"),
    NonNegativeInt: ("an integer >= 0", "integers >= 0"),
    Finite: ("a finite number", "finite numbers"),
    Positive: ("a finite number > 0", "finite numbers > 0"),
    NonNegative: ("a finite number >= 0", "finite numbers >= 0"),
    Proportion: ("a proportion in [0, 1) (eq. 5.2)", "proportions in [0, 1)"),
    Percentage: ("a percentage in [0, 100)", "percentages in [0, 100)"),
    type(None): ("null", "nulls"),
    Any: ("any value", "values"),
}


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


def window_lengths(
    spec: list[float] | Mapping[str, Any], where: str = "grid.window_lengths"
) -> list[float]:
    """Window lengths in seconds from a validated list or ``{start, stop, num}`` (linspace).

    Raises:
        ValueError: for more than :data:`MAX_WINDOW_LENGTHS` values, naming ``where``.

    Example:
        >>> window_lengths({"start": 1.0, "stop": 2.0, "num": 3})
        [1.0, 1.5, 2.0]
    """
    num = len(spec) if not isinstance(spec, Mapping) else int(spec["num"])
    if num > MAX_WINDOW_LENGTHS:
        raise ValueError(
            f"{where} asks for {num} window lengths; at most {MAX_WINDOW_LENGTHS} are allowed "
            "(each is a column of the grid search). Use a coarser grid."
        )
    if not isinstance(spec, Mapping):
        return [float(v) for v in spec]
    start, stop = float(spec["start"]), float(spec["stop"])
    if num == 1:
        return [start]
    return [start + (stop - start) * i / (num - 1) for i in range(num)]


@functools.cache
def _parser(tp: Any) -> ArgumentParser:
    parser = ArgumentParser(exit_on_error=False)
    parser.add_argument("--value", type=tp)
    return parser


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _accepts(tp: Any, value: Any) -> bool:
    try:
        _parser(tp).parse_object({"value": copy.deepcopy(value)})
    except ArgumentError:
        return False
    return True


def _plain(value: Any) -> Any:
    """A parsed value as plain dicts, lists and builtin scalars (no restricted types)."""
    if isinstance(value, Namespace):
        value = value.as_dict()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, bool) or value is None:
        return value
    for base in (int, float, str):
        if isinstance(value, base):
            return base(value)
    return value


def _arms(tp: Any) -> tuple[Any, ...]:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return typing.get_args(tp)
    return (tp,)


def _dataclass_for(tp: Any, value: Any) -> Any:
    """The dataclass that a mapping ``value`` of declared type ``tp`` is read as, if any."""
    found = [a for a in _arms(tp) if dataclasses.is_dataclass(a)]
    return found[0] if isinstance(value, Mapping) and len(found) == 1 else None


def _entries(tp: Any, value: Any) -> list[tuple[str, Any, Any]]:
    """``(suffix, declared type, entry)`` of a list's or an open mapping's entries."""
    kind = list if isinstance(value, list) else dict if isinstance(value, Mapping) else None
    found = [a for a in _arms(tp) if kind is not None and typing.get_origin(a) is kind]
    if len(found) != 1:
        return []
    if kind is list:
        return [(f"[{i}]", typing.get_args(found[0])[0], v) for i, v in enumerate(value)]
    return [(f".{k}", typing.get_args(found[0])[1], v) for k, v in value.items()]


def _describe(tp: Any, plural: bool = False) -> str:
    """How a declared type reads in an error message, e.g. ``a list of integers >= 1``."""
    if tp in _PHRASES:
        return _PHRASES[tp][plural]
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is Literal:
        names = ["null" if a is None else str(a) for a in args]
        if len(args) == 1 and not plural:
            return repr(args[0])
        return ("values among " if plural else "one of ") + ", ".join(names)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a, plural) for a in args)
    if origin is list:
        return f"{'lists' if plural else 'a list'} of {_describe(args[0], plural=True)}"
    if origin is dict:
        values = "" if args[1] is Any else f" of names to {_describe(args[1], plural=True)}"
        return f"{'mappings' if plural else 'a mapping'}{values}"
    if dataclasses.is_dataclass(tp):
        keys = ", ".join(f.name for f in dataclasses.fields(tp))
        return f"{'mappings' if plural else 'a mapping'} with keys {keys}"
    return getattr(tp, "__name__", str(tp))


def _sentence(text: str) -> str:
    return text[0].upper() + text[1:] if text.startswith("the ") else text


def _explain(tp: Any, value: Any, prefix: str, path: str, root: str) -> str | None:
    """Why ``value`` is not a ``tp``, narrowed to the innermost offending key or entry.

    Returns ``None`` when ``value`` is a ``tp``. Locations read ``prefix + path`` (``root``
    when ``path`` is empty), e.g. ``case 'a': grid.strides[0]``.
    """
    if _accepts(tp, value):
        return None
    where = f"{prefix}{path}" if path else root
    cls = _dataclass_for(tp, value)
    if cls is not None:
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in value if k not in names]
        if unknown:
            return (
                f"Unknown key(s) {', '.join(map(repr, unknown))} in {where}; valid keys: "
                f"{', '.join(names)}."
            )
        missing = [
            f.name
            for f in dataclasses.fields(cls)
            if f.name not in value
            and f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
        ]
        if missing:
            return _sentence(f"{where} is missing required key(s): {', '.join(missing)}.")
        for key, item in value.items():
            child = f"{path}.{key}" if path else key
            reason = _explain(_hints(cls)[key], item, prefix, child, root)
            if reason is not None:
                return reason
    for suffix, declared, item in _entries(tp, value):
        reason = _explain(declared, item, prefix, f"{path}{suffix}", root)
        if reason is not None:
            return reason
    return _sentence(f"{where} must be {_describe(tp)}, got {value!r}.")


def _parse(
    tp: Any, value: Any, prefix: str = "", path: str = "", root: str = "", *, defaults: bool = True
) -> Any:
    """``value`` read as a ``tp`` by jsonargparse, as plain Python values.

    Args:
        tp: the declared type.
        value: what the config gives.
        prefix: error locations start with it, e.g. ``case 'a': ``.
        path: the location of ``value``, e.g. ``cases[0]``.
        root: the location of ``value`` when ``path`` is empty.
        defaults: fill in the defaults (``False`` only checks, and is much faster).

    Raises:
        ValueError: naming the offending key (unknown keys: with the valid ones), the
            expected type and the value that was given.
    """
    try:
        # jsonargparse converts list entries in place: give it a copy.
        parsed = _parser(tp).parse_object({"value": copy.deepcopy(value)}, defaults=defaults)
    except ArgumentError as err:
        reason = _explain(tp, value, prefix, path, root)
        raise ValueError(reason or f"{prefix}{path or root}: {err}") from None
    return _plain(parsed.value)


def _check_declared(tp: Any, value: Any, prefix: str, path: str = "") -> None:
    """What jsonargparse lets through: a null section, an empty list declared non-empty.

    A section is a field whose type is a dataclass; a non-empty list is a field declared
    with ``metadata={"non_empty": True}``.
    """
    cls = _dataclass_for(tp, value)
    if cls is None:
        return
    for f in dataclasses.fields(cls):
        if f.name not in value:
            continue
        child, item, hint = (
            f"{path}.{f.name}" if path else f.name,
            value[f.name],
            _hints(cls)[f.name],
        )
        if item is None and dataclasses.is_dataclass(hint):
            raise ValueError(f"{prefix}{child} must be {_describe(hint)}, got None.")
        if f.metadata.get("non_empty") and isinstance(item, list) and not item:
            raise ValueError(f"{prefix}{child} must be a non-empty list, got [].")
        _check_declared(hint, item, prefix, child)


def _resolve_signals(signals: Any) -> Any:
    """Each set merged over its default, unless it changes the default's ``kind``."""
    if not isinstance(signals, Mapping):
        return signals
    defaults = SignalsConfig()
    out = dict(signals)
    for name in SETS:
        spec, default = signals.get(name, {}), getattr(defaults, name)
        if isinstance(spec, Mapping):
            # A set's kind change resets its defaults: APRBS keywords mean nothing to a road.
            same = spec.get("kind", default["kind"]) == default["kind"]
            out[name] = deep_merge(default if same else {}, spec)
    return out


def drive_call(spec: Mapping[str, Any], where: str) -> tuple[Any, float, dict[str, Any]]:
    """The generator, duration and keywords of a drive ``{kind, duration, <keywords>}``.

    Raises:
        ValueError: for an unknown kind (listing the valid ones) or a keyword that is not
            the generator's (listing its keywords), naming ``where``.
    """
    spec = dict(spec)
    kind = spec.pop("kind")
    if kind not in GENERATORS:
        raise ValueError(
            f"{where}: unknown signal kind {kind!r}; valid kinds: {', '.join(GENERATORS)}."
        )
    fn = GENERATORS[kind]
    valid = [p for p in inspect.signature(fn).parameters if p not in RESERVED_SIGNAL_KEYS]
    duration = spec.pop("duration")
    check_keys(spec, valid, where)
    if isinstance(spec.get("band"), list):
        spec["band"] = tuple(spec["band"])
    return fn, float(duration), spec


def dead_time(run: Mapping[str, Any]) -> float:
    """The rest [s] padded around a run's drives (section 4.1.4): ``signals.dead_time``, or
    for ``auto`` the grid's longest window plus two model samples, so that the first, middle
    and last merges cover every scored sample."""
    dead = run["signals"]["dead_time"]
    if dead != "auto":
        return float(dead)
    fs_model = float(run["fs_model"] or run["rig"]["fs"])
    return max(window_lengths(run["grid"]["window_lengths"])) + 2.0 / fs_model


def _check_signals(run: Mapping[str, Any], where: str) -> None:
    """Every drive: kind and duration given, keywords the generator's, a bounded size."""
    fs = float(run["rig"]["fs"])
    window_lengths(run["grid"]["window_lengths"], f"{where}: grid.window_lengths")
    dead = dead_time(run)
    for name in SETS:
        spec = run["signals"][name]
        missing = [k for k in ("kind", "duration") if k not in spec]
        if missing:
            raise ValueError(
                f"{where}: signals.{name} needs a kind and a duration; missing "
                f"{', '.join(missing)}."
            )
        reason = _explain(Positive, spec["duration"], f"{where}: ", f"signals.{name}.duration", "")
        if reason is not None:
            raise ValueError(reason)
        fn, duration, kwargs = drive_call(spec, f"{where}: signals.{name}")
        batch = kwargs.get("batch", 1)
        batch = batch if isinstance(batch, int) and not isinstance(batch, bool) else 1
        samples = (duration + 2 * dead) * fs * max(batch, 1)
        if samples > MAX_RECORD_SAMPLES:
            raise ValueError(
                f"{where}: signals.{name} would record {samples:.3g} samples ({batch} x "
                f"(duration {duration:g} s plus 2 x {dead:.3g} s dead time) at rig.fs = {fs:g} "
                f"Hz); at most {MAX_RECORD_SAMPLES} are allowed. Shorten the drive, lower "
                "batch or rig.fs."
            )
        try:
            # Cheap next to the rig: wrong keyword values are refused before any simulation.
            # Its warnings (e.g. a band above Nyquist) come when the case runs.
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fn(duration, fs, **kwargs)
        except (TypeError, ValueError, RuntimeError) as err:
            raise ValueError(f"{where}: signals.{name}: {err}") from None


def _check_grid(run: Mapping[str, Any], where: str) -> None:
    """Merge names and regressors of the grid, and the rig parameters' names."""
    check_keys(
        run["rig"]["params"],
        [f.name for f in dataclasses.fields(QuarterCarParams)],
        f"{where}: rig.params",
    )
    grid = run["grid"]
    for i, merge in enumerate(grid["merges"]):
        if merge not in MERGE_METHODS:
            raise ValueError(
                f"{where}: grid.merges[{i}] must be one of {', '.join(MERGE_METHODS)}, got "
                f"{merge!r}."
            )
    for i, regressor in enumerate(grid["regressors"]):
        try:
            resolve_regressor(regressor)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{where}: grid.regressors[{i}]: {err}") from None


def _check_run(run: Mapping[str, Any], where: str) -> None:
    """The rules of one resolved run that its types cannot express."""
    rig = run["rig"]
    if rig["kind"] == "linear" and any(rig[m] is None for m in "ABCD"):
        raise ValueError(f"{where}: rig.kind 'linear' needs the matrices A, B, C and D.")
    if rig["kind"] == "linear" and rig["mismatch"]:
        raise ValueError(f"{where}: rig.mismatch needs rig.kind 'quarter_car' (eqs. 7.1-7.5).")
    if rig["kind"] == "linear" and rig["method"] != "auto":
        raise ValueError(f"{where}: rig.method needs rig.kind 'quarter_car'.")
    if rig["method"] == "exact" and not rig["linear"]:
        raise ValueError(f"{where}: rig.method 'exact' needs a linear car (rig.linear: true).")
    if rig["method"] != "rk45" and (rig["rtol"], rig["atol"], rig["max_step"]) != (
        1e-3,
        1e-6,
        None,
    ):
        raise ValueError(f"{where}: rig.rtol, rig.atol and rig.max_step need rig.method 'rk45'.")
    if run["fs_model"] is not None and run["fs_model"] != rig["fs"]:
        # Refused here rather than when the case's signals are resampled, after simulation.
        try:
            rational_ratio(float(rig["fs"]), float(run["fs_model"]))
        except ValueError as err:
            raise ValueError(f"{where}: fs_model {run['fs_model']!r}: {err}") from None
    _check_grid(run, where)
    _check_signals(run, where)
    if run.get("limits") is not None:
        try:
            DriveLimits(**run["limits"])
        except ValueError as err:
            raise ValueError(f"{where}: limits: {err}") from None


def resolve_run(study: Mapping[str, Any], case: Mapping[str, Any]) -> dict[str, Any]:
    """The complete settings of one case, read as a :class:`RunConfig`.

    Args:
        study: the study's run sections (partial overrides of the defaults).
        case: the case, whose run sections deep-merge over the study's.

    Returns:
        Every :class:`RunConfig` key with its defaults filled in, as plain dicts.

    Raises:
        ValueError: for an invalid run, the message starting with the case's name.
    """
    where = f"case {case['name']!r}"
    run = {k: copy.deepcopy(study[k]) for k in RUN_KEYS if k in study}
    run = deep_merge(run, {k: v for k, v in case.items() if k in RUN_KEYS})
    run["signals"] = _resolve_signals(run.get("signals", {}))
    resolved = _parse(RunConfig, run, f"{where}: ", "", where)
    _check_declared(RunConfig, resolved, f"{where}: ")
    _check_run(resolved, where)
    return resolved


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


def _lengths_win(config: dict[str, Any], section: Mapping[str, Any]) -> dict[str, Any]:
    """The section's window lengths (if it gives them) replace the cases' own, for cases
    inherited from the study; cases the section lists itself keep theirs."""
    if "cases" in section:
        return config
    lengths = (section.get("grid") or {}).get("window_lengths")
    for case in config["cases"]:
        if lengths is not None and isinstance(case.get("grid"), Mapping):
            if "window_lengths" in case["grid"]:
                case["grid"] = {**case["grid"], "window_lengths": lengths}
    return config


def _apply_quick(config: dict[str, Any], quick: Mapping[str, Any]) -> dict[str, Any]:
    """Shrink grids for smoke runs: generic caps on a config its ``quick`` section merged into.

    Args:
        config: the study with ``quick`` already deep-merged over it.
        quick: the ``quick`` section (its window lengths replace the cases' own).
    """
    caps = QUICK_DEFAULTS
    quick_lengths = (quick.get("grid") or {}).get("window_lengths")

    def shrink(grid: Mapping[str, Any], where: str) -> dict[str, Any]:
        out = dict(grid)
        if "window_lengths" in out:
            lengths = window_lengths(out["window_lengths"], f"{where}.window_lengths")
            keep = caps["max_window_lengths"]
            out["window_lengths"] = lengths[:keep] if len(lengths) > keep else lengths
        for key in ("strides", "overlaps"):
            if isinstance(out.get(key), list):
                out[key] = out[key][-caps["max_strides"] :]
        for key in ("latent_grid", "alpha_grid"):
            if isinstance(out.get(key), list):
                out[key] = out[key][: caps["max_latent"]]
        return out

    config["grid"] = shrink(config["grid"], "grid")
    if config["grid"].get("latent_grid", "eq5.1") == "eq5.1":
        config["grid"]["latent_grid"] = [1, 2, 4, 8, 16, 32][: caps["max_latent"]]
    for i, case in enumerate(config["cases"]):
        if isinstance(case.get("grid"), Mapping):
            if quick_lengths is not None and "window_lengths" in case["grid"]:
                # The quick section's window lengths win over the cases' own.
                case["grid"] = {**case["grid"], "window_lengths": quick_lengths}
            case["grid"] = shrink(case["grid"], f"cases[{i}].grid")
    config["repeats"] = 1
    return config


def _parse_study(
    config: Any, prefix: str = "", root: str = "the study config", *, cases: bool = True
) -> dict[str, Any]:
    """The top level read as a :class:`StudyConfig`, and every case as a :class:`CaseConfig`.

    Run sections stay as written: they are overrides, resolved per case by
    :func:`resolve_run`. Cases keep their keys, with ``name``, ``group`` and ``baseline``
    as read; ``cases=False`` keeps them as they are, unread.
    """
    if not isinstance(config, Mapping):
        raise ValueError(f"The study config must be a mapping, got {type(config).__name__}.")
    given = config.get("cases")
    # Cases are read one by one below, so that their errors name them.
    top = {**config, "cases": []} if isinstance(given, list) else config
    study = _parse(StudyConfig, top, prefix, "", root)
    study["cases"] = copy.deepcopy(given)
    _check_declared(StudyConfig, study, prefix)
    for key in RUN_KEYS:
        # Absent sections override nothing; other absent keys take their defaults.
        section = dataclasses.is_dataclass(_hints(RunConfig)[key])
        study[key] = copy.deepcopy(config.get(key, {} if section else study[key]))
    for i, case in enumerate(study["cases"] if cases else ()):
        label = _parse(CaseConfig, case, prefix, f"cases[{i}]", defaults=False)
        _check_declared(CaseConfig, label, prefix, f"cases[{i}]")
        case.update({k: label[k] for k in CASE_ONLY if k in case})
    return study


def _check_slugs(names: list[str]) -> None:
    """Case names that give the same file name (``grid_<slug>.csv``) would overwrite each other."""
    by_slug: dict[str, list[str]] = {}
    for name in names:
        by_slug.setdefault(slug(name), []).append(name)
    clashes = [group for group in by_slug.values() if len(group) > 1]
    if clashes:
        listed = "; ".join(" and ".join(map(repr, g)) + f" -> {slug(g[0])!r}" for g in clashes)
        raise ValueError(
            f"Case names must give distinct file names; {listed}. Rename one of each (file "
            "names keep letters and digits, lower-cased, and join the rest with '_')."
        )


def validate(config: Any, *, quick: bool = False, full: bool = False) -> dict[str, Any]:
    """Check a parsed config, fill in defaults and resolve every case.

    Args:
        config: the study config as parsed from YAML (see :class:`StudyConfig`).
        quick: apply the config's ``quick`` section and shrink the grids for a smoke run.
        full: apply the config's ``full`` section: the dissertation's rate and grid.

    Returns:
        The config with defaults (run sections as written), plus ``runs``: the resolved
        settings of each case (see :func:`resolve_run`), and ``baselines``: each case's
        baseline case or ``None`` (see :func:`resolve_baselines`).

    Raises:
        ValueError: for unknown keys (the message lists the valid ones), wrong types (it
            says the expected one), missing required keys, bad choices (it lists them),
            duplicate case names or an unknown baseline.
    """
    if quick and full:
        raise ValueError("quick and full exclude each other: choose one.")
    study = _parse_study(config)
    # The quick and full sections are partial study configs, read whether or not applied.
    sections = {}
    for name in ("quick", "full"):
        section = study[name]
        sections[name] = (
            section,
            _parse_study(
                deep_merge(study, section),
                f"{name}: ",
                f"the {name} section",
                cases="cases" in section,
            ),
        )
    if quick:
        study = _apply_quick(sections["quick"][1], sections["quick"][0])
    if full:
        if not study["full"]:
            raise ValueError(
                f"{study['name']} has no full section: its default already is the "
                "dissertation's scale, or the study has no full version."
            )
        study = _lengths_win(sections["full"][1], sections["full"][0])
        study["reduced"] = study["full_note"]
        study["_full"] = True
    check_folder_name(study["name"], "name")
    names = [case["name"] for case in study["cases"]]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"Case names must be unique; repeated: {', '.join(dupes)}.")
    _check_slugs(names)
    if study["baseline"] is not None and study["baseline"] not in names:
        raise ValueError(
            f"baseline {study['baseline']!r} is not a case; cases: {', '.join(names)}."
        )
    study["runs"] = {case["name"]: resolve_run(study, case) for case in study["cases"]}
    study["baselines"] = resolve_baselines(study)
    return study


class ConfigLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses duplicate keys and oversized alias expansions.

    An alias shares its anchor's node, so a few lines can describe a document of billions of
    nodes ("billion laughs"); anything that copies it (validation does) would exhaust memory.
    The composed document is measured with its aliases expanded, in time proportional to the
    distinct nodes, and refused above :data:`MAX_YAML_NODES`.
    """

    def get_single_node(self) -> Any:
        node = super().get_single_node()
        if node is not None:
            size = _expanded_size(node, {}, set())
            if size > MAX_YAML_NODES:
                raise yaml.YAMLError(
                    f"the document expands to {size:.3g} nodes through its aliases (&anchor / "
                    f"*alias); at most {MAX_YAML_NODES} are allowed. Write the values out "
                    "instead of nesting aliases."
                )
        return node

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(
                key_node, yaml.ScalarNode
            ):
                continue
            key = self.construct_object(key_node)
            if key in seen:
                raise yaml.YAMLError(
                    f"duplicate key {key!r} at line {key_node.start_mark.line + 1} (first at "
                    f"line {seen[key].start_mark.line + 1}); give each key once."
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


def _expanded_size(node: Any, sizes: dict[int, int], stack: set[int]) -> int:
    """Nodes under ``node`` with aliases expanded (memoised on the shared nodes)."""
    if id(node) in sizes:
        return sizes[id(node)]
    if id(node) in stack:
        raise yaml.YAMLError("an alias refers to a node that contains it (a recursive alias).")
    stack.add(id(node))
    size = 1
    if isinstance(node, yaml.SequenceNode):
        size += sum(_expanded_size(child, sizes, stack) for child in node.value)
    elif isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            size += _expanded_size(key, sizes, stack) + _expanded_size(value, sizes, stack)
    stack.discard(id(node))
    sizes[id(node)] = size
    return size


def load_config(path: str | Path, *, quick: bool = False, full: bool = False) -> dict[str, Any]:
    """Read a study config with a safe YAML loader and validate it (see :func:`validate`).

    The loader (:class:`ConfigLoader`) is ``yaml.SafeLoader`` that also refuses duplicate
    keys and alias expansions beyond :data:`MAX_YAML_NODES` nodes.

    Args:
        path: the YAML file.
        quick: apply the config's ``quick`` section and shrink the grids for a smoke run.
        full: apply the config's ``full`` section (the dissertation's rate and grid).

    Raises:
        FileNotFoundError: when ``path`` does not exist.
        ValueError: for YAML syntax errors, duplicate keys, alias bombs or an invalid config.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Study config {str(path)!r} not found.")
    try:
        config = yaml.load(path.read_text(), Loader=ConfigLoader)  # noqa: S506 (a SafeLoader)
    except yaml.YAMLError as err:
        raise ValueError(f"{path}: not valid YAML: {err}") from err
    if config is None:
        raise ValueError(f"{path} is empty; a study needs at least a name and cases.")
    config = validate(config, quick=quick, full=full)
    config["source"] = str(path)
    return config
