"""Typed study configs: defaults from the declarations, refusals before anything runs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from torchrr.experiments import config as cfg
from torchrr.experiments import main, run_study, validate


def study(**patch) -> dict:
    return {"name": "typed", "cases": [{"name": "a"}], **patch}


def test_defaults_come_from_the_declarations() -> None:
    config = validate(study())
    assert config["runs"]["a"] == dataclasses.asdict(cfg.RunConfig())
    assert config["table"] == dataclasses.asdict(cfg.TableConfig())
    assert config["figures"] == dataclasses.asdict(cfg.FiguresConfig())
    top = [f.name for f in dataclasses.fields(cfg.StudyConfig)]
    assert list(config) == [*top, "runs", "baselines"]
    # Values come back as plain Python values, ints read as floats where floats are declared.
    run = validate(study(rig={"fs": 50}, grid={"window_lengths": [1]}))["runs"]["a"]
    assert type(run["rig"]["fs"]) is float and run["grid"]["window_lengths"] == [1.0]
    assert type(run["grid"]["window_lengths"][0]) is float


def test_cases_merge_and_are_read_again() -> None:
    config = validate(
        study(
            rig={"fs": 40.0, "params": {"damping": 125.0}},
            grid={"merges": ["ada"], "strides": [1]},
            cases=[
                {"name": "a", "rig": {"linear": True}, "grid": {"strides": [2]}},
                {"name": "b", "transform": {"integrate": 2}},
            ],
        )
    )
    a, b = config["runs"]["a"], config["runs"]["b"]
    assert a["rig"]["fs"] == 40.0 and a["rig"]["params"] == {"damping": 125.0}
    assert a["rig"]["linear"] and a["grid"]["strides"] == [2] and a["grid"]["merges"] == ["ada"]
    assert b["grid"]["strides"] == [1]
    assert b["transform"] == {"integrate": 2, "detrend": "none", "rule": "trapezoid"}
    # The study's own sections stay as written: they are overrides.
    assert config["rig"] == {"fs": 40.0, "params": {"damping": 125.0}}


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        ({"grid": {"strides": "a"}}, r"^grid.strides must be a list of integers >= 1, got 'a'\."),
        ({"rig": {"fs": "fast"}}, r"^rig.fs must be a finite number > 0, got 'fast'\."),
        ({"repeats": 1.5}, r"^repeats must be an integer >= 1, got 1.5\."),
        ({"repeats": True}, r"^repeats must be an integer >= 1, got True\."),
        ({"rig": {"params": {"damping": "x"}}}, r"rig.params.damping must be a number"),
        ({"rig": {"mismatch": 100.0}}, r"rig.mismatch must be a percentage in \[0, 100\)"),
        ({"rig": None}, r"^rig must be a mapping with keys kind, fs, .*, got None\."),
        ({"sensors": "sprung_acc"}, r"sensors must be a list of strings"),
        ({"cost": []}, r"cost must be a non-empty list"),
        ({"fs_model": 0}, r"fs_model must be a finite number > 0 or null, got 0"),
        ({"transform": {"integrate": 3}}, r"transform.integrate must be one of 1, 2, got 3"),
        ({"transform": {"detrend": ["mean", "x"]}}, r"transform.detrend\[1\] must be one of none"),
        ({"signals": {"dead_time": "soon"}}, r"dead_time must be a finite number >= 0 or 'auto'"),
        ({"signals": {"train": 3}}, r"signals.train must be a mapping, got 3"),
        ({"grid": {"window_lengths": {"start": 1.0, "stop": 2.0}}}, r"missing required .*: num"),
        ({"grid": {"window_lengths": {"start": 1, "stop": 2, "num": 2, "n": 1}}}, r"'n' in grid"),
        ({"grid": {"fill": "nearest"}}, r"grid.fill must be a finite number or 'edge'"),
        ({"grid": {"fill": float("nan")}}, r"grid.fill must be a finite number or 'edge'"),
        ({"table": {"sets": ["moon"]}}, r"table.sets\[0\] must be one of train, val, test"),
        ({"figures": {"dpi": 0}}, r"figures.dpi must be an integer >= 1, got 0"),
        ({"name": ""}, r"^name must be a non-empty string"),
        ({"cases": []}, r"^cases must be a non-empty list"),
        ({"cases": [{"name": "a", "grid": {"strides": [0]}}]}, r"^cases\[0\].grid.strides\[0\]"),
        ({"cases": [{"group": "g"}]}, r"^cases\[0\] is missing required key\(s\): name\."),
        ({"quick": {"grid": {"strides": ["x"]}}}, r"^quick: grid.strides\[0\] must be an integer"),
        ({"quick": {"colour": 1}}, r"'colour' in the quick section; valid keys: name"),
    ],
)
def test_wrong_types_are_refused(patch: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        validate(study(**patch))


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        ({"rig": {"kind": "linear"}}, r"^case 'a': rig.kind 'linear' needs the matrices A, B"),
        (
            {"rig": {"kind": "linear", "A": -1.0, "B": 1.0, "C": 1.0, "D": 0.0, "mismatch": 5.0}},
            r"^case 'a': rig.mismatch needs rig.kind 'quarter_car'",
        ),
        (
            {"signals": {"train": {"kind": "sweep"}}},
            r"^case 'a': signals.train needs a kind and a duration; missing duration",
        ),
        (
            {"signals": {"test": {"duration": -1.0}}},
            r"^case 'a': signals.test.duration must be a finite number > 0",
        ),
        (  # 117.857 / 1000 is no fraction with a small denominator: the resampling fails
            {"rig": {"fs": 1000.0}, "fs_model": 117.857},
            r"^case 'a': fs_model 117.857: fs_out / fs_in = 0.117857 has no fraction",
        ),
    ],
)
def test_merged_runs_are_checked(patch: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        validate(study(**patch))


def test_refused_before_anything_is_computed(tmp_path: Path, monkeypatch) -> None:
    from torchrr.experiments import runner

    def never(*args, **kwargs):
        raise AssertionError("the runner ran on an invalid config")

    monkeypatch.setattr(runner, "build_systems", never)
    monkeypatch.setattr(runner, "run_case", never)
    # A case that is fine does not start before a later case is refused.
    bad = study(cases=[{"name": "ok"}, {"name": "bad", "grid": {"strides": "a"}}])
    with pytest.raises(ValueError, match=r"cases\[1\].grid.strides must be a list of integers"):
        run_study(bad, out=tmp_path / "o")
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\nrig: {fs: fast}\ncases: [{name: a}]\n")
    assert main([str(path), "--quiet"]) == 2
    assert not (tmp_path / "o").exists()


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(-3, 40), min_size=1, max_size=4))
def test_strides_accepted_iff_positive(strides: list[int]) -> None:
    bad = [i for i, s in enumerate(strides) if s < 1]
    if not bad:
        assert validate(study(grid={"strides": strides}))["runs"]["a"]["grid"]["strides"] == strides
        return
    match = rf"^grid.strides\[{bad[0]}\] must be an integer >= 1, got {strides[bad[0]]}\."
    with pytest.raises(ValueError, match=match):
        validate(study(grid={"strides": strides}))


@pytest.mark.parametrize(
    ("rig", "match"),
    [
        ({"method": "exact", "linear": False}, r"rig.method 'exact' needs a linear car"),
        ({"method": "rk4", "rtol": 1e-6}, r"rig.rtol, rig.atol and rig.max_step need rig.method"),
        ({"method": "rk45", "max_step": 0.0}, r"max_step"),
    ],
)
def test_rig_method_rules(rig: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        validate(study(rig=rig))


def test_rk45_rig_from_a_config() -> None:
    from torchrr.experiments.runner import build_systems

    run = validate(study(rig={"fs": 50.0, "method": "rk45", "max_step": 0.02}))["runs"]["a"]
    lab = build_systems(run).lab
    assert lab.method == "rk45" and lab.max_step == 0.02 and not lab.differentiable


def test_integrated_rig_pickles_for_a_process_pool() -> None:
    """A case with a sensor chain (``transform``) runs with ``--workers``: its wrapped rig
    survives pickling and gives the same integrated responses."""
    import pickle

    import torch

    from torchrr.experiments.runner import build_systems
    from torchrr.signals import aprbs

    run = validate(
        study(
            rig={"fs": 50.0, "linear": True},
            sensors=["sprung_acc", "unsprung_acc"],
            transform={"integrate": 1, "detrend": "mean"},
        )
    )["runs"]["a"]
    systems = build_systems(run)
    assert systems.sensors == ("sprung_vel", "unsprung_vel")
    u = aprbs(4.0, 50.0, hold=0.2, max_rate=10.0, low=-0.1, high=0.1, seed=0)
    for rig in (systems.lab, systems.field):
        copy = pickle.loads(pickle.dumps(rig))
        torch.testing.assert_close(copy(u), rig(u), rtol=0, atol=0)
    assert pickle.loads(pickle.dumps(systems.chain))(u).shape == u.shape


def test_full_section_gives_the_dissertation_scale() -> None:
    from torchrr.experiments.runner import output_folder

    full = {"rig": {"fs": 250.0}, "grid": {"window_lengths": {"start": 0.1, "stop": 4.0, "num": 5}}}
    raw = study(
        rig={"fs": 50.0},
        grid={"window_lengths": [1.0, 2.0]},
        reduced="50 Hz",
        full=full,
        full_note="road band",
        cases=[{"name": "a"}, {"name": "b", "grid": {"window_lengths": [3.0]}}],
    )
    default, scaled = validate(raw), validate(raw, full=True)
    assert default["runs"]["a"]["rig"]["fs"] == 50.0 and default["reduced"] == "50 Hz"
    assert output_folder(default).name == "typed"
    for name in ("a", "b"):  # the full section's window lengths win over the cases' own
        run = scaled["runs"][name]
        assert run["rig"]["fs"] == 250.0 and run["grid"]["window_lengths"]["num"] == 5
    assert scaled["reduced"] == "road band" and output_folder(scaled).name == "typed-full"
    # Cases the full section lists itself keep their own window lengths.
    own = dict(full, cases=[{"name": "c"}, {"name": "d", "grid": {"window_lengths": [4.5]}}])
    listed = validate({**raw, "full": own}, full=True)["runs"]
    assert listed["c"]["grid"]["window_lengths"]["num"] == 5
    assert listed["d"]["grid"]["window_lengths"] == [4.5]
    with pytest.raises(ValueError, match="exclude each other"):
        validate(raw, quick=True, full=True)
    with pytest.raises(ValueError, match="has no full section"):
        validate(study(), full=True)
    with pytest.raises(ValueError, match=r"full: .*fs"):
        validate(study(full={"rig": {"fs": -1.0}}))  # checked whether or not applied
    with pytest.raises(SystemExit):
        main([str(Path("configs/fir_comparison.yaml")), "--quick", "--full"])


def test_dead_time_is_the_given_rest_or_the_longest_window_plus_two_model_samples():
    """``auto`` pads the longest window of the grid and two samples at the model rate (the
    runner's and the validation's single rule); a number is taken as it is."""
    run = {
        "rig": {"fs": 1000.0},
        "fs_model": None,
        "grid": {"window_lengths": {"start": 0.5, "stop": 2.0, "num": 4}},
        "signals": {"dead_time": "auto"},
    }
    assert cfg.dead_time(run) == pytest.approx(2.0 + 2.0 / 1000.0)
    assert cfg.dead_time({**run, "fs_model": 250.0}) == pytest.approx(2.0 + 2.0 / 250.0)
    assert cfg.dead_time({**run, "signals": {"dead_time": 1.5}}) == 1.5
