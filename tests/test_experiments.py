"""Study runner, config validation, writers and numerical integration (fast, tiny configs)."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from torchrr.experiments import load_config, main, run_study, validate
from torchrr.experiments.outputs import fmt, write_text
from torchrr.experiments.runner import _strides_for, refit_model, run_case
from torchrr.selection import grid_search
from torchrr.signals.integrate import cumulative_rectangle, cumulative_trapezoid, integrate

TINY = """
name: tiny
title: Tiny study
reduced: everything
rig: {fs: 40.0, linear: true}
sensors: [sprung_acc, spring_defl]
signals:
  dead_time: 0.5
  train: {duration: 5.0}
  val: {duration: 3.0}
  test: {duration: 2.5, band: [0.01, 2.0]}
grid:
  window_lengths: [0.2, 0.4]
  latent_grid: [1, 2, 4]
cases:
  - {name: No Overlap, grid: {merges: [none]}}
  - {name: ADA, grid: {merges: [ada]}}
  - name: Velocity ADA, noisy
    sensors: [sprung_acc, unsprung_acc]
    transform: {integrate: 1, detrend: mean}
    noise: {percent: 2.0}
    cost: [sprung_vel, unsprung_vel]
    grid: {merges: [middle], overlaps: [0.5, 0.9]}
"""


def write_config(tmp_path: Path, text: str = TINY) -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(text)
    return path


def test_tiny_study_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main([str(write_config(tmp_path)), "--out", str(out), "--quiet"]) == 0
    names = {p.name for p in out.iterdir()}
    expected = {
        "results.md",
        "results.csv",
        "results.json",
        "hyperparameters.json",
        "grid_no_overlap.csv",
        "grid_ada.csv",
        "grid_velocity_ada_noisy.csv",
        "mffe_map.png",
        "latent_curves.png",
    }
    assert expected <= names
    assert any(n.startswith("test_reconstruction") and n.endswith(".png") for n in names)
    assert not [n for n in names if n.startswith(".")], "temporary files left behind"

    doc = json.loads((out / "results.json").read_text())
    assert list(doc["cases"]) == ["No Overlap", "ADA", "Velocity ADA, noisy"]
    vel = doc["cases"]["Velocity ADA, noisy"]
    assert vel["sensors"] == ["sprung_vel", "unsprung_vel"]
    assert vel["noise_floor"]["test"]["sprung_vel"] > 0
    for case in doc["cases"].values():
        for set_name in ("train", "val", "test"):
            assert all(math.isfinite(v) for v in case["mffe"][set_name].values())
    # The ADA winner's stride is 1; the middle case's stride came from an overlap.
    assert doc["cases"]["ADA"]["best"][0]["stride"] == 1
    assert doc["cases"]["No Overlap"]["best"][0]["merge"] == "none"

    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    # 3 cases x 3 sets x (1 drive + 2 sensors)
    assert len(rows) == 27
    assert {r["set"] for r in rows} == {"train", "val", "test"}
    hyper = json.loads((out / "hyperparameters.json").read_text())
    assert set(hyper["cases"]) == set(doc["cases"])
    assert hyper["cases"]["ADA"]["timings"][0]["case_total"] > 0
    md = (out / "results.md").read_text()
    assert "| ADA |" in md and "test spring_defl" in md and "test sprung_vel" in md
    # The hyper-parameter table lists the search's validation per sensor, which is that of
    # the chosen grid row; the MFFE table's val is the final model's.
    best = doc["cases"]["ADA"]["best"][0]
    searched = " / ".join(fmt(v) for v in best["val_mffe"].values())
    with open(out / "grid_ada.csv", newline="") as f:
        grid = list(csv.DictReader(f))
    assert {int(r["window_size"]) for r in grid} == {8, 16}
    chosen = [
        r
        for r in grid
        if int(r["window_size"]) == best["window_size"] and float(r["value"]) == best["value"]
    ]
    assert [fmt(float(chosen[0][f"val_{s}"])) for s in best["val_mffe"]] == searched.split(" / ")
    hyper_section = md.split("## Chosen hyper-parameters")[1].split("## ")[0]
    hyper_rows = [line for line in hyper_section.splitlines() if line.startswith("| ADA | ")]
    assert len(hyper_rows) == 1 and f"| {searched} |" in hyper_rows[0]


def test_run_study_subset_and_quick(tmp_path: Path) -> None:
    config = load_config(write_config(tmp_path), quick=True)
    assert config["runs"]["ADA"]["grid"]["latent_grid"] == [1, 2, 4]
    doc = run_study(config, out=tmp_path / "q", cases=["ADA"])
    assert list(doc["cases"]) == ["ADA"]
    with pytest.raises(ValueError, match="Unknown case"):
        run_study(config, out=tmp_path / "q", cases=["nope"])


def test_shipped_configs_validate() -> None:
    root = Path(__file__).resolve().parents[1] / "configs"
    studies = [
        "nonoverlap_sbtr",
        "merge_methods",
        "max_overlap",
        "ada_stride",
        "integration",
        "nonminimum_phase",
    ]
    for name in studies:
        for quick in (False, True):
            config = load_config(root / f"{name}.yaml", quick=quick)
            assert config["name"] == name
            assert config["reduced"], f"{name} must say what was reduced"
    full = load_config(root / "fir_comparison.yaml", full=True)
    assert {r["rig"]["fs"] for r in full["runs"].values()} == {250.0, 350.0}
    assert full["reduced"] == full["full_note"] and "Table 7.11" in full["reduced"]
    at_scale = load_config(root / "max_overlap_nonlinear.yaml")
    assert at_scale["runs"]["nonlinear stride 1"]["rig"]["fs"] == 1000.0


# The dissertation's rate for every config with a full section (Tables 5.3, 5.10, 5.14, 7.1,
# 7.2, 7.7, 7.11, 7.14).
FULL_RATES = {
    "nonoverlap_sbtr": {1000.0},
    "merge_methods": {1000.0},
    "max_overlap": {1000.0},
    "integration": {1000.0},
    "nonminimum_phase": {1000.0},
    "sampling_frequency": {1000.0},
    "window_length": {350.0, 400.0},
    "ada_stride": {1000.0},
    "ada_stride_nonlinear": {1000.0},
    "max_overlap_nonlinear": {1000.0},
    "regressors_nonlinearity": {1000.0},
    "noise": {250.0, 350.0},
    "mismatch": {250.0, 350.0},
    "fir_comparison": {250.0, 350.0},
    "illustrative_case": {350.0},
}


def test_full_sections_give_the_dissertation_rates_and_fixes() -> None:
    root = Path(__file__).resolve().parents[1] / "configs"
    with_full = {p.stem for p in root.glob("*.yaml") if "\nfull:" in p.read_text()}
    assert with_full == set(FULL_RATES)
    for name, rates in FULL_RATES.items():
        full = load_config(root / f"{name}.yaml", full=True)
        runs = full["runs"].values()
        assert {r["rig"]["fs"] for r in runs} == rates, name
        default = load_config(root / f"{name}.yaml")["runs"]
        if name == "sampling_frequency":  # the reduced model rates are not Table 6.1's
            assert {n.rsplit(" fs=", 1)[0] for n in default} <= {
                n.rsplit(" fs=", 1)[0] for n in full["runs"]
            }
        else:  # a full section that lists its cases keeps every case of the default
            assert set(default) <= set(full["runs"]), name
        assert full["reduced"] == full["full_note"]
        for r in runs:
            if name == "integration":  # the drift treatment needs records at rest (config)
                assert r["signals"]["padded"] == ["train", "val", "test"], name
                continue
            # the chapter-5 drive and record fixes
            assert r["signals"]["padded"] == ["val", "test"], name
            assert r["signals"]["train"]["antialias"] and r["signals"]["val"]["antialias"], name
            if rates == {250.0, 350.0}:  # chapter 7: 250 Hz linear, 350 Hz nonlinear car
                assert r["rig"]["fs"] == (250.0 if r["rig"]["linear"] else 350.0), name
            if name == "window_length":  # section 6.2: 350 Hz linear, 400 Hz nonlinear
                assert r["rig"]["fs"] == (350.0 if r["rig"]["linear"] else 400.0), name
    sbtr = load_config(root / "max_overlap_nonlinear.yaml", full=True)["runs"]
    grid = sbtr["nonlinear stride 1"]["grid"]
    assert grid["decomposition"] == "structured" and grid["regressors"][0]["class_path"] == "sbtr"
    assert grid["window_lengths"] == {"start": 0.1, "stop": 6.0, "num": 25}
    table_6_1 = load_config(root / "sampling_frequency.yaml", full=True)["runs"].values()
    # Table 6.1's 15 rates in [50, 1000] Hz, rounded to whole Hz for exact resampling
    # ratios, and 25 and 37.5 Hz for the linear car, whose f_1% lie at 27-52 Hz
    table_6_1_rates = [float(round(50.0 + 950.0 * i / 14)) for i in range(15)]
    for linear, below in ((True, [25.0, 37.5]), (False, [])):
        rates = sorted(r["fs_model"] for r in table_6_1 if r["rig"]["linear"] is linear)
        assert rates == sorted(5 * (below + table_6_1_rates))
    assert len(table_6_1) == 160
    merges = load_config(root / "merge_methods.yaml", full=True)["runs"]["Middle"]["grid"]
    assert merges["overlaps"] == pytest.approx([0.99 * i / 19 for i in range(20)], abs=1e-6)
    table_7_1 = load_config(root / "regressors_nonlinearity.yaml", full=True)["runs"]
    stiffness = {r["rig"]["params"]["cubic_stiffness"] for r in table_7_1.values()}
    assert stiffness == {1.28 * 10.0**n for n in range(4, 9)} and len(table_7_1) == 20


def test_full_stride_1_cases_are_the_max_overlap_studies() -> None:
    # docs/results.md reports the stride studies' 1 ms rows from these two runs
    root = Path(__file__).resolve().parents[1] / "configs"
    pairs = [
        ("ada_stride", "linear s=1", "max_overlap", "ADA"),
        ("ada_stride_nonlinear", "nonlinear s=1 ms", "max_overlap_nonlinear", "nonlinear stride 1"),
    ]
    for stride_study, stride_case, overlap_study, overlap_case in pairs:
        stride = load_config(root / f"{stride_study}.yaml", full=True)["runs"][stride_case]
        overlap = load_config(root / f"{overlap_study}.yaml", full=True)["runs"][overlap_case]
        assert stride == overlap, stride_study
        assert stride["grid"]["strides"] == [1] and stride["rig"]["fs"] == 1000.0


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        ({"colour": 1}, r"Unknown key\(s\) 'colour' in the study config; valid keys: name"),
        ({"rig": {"stiffness": 1}}, r"Unknown key\(s\) 'stiffness' in rig; valid keys: kind"),
        ({"grid": {"windows": [1]}}, r"'windows' in grid; valid keys: window_lengths"),
        ({"rig": {"kind": "magic"}}, r"rig.kind must be one of quarter_car, linear, got 'magic'"),
        ({"grid": {"overlaps": [1.2]}}, r"overlaps\[0\] must be a proportion in \[0, 1\)"),
        ({"grid": {"window_lengths": []}}, r"window_lengths must be a non-empty list"),
        ({"grid": {"latent_grid": "all"}}, r"latent_grid must be 'eq5.1' or a list"),
        ({"noise": {"sets": ["test", "field"]}}, r"noise.sets\[1\] must be one of train, val"),
        ({"noise": {"deviation": "peak"}}, r"noise.deviation must be one of record, scored"),
        ({"sources": {"test": "moon"}}, r"sources.test must be one of lab, field"),
        ({"baseline": "b"}, r"baseline 'b' is not a case"),
        ({"repeats": 0}, r"repeats must be an integer >= 1"),
        ({"reseed": "signals"}, r"reseed must be one of noise, all"),
        ({"refit": "val"}, r"refit must be one of train\+val, train, got 'val'"),
        (
            {"grid": {"decomposition": "qr"}},
            r"decomposition must be one of svd, gram, structured or null",
        ),
    ],
)
def test_bad_config_errors(patch: dict, match: str) -> None:
    config = {"name": "bad", "cases": [{"name": "a"}], **patch}
    with pytest.raises(ValueError, match=match):
        validate(config)


def test_bad_cases_and_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="missing required key"):
        validate({"name": "x"})
    with pytest.raises(ValueError, match="repeated: a"):
        validate({"name": "x", "cases": [{"name": "a"}, {"name": "a"}]})
    with pytest.raises(ValueError, match=r"Unknown key\(s\) 'merge' in cases\[0\]"):
        validate({"name": "x", "cases": [{"name": "a", "merge": "ada"}]})
    with pytest.raises(FileNotFoundError, match="not found"):
        load_config(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_config(write_config(tmp_path, "name: [unclosed"))
    with pytest.raises(ValueError, match="is empty"):
        load_config(write_config(tmp_path, ""))
    # Unknown generator keywords and rig parameters are refused when the config loads.
    text = TINY.replace("train: {duration: 5.0}", "train: {duration: 5.0, holdd: 0.2}")
    with pytest.raises(ValueError, match=r"'holdd' in case 'No Overlap': signals.train; valid"):
        load_config(write_config(tmp_path, text))
    text = TINY.replace("linear: true}", "linear: true, params: {mass: 3}}")
    with pytest.raises(ValueError, match=r"'mass' in case 'No Overlap': rig.params; valid keys"):
        load_config(write_config(tmp_path, text))
    # A bad config on the command line is exit status 2 with the message, not a traceback.
    assert main([str(write_config(tmp_path, "name: x\ncases: []\n")), "--quiet"]) == 2


def test_overlap_strides() -> None:
    grid = {"overlaps": [0.0, 0.5, 0.99], "strides": [1]}
    # eqs. 5.2-5.3: s_tau = s_w - floor(gamma s_w)
    assert _strides_for(100, grid) == [100, 50, 1]
    assert _strides_for(10, grid) == [10, 5, 1]
    assert _strides_for(10, {"overlaps": None, "strides": [1, 4]}) == [1, 4]


def test_write_text_is_atomic(tmp_path: Path) -> None:
    path = write_text(tmp_path / "a" / "x.md", "one")
    write_text(path, "two")
    assert path.read_text() == "two"
    assert [p.name for p in path.parent.iterdir()] == ["x.md"]


def test_fmt() -> None:
    assert fmt(12.345) == "12.35"
    assert fmt(0.0004) == "4.0e-04"
    assert fmt(0.0) == "0.00"
    assert fmt(math.inf) == "inf"


def test_cumulative_trapezoid_matches_scipy() -> None:
    scipy_integrate = pytest.importorskip("scipy.integrate")
    x = torch.randn(2, 3, 50, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    fs = 20.0
    ref = scipy_integrate.cumulative_trapezoid(x.numpy(), dx=1 / fs, axis=-1, initial=0)
    torch.testing.assert_close(cumulative_trapezoid(x, fs), torch.from_numpy(ref))
    torch.testing.assert_close(
        cumulative_trapezoid(x, fs, initial=1.5), torch.from_numpy(ref) + 1.5
    )


def test_integrate_recovers_sine_and_treats_drift() -> None:
    fs, m = 200.0, 400
    t = torch.arange(m, dtype=torch.float64) / fs
    w = 2 * math.pi
    acc = (-(w**2) * torch.sin(w * t))[None, None]
    # Exact: v = w cos(w t) - w, x = sin(w t) - w t (starting at rest at 0).
    v = integrate(acc, fs)
    torch.testing.assert_close(v[0, 0], w * torch.cos(w * t) - w, atol=2e-3, rtol=0)
    x = integrate(acc, fs, order=2)
    torch.testing.assert_close(x[0, 0], torch.sin(w * t) - w * t, atol=5e-3, rtol=0)
    # A constant offset integrates to a ramp; "mean" and "linear" remove it.
    offset = acc + 0.3
    ramp = integrate(offset, fs) - integrate(acc, fs)
    assert float(ramp[..., -1]) == pytest.approx(0.3 * (m - 1) / fs, rel=1e-9)
    assert abs(float(integrate(offset, fs, detrend="mean")[..., -1])) < 1e-12
    lin = integrate(offset, fs, detrend="linear")
    assert abs(float(lin.mean())) < 1e-9
    assert integrate(acc, fs, order=2, detrend=["mean", "none"]).shape == acc.shape


def test_integrate_errors() -> None:
    x = torch.zeros(1, 1, 10, dtype=torch.float64)
    with pytest.raises(ValueError, match="Unknown detrend method 'drift'; valid methods: none"):
        integrate(x, 10.0, detrend="drift")
    with pytest.raises(ValueError, match="detrend has 1 entries but order=2"):
        integrate(x, 10.0, order=2, detrend=["mean"])
    with pytest.raises(ValueError, match="must be 3-D"):
        integrate(torch.zeros(10, dtype=torch.float64), 10.0)
    with pytest.raises(ValueError, match=">= 1"):
        integrate(x, 10.0, order=0)
    with pytest.raises(ValueError, match="Unknown integration rule 'simpson'; valid rules: trap"):
        integrate(x, 10.0, rule="simpson")


def test_rectangle_rule_against_numpy_and_its_two_sample_inverse() -> None:
    fs = 20.0
    x = torch.randn(2, 3, 50, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    y = cumulative_rectangle(x, fs, initial=0.5)
    expected = 0.5 + np.concatenate(
        [np.zeros((2, 3, 1)), np.cumsum(x[..., 1:].numpy(), -1) / fs], -1
    )
    np.testing.assert_allclose(y.numpy(), expected, rtol=1e-13)
    # (1 - z^-1) / h undoes it exactly: a two-sample difference, a local inverse.
    np.testing.assert_allclose(np.diff(y.numpy(), axis=-1) * fs, x[..., 1:].numpy(), rtol=1e-12)
    # "mean" makes the integral end where it started, by the rectangle rule's weights.
    v = integrate(x, fs, detrend="mean", rule="rectangle")
    np.testing.assert_allclose(v[..., -1].numpy(), 0.0, atol=1e-13)


# A tiny study with two (rig, noise) groups, each with its own baseline case.
GROUPED = """
name: grouped
rig: {fs: 40.0, linear: true}
signals:
  dead_time: 0.5
  train: {duration: 5.0}
  val: {duration: 3.0}
  test: {duration: 2.5, band: [0.01, 2.0]}
grid: {window_lengths: [0.2], latent_grid: [1, 2, 4]}
repeats: 2
table: {sets: [test]}
figures: {test: false, map: false, latent: false}
cases:
  - {name: lo SBTR, group: lo, baseline: true, noise: {percent: 2.0}}
  - {name: lo PCR, group: lo, noise: {percent: 2.0}, grid: {regressors: [pcr]}}
  - {name: hi SBTR, group: hi, baseline: true, noise: {percent: 20.0}}
  - {name: hi PCR, group: hi, noise: {percent: 20.0}, grid: {regressors: [pcr]}}
"""


def test_baselines_per_group_and_per_repeat_mffe(tmp_path: Path) -> None:
    config = load_config(write_config(tmp_path, GROUPED))
    assert config["baselines"] == {
        "lo SBTR": None,
        "lo PCR": "lo SBTR",
        "hi SBTR": None,
        "hi PCR": "hi SBTR",
    }
    doc = run_study(config, out=tmp_path / "out")
    saved = json.loads((tmp_path / "out" / "results.json").read_text())
    assert saved["reseed"] == "noise" and saved["baselines"]["hi PCR"] == "hi SBTR"
    cases = saved["cases"]
    assert "p_beats_baseline" not in cases["lo SBTR"]
    for name, base in (("lo PCR", "lo SBTR"), ("hi PCR", "hi SBTR")):
        assert cases[name]["baseline"] == base
        runs, base_runs = cases[name]["repeats"]["mffe"], cases[base]["repeats"]["mffe"]
        assert len(runs) == len(base_runs) == 2
        for signal in ("u", "sprung_acc", "spring_defl"):
            values = [r["test"][signal] for r in runs]
            # The saved per-repeat MFFEs give the mean and recompute P for this pairing.
            assert cases[name]["mffe"]["test"][signal] == pytest.approx(sum(values) / 2)
            p = sum(c < b["test"][signal] for c, b in zip(values, base_runs)) / 2
            assert cases[name]["p_beats_baseline"]["test"][signal] == p
    # The noise floor (section 7.2's baseline) is the mean over repeats, and tracks eta.
    floor = cases["hi SBTR"]["noise_floor"]["test"]["spring_defl"]
    per_repeat = [r["test"]["spring_defl"] for r in cases["hi SBTR"]["repeats"]["noise_floor"]]
    assert floor == pytest.approx(sum(per_repeat) / 2)
    assert floor > 5 * cases["lo SBTR"]["noise_floor"]["test"]["spring_defl"]
    md = (tmp_path / "out" / "results.md").read_text()
    assert "- hi PCR (vs hi SBTR):" in md and "redraw the noise only" in md
    assert doc["cases"]["hi PCR"]["baseline"] == "hi SBTR"


def test_baseline_group_errors(tmp_path: Path) -> None:
    import yaml

    base = yaml.safe_load(GROUPED)

    def check(match: str, edit) -> None:
        config = yaml.safe_load(GROUPED)
        edit(config)
        with pytest.raises(ValueError, match=match):
            validate(config)

    check("either the top-level baseline", lambda c: c.update(baseline="lo SBTR"))
    check("case 'hi PCR' has no group", lambda c: c["cases"][3].pop("group"))
    check(
        r"group 'hi' needs exactly one 'baseline: true' case, got 2",
        lambda c: c["cases"][3].update(baseline=True),
    )
    check(
        r"group 'lo' needs exactly one 'baseline: true' case, got 0",
        lambda c: c["cases"][0].pop("baseline"),
    )
    check(
        r"'lo PCR' differs from its group 'lo' baseline 'lo SBTR' in noise",
        lambda c: c["cases"][1]["noise"].update(percent=5.0),
    )
    check(
        r"'lo PCR' differs .* in rig",
        lambda c: c["cases"][1].update(rig={"linear": False}),
    )
    check(
        r"cases\[0\].baseline must be true or false", lambda c: c["cases"][0].update(baseline="x")
    )
    check(r"cases\[1\].group must be a non-empty string", lambda c: c["cases"][1].update(group=3))
    # The study-wide baseline still pairs every case with one case.
    for case in base["cases"]:
        case.pop("group"), case.pop("baseline", None)
    base["baseline"] = "lo SBTR"
    assert validate(base)["baselines"]["hi PCR"] == "lo SBTR"


def test_repeats_redraw_noise_only_by_default(tmp_path: Path) -> None:
    config = load_config(write_config(tmp_path, GROUPED))
    run = config["runs"]["lo SBTR"]
    first = run_case(run)
    noise_only = run_case(run, seed_offset=1000, signal_seed_offset=0)
    everything = run_case(run, seed_offset=1000)
    # Same drive and road, new noise: the test drive is identical, the recording is not.
    assert torch.equal(first["signals"]["u"], noise_only["signals"]["u"])
    assert not torch.equal(first["signals"]["z"], noise_only["signals"]["z"])
    assert not torch.equal(first["signals"]["u"], everything["signals"]["u"])
    # reseed: all redraws the signals too.
    text = GROUPED.replace("repeats: 2", "repeats: 2\nreseed: all")
    doc = run_study(
        load_config(write_config(tmp_path, text)), out=tmp_path / "o", cases=["hi SBTR"]
    )
    assert doc["reseed"] == "all"
    inputs = [r["test"]["u"] for r in doc["cases"]["hi SBTR"]["repeats"]["mffe"]]
    assert inputs[0] != inputs[1]


def test_refit_source_and_decomposition(tmp_path: Path) -> None:
    text = """
name: refit
rig: {fs: 40.0, linear: true, mismatch: 20.0}
signals:
  dead_time: 0.5
  train: {duration: 5.0}
  val: {duration: 3.0}
  test: {duration: 2.5, band: [0.01, 2.0]}
sources: {val: field, test: field}
grid:
  {window_lengths: [0.2], latent_grid: [1, 2, 4], regressors: [ridge], alpha_grid: [1.0e-3, 1.0]}
cases:
  - {name: literal}
  - {name: train only, refit: train}
  - {name: gram, refit: train, grid: {decomposition: gram}}
"""
    config = load_config(write_config(tmp_path, text))
    assert config["runs"]["literal"]["refit"] == "train+val"
    assert config["runs"]["train only"]["refit"] == "train"
    runs = {n: run_case(config["runs"][n]) for n in config["runs"]}
    ref = runs["literal"]
    assert ref["refit"] == "train+val" and runs["train only"]["refit"] == "train"
    # Field-validated, the train-only refit gives a different model from train + val.
    assert not torch.equal(ref["signals"]["u_hat"], runs["train only"]["signals"]["u_hat"])
    # gram and svd paths choose the same cell and agree to round-off on these tiny problems.
    assert runs["gram"]["best"]["value"] == runs["train only"]["best"]["value"]
    torch.testing.assert_close(
        runs["gram"]["signals"]["u_hat"], runs["train only"]["signals"]["u_hat"]
    )


def test_refit_model_matches_grid_search_refit() -> None:
    from torchrr.rig import QuarterCar, QuarterCarParams
    from torchrr.signals import aprbs

    rig = QuarterCar(QuarterCarParams().linear(), fs=40.0)
    sets = {}
    for name, seed, dur in (("train", 0, 5.0), ("val", 1, 3.0)):
        u = aprbs(dur, 40.0, seed=seed)
        sets[name] = {"u": u, "z": rig(u)}
    found = grid_search(
        rig,
        train=(sets["train"]["u"], sets["train"]["z"]),
        val=(sets["val"]["u"], sets["val"]["z"]),
        window_sizes=[8],
        regressors=["pcr"],
        latent_grid=[2, 4],
        verbose=False,
    )
    mine = refit_model(rig, found.best, "pcr", sets, data="train+val")
    z = sets["val"]["z"]
    with torch.no_grad():
        torch.testing.assert_close(mine(z), found.model(z))
        train_only = refit_model(rig, found.best, "pcr", sets, data="train")
        assert not torch.allclose(train_only(z), found.model(z))


def test_limits_reach_search_and_final_drives(tmp_path: Path) -> None:
    plain = run_case(load_config(write_config(tmp_path, TINY))["runs"]["ADA"])
    assert plain["limits"] == {}
    # Half the smallest final drive's peak: every set's drives break the bound.
    bound = 0.5 * float(plain["signals"]["u_hat"].abs().max())
    text = TINY + f"limits: {{displacement: {bound!r}, policy: scale}}\n"
    run = load_config(write_config(tmp_path, text))["runs"]["ADA"]
    assert run["limits"]["displacement"] == bound
    result = run_case(run)
    assert {row["limits"] for row in result["table"]} == {"scaled"}
    assert result["limits"] == {"train": "scaled", "val": "scaled", "test": "scaled"}
    # The test drive reported is the one played: within the bound.
    assert float(result["signals"]["u_hat"].abs().max()) <= bound * (1 + 1e-6)
    refused = load_config(write_config(tmp_path, text.replace("scale}", "refuse}")))
    cells = len(result["table"])
    with pytest.raises(RuntimeError, match=f"limits refused the validation drives of {cells} cell"):
        run_case(refused["runs"]["ADA"])


@pytest.mark.parametrize(
    ("limits", "match"),
    [
        ({}, r"case 'a': limits: DriveLimits needs at least one bound"),
        ({"displacement": -1.0}, r"limits.displacement"),
        ({"velocity": 1.0, "policy": "cut"}, r"limits.policy must be one of refuse, scale, clip"),
        ({"speed": 1.0}, r"Unknown key\(s\) 'speed' in limits; valid keys: displacement"),
    ],
)
def test_bad_limits_config(limits: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        validate({"name": "bad", "cases": [{"name": "a"}], "limits": limits})


def test_unpadded_training_record_is_windowed_as_recorded(tmp_path: Path) -> None:
    from torchrr.experiments.runner import build_systems, simulate_sets

    text = TINY.replace("dead_time: 0.5", "dead_time: 0.5\n  padded: [val, test]")
    run = load_config(write_config(tmp_path, text))["runs"]["ADA"]
    sets = simulate_sets(run, build_systems(run), 0.5, 0, 0)
    fs = run["rig"]["fs"]
    assert sets["train"]["u"].shape[-1] == round(5.0 * fs)  # the record itself
    assert bool(sets["train"]["mask"].all())
    assert sets["val"]["u"].shape[-1] == round(3.0 * fs) + 2 * round(0.5 * fs)
    assert int(sets["val"]["mask"].sum()) == round(3.0 * fs)
    padded = simulate_sets(
        load_config(write_config(tmp_path))["runs"]["ADA"], build_systems(run), 0.5, 0, 0
    )
    # The same drive, with rest around it.
    core = padded["train"]["u"][..., padded["train"]["mask"]]
    assert torch.equal(core, sets["train"]["u"])
    scores = run_case(run)["mffe"]["train"]
    assert scores and all(math.isfinite(v) for v in scores.values())


def test_record_set_records_any_drive_as_the_study_records_that_set(tmp_path: Path) -> None:
    from torchrr.experiments.runner import build_systems, record_set, simulate_sets

    run = load_config(write_config(tmp_path))["runs"]["Velocity ADA, noisy"]
    systems = build_systems(run)
    sets = simulate_sets(run, systems, 0.5, 0, 0)
    for name in ("train", "val", "test"):  # the study's own drives give its recordings
        z, clean = record_set(run, systems, name, sets[name]["u"])
        assert torch.equal(z, sets[name]["z"]) and torch.equal(clean, sets[name]["z_clean"])
        assert not torch.equal(z, clean)  # noise on every set of this case
    scaled, scaled_clean = record_set(run, systems, "test", 3.0 * sets["test"]["u"])
    # The linear car: the clean recording scales with the drive, the noise is redrawn at eta %
    # of the scaled signal (the same seed, so the noise scales too).
    torch.testing.assert_close(scaled_clean, 3.0 * sets["test"]["z_clean"])
    torch.testing.assert_close(scaled, 3.0 * sets["test"]["z"])
    quiet = load_config(write_config(tmp_path))["runs"]["ADA"]
    z, clean = record_set(quiet, build_systems(quiet), "test", sets["test"]["u"])
    assert z is clean


def test_noise_scaled_on_the_scored_samples_is_the_same_draw_scaled_up(tmp_path: Path) -> None:
    """``noise.deviation: scored`` takes eq. 5.25's deviation over the scored samples: the
    runner's draw, larger by the ratio of the deviations, since the dead time is at rest."""
    from torchrr.experiments.runner import build_systems, record_set, simulate_sets

    run = load_config(write_config(tmp_path))["runs"]["Velocity ADA, noisy"]
    scored = {**run, "noise": {**run["noise"], "deviation": "scored"}}
    systems = build_systems(run)
    sensors_only = dataclasses.replace(systems, chain=lambda z: z)
    record, other = (
        simulate_sets(run, systems, 0.5, 0, 0),
        simulate_sets(scored, systems, 0.5, 0, 0),
    )
    for name in ("train", "val", "test"):
        mask = record[name]["mask"]
        raw_record, raw = record_set(run, sensors_only, name, record[name]["u"])
        raw_scored, _ = record_set(scored, sensors_only, name, record[name]["u"], mask=mask)
        gain = raw[..., mask].std(-1, correction=0, keepdim=True) / raw.std(
            -1, correction=0, keepdim=True
        )
        assert bool((gain > 1.0).all())
        torch.testing.assert_close(raw_scored - raw, (raw_record - raw) * gain)
        # Through the integration chain, as the study records the set.
        assert torch.equal(other[name]["z_clean"], record[name]["z_clean"])
        assert torch.equal(other[name]["z"], systems.chain(raw_scored))
    with pytest.raises(ValueError, match="scored samples; pass that set's mask"):
        record_set(scored, systems, "test", record["test"]["u"])


def test_workers_run_the_study_as_the_serial_run(tmp_path: Path) -> None:
    """--workers N scores on a process pool; the results are the serial run's."""
    root = Path(__file__).resolve().parents[1] / "configs"
    config = str(root / "max_overlap_nonlinear.yaml")
    for flags, out in (([], "serial"), (["--workers", "2"], "pool")):
        assert main([config, "--quick", "--quiet", "--out", str(tmp_path / out), *flags]) == 0
    serial, pool = (
        json.loads((tmp_path / d / "results.json").read_text()) for d in ("serial", "pool")
    )
    case = "nonlinear stride 1"
    # The same chosen cells; the scores to rounding (a pool worker runs one BLAS thread, the
    # serial run more, so sums may be ordered differently).
    scores = ("val_mffe", "val_input_mffe", "cost")
    for mine, theirs in zip(
        pool["cases"][case]["best"], serial["cases"][case]["best"], strict=True
    ):
        assert {k: v for k, v in mine.items() if k not in scores} == {
            k: v for k, v in theirs.items() if k not in scores
        }
        for key in scores:
            assert mine[key] == pytest.approx(theirs[key], rel=1e-12), key
    for name, scores in serial["cases"][case]["mffe"].items():
        assert pool["cases"][case]["mffe"][name] == pytest.approx(scores, rel=1e-8)
    with pytest.raises(SystemExit):
        main([config, "--quick", "--workers", "0"])
