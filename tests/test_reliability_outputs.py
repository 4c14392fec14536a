"""Output folders, resume and configs: nothing escapes the folder, nothing finished is lost,
and a bad config is refused before any simulation (tiny configs, a few seconds each)."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from torchrr.experiments import CaseFailedError, load_config, main, run_study, validate
from torchrr.experiments import runner as runner_module
from torchrr.experiments.files import check_folder_name, slug, write_text
from torchrr.experiments.folder import record_path

ROOT = Path(__file__).resolve().parents[1]

# Two cases with different sensors (so the test figures carry case slugs), tiny grids.
MINI = """
name: mini
rig: {fs: 40.0, linear: true}
signals:
  dead_time: 0.5
  train: {duration: 4.0}
  val: {duration: 2.5}
  test: {duration: 2.0, band: [0.01, 2.0]}
grid: {window_lengths: [0.2], latent_grid: [1, 2, 4]}
figures: {map: false, latent: false, dpi: 40}
cases:
  - {name: first}
  - {name: second, sensors: [sprung_acc, unsprung_acc]}
  - {name: third, grid: {merges: [middle]}}
"""


def mini(**patch) -> dict:
    config = yaml.safe_load(MINI)
    config.update(patch)
    return config


def write_config(folder: Path, config: dict | str, name: str = "study.yaml") -> Path:
    path = folder / name
    path.write_text(config if isinstance(config, str) else yaml.safe_dump(config))
    return path


def tree(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def never(*args, **kwargs):
    raise AssertionError("a case ran although the run should have been refused")


# -- 1. everything stays inside the output folder -------------------------------------------


def test_hostile_case_names_write_only_inside_the_folder(tmp_path, monkeypatch) -> None:
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    config = mini()
    names = ["../../x", "/abs/path", "dir/sub\\name"]
    for case, name in zip(config["cases"], names):
        case["name"] = name
    path = write_config(tmp_path, config)
    before = tree(tmp_path)
    assert main([str(path), "--out", "out", "--quiet"]) == 0
    out = work / "out"
    new = tree(tmp_path) - before
    assert new and all(p.startswith("a/b/out") for p in new), sorted(new)
    assert {"grid_x.csv", "grid_abs_path.csv", "grid_dir_sub_name.csv"} <= tree(out)
    assert {"cases/x.json", "cases/abs_path.json", "cases/dir_sub_name.json"} <= tree(out)
    assert not Path("/abs/path").exists()
    assert list(json.loads((out / "results.json").read_text())["cases"]) == names


@pytest.mark.parametrize("name", ["../../x", "/abs/path", "a/b", "..", ".", "a\\b", "c:x"])
def test_study_names_must_be_plain_folder_names(name: str) -> None:
    with pytest.raises(ValueError, match=r"^name must be a plain folder name .* runs/<name>"):
        validate(mini(name=name))


@settings(max_examples=200, deadline=None)
@given(st.text(min_size=1, max_size=12, alphabet=st.characters(codec="utf-8")))
def test_any_name_stays_inside(name: str) -> None:
    out = Path("/srv/out")
    # Case names only reach the folder through their slug.
    for path in (out / f"grid_{slug(name)}.csv", record_path(out, name)):
        assert ".." not in path.parts and path.parent in (out, out / "cases")
    try:
        check_folder_name(name, "name")
    except ValueError:
        return
    # An accepted study name is one folder below runs/.
    assert (Path("runs") / name).parent == Path("runs") and name not in (".", "..")


def test_case_names_that_give_one_file_name_are_refused() -> None:
    config = mini()
    config["cases"][1]["name"] = "First!"
    with pytest.raises(ValueError, match=r"'first' and 'First!' -> 'first'. Rename one"):
        validate(config)


# -- 2. the folder: refused before compute, overwritten cleanly, resumed -------------------


def test_folder_is_checked_before_anything_runs(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(runner_module, "run_case", never)
    config = validate(mini())
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match=r"is not empty. Pass --overwrite .* --resume"):
        run_study(config, out=busy)
    path = write_config(tmp_path, mini())
    assert main([str(path), "--out", str(busy), "--quiet"]) == 2
    assert "is not empty" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"is a file, not a folder; choose another --out"):
        run_study(config, out=busy / "notes.txt")
    with pytest.raises(ValueError, match=r"cannot be written .* choose another --out"):
        run_study(config, out=busy / "notes.txt" / "below")
    with pytest.raises(ValueError, match="overwrite and resume exclude each other"):
        run_study(config, out=tmp_path / "new", overwrite=True, resume=True)
    with pytest.raises(SystemExit):
        main([str(path), "--overwrite", "--resume"])
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(ValueError, match=r"cannot be written"):
            run_study(config, out=locked)
    # Sensor names are checked by building every case's rig first.
    bad = mini()
    bad["cases"][2]["sensors"] = ["sprung_acc", "speedometer"]
    with pytest.raises(ValueError, match="speedometer"):
        run_study(validate(bad), out=tmp_path / "fresh")
    # Several configs: every output folder is checked before the first study runs.
    one = write_config(tmp_path, mini(name="one", out=str(tmp_path / "one")), "one.yaml")
    two = write_config(tmp_path, mini(name="two", out=str(busy)), "two.yaml")
    assert main([str(one), str(two), "--quiet"]) == 2
    assert (busy / "notes.txt").read_text() == "mine"
    assert not (tmp_path / "fresh").exists() and not (tmp_path / "one").exists()


def _comparable(out: Path) -> dict[str, str]:
    """The tables without timings (results.md, csv, json) and every grid table."""
    doc = json.loads((out / "results.json").read_text())
    doc.pop("wall_time_s")
    for case in doc["cases"].values():
        case.pop("timings")
    md, hyper = [], False
    for line in (out / "results.md").read_text().splitlines():
        hyper = line == "## Chosen hyper-parameters" or (hyper and not line.startswith("## "))
        if hyper and line.startswith("| "):
            line = line.rsplit("|", 2)[0]  # the time [s] column
        if not line.startswith("- wall time"):
            md.append(line)
    tables = {p.name: p.read_text() for p in sorted(out.glob("grid_*.csv"))}
    csv = (out / "results.csv").read_text()
    return {"json": json.dumps(doc), "md": "\n".join(md), "csv": csv, **tables}


def test_failed_case_keeps_finished_ones_and_resume_completes_them(
    tmp_path, monkeypatch, capsys
) -> None:
    path = write_config(tmp_path, mini())
    assert main([str(path), "--out", str(tmp_path / "whole"), "--quiet"]) == 0

    real, calls, rig_lost = runner_module.run_case, [], [True]

    def flaky(run, **kwargs):
        calls.append(run["sensors"])
        if rig_lost[0] and run["sensors"] == ["sprung_acc", "unsprung_acc"]:
            raise OSError("lost the rig controller")
        return real(run, **kwargs)

    monkeypatch.setattr(runner_module, "run_case", flaky)
    out = tmp_path / "resumed"
    assert main([str(path), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "case 'second' failed (OSError: lost the rig controller)" in err
    assert "finished case(s) (first) are recorded" in err and "--resume" in err
    assert tree(out) == {"cases", "cases/first.json"}
    with pytest.raises(CaseFailedError, match="case 'second' failed") as info:
        run_study(load_config(path), out=out, resume=True)
    assert info.value.finished == ["first"] and isinstance(info.value.__cause__, OSError)

    calls.clear()
    rig_lost[0] = False
    assert main([str(path), "--out", str(out), "--quiet", "--resume"]) == 0
    assert len(calls) == 2, "resume ran a finished case again"
    assert _comparable(out) == _comparable(tmp_path / "whole")
    assert {p.name for p in out.iterdir()} == {p.name for p in (tmp_path / "whole").iterdir()}


def test_killed_run_resumes_to_the_same_tables(tmp_path) -> None:
    config = mini()
    config["cases"] = config["cases"][:2]
    path = write_config(tmp_path, config)
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "torchrr.experiments", str(path), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, env=env)
    deadline = time.monotonic() + 60
    while not (out / "cases" / "first.json").exists() and proc.poll() is None:
        assert time.monotonic() < deadline, "the first case record never appeared"
        time.sleep(0.02)
    proc.kill()
    proc.wait()
    assert (out / "cases" / "first.json").is_file()
    # The record is whole (atomic), whether or not the second case had finished.
    json.loads((out / "cases" / "first.json").read_text())
    assert main([str(path), "--out", str(out), "--quiet", "--resume"]) == 0
    assert main([str(path), "--out", str(tmp_path / "whole"), "--quiet"]) == 0
    assert _comparable(out) == _comparable(tmp_path / "whole")


def test_overwrite_leaves_no_stale_files(tmp_path) -> None:
    path = write_config(tmp_path, mini())
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--quiet"]) == 0
    (out / "notes.txt").write_text("mine")
    (out / ".results.abcd1234.md").write_text("left by a killed write")
    assert "grid_second.csv" in tree(out)
    fewer = mini(figures={"test": False, "map": False, "latent": False})
    fewer["cases"] = fewer["cases"][:1]
    path = write_config(tmp_path, fewer, "fewer.yaml")
    assert main([str(path), "--out", str(out), "--quiet", "--overwrite"]) == 0
    assert tree(out) == {
        "notes.txt",
        "results.md",
        "results.csv",
        "results.json",
        "hyperparameters.json",
        "grid_first.csv",
        "cases",
        "cases/first.json",
    }


def test_resume_refuses_records_of_other_settings(tmp_path, monkeypatch) -> None:
    config = mini()
    config["cases"] = config["cases"][:1]
    out = tmp_path / "out"
    run_study(validate(config), out=out)
    # The same settings resume without running anything.
    monkeypatch.setattr(runner_module, "run_case", never)
    doc = run_study(validate(config), out=out, resume=True)
    assert list(doc["cases"]) == ["first"]
    config["grid"]["latent_grid"] = [1, 2]
    with pytest.raises(ValueError, match=r"other settings \(differs in: grid\)\. Rerun with"):
        run_study(validate(config), out=out, resume=True)
    (out / "cases" / "first.json").write_text("{broken")
    with pytest.raises(ValueError, match="is not a readable case record"):
        run_study(validate(config), out=out, resume=True)


def test_files_follow_the_umask(tmp_path) -> None:
    old = os.umask(0o027)
    try:
        path = write_text(tmp_path / "x.md", "one")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    old = os.umask(0o002)
    try:
        write_text(path, "two")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o664


# -- 3. the whole config is validated before any simulation --------------------------------


def _case(**patch) -> dict:
    return {"name": "v", "cases": [{"name": "a", **patch}]}


@pytest.mark.parametrize(
    ("config", "match"),
    [
        (_case(rig={"params": {"mass": 3.0}}), r"'mass' in case 'a': rig.params; valid keys: sp"),
        (_case(signals={"train": {"holdd": 0.2}}), r"'holdd' in case 'a': signals.train; valid"),
        (
            _case(signals={"test": {"kind": "road", "duration": 2.0}}),
            r"case 'a': signals.test: unknown signal kind 'road'; valid kinds: aprbs",
        ),
        (
            _case(signals={"train": {"hold": -1.0}}),
            r"^case 'a': signals.train: .*hold",
        ),
        (_case(grid={"merges": ["ada", "adaa"]}), r"case 'a': grid.merges\[1\] must be one of"),
        (_case(grid={"regressors": ["pcrr"]}), r"case 'a': grid.regressors\[0\]: .*pcrr"),
        (
            _case(grid={"window_lengths": {"start": 0.1, "stop": 1.0, "num": 300_000_000}}),
            r"case 'a': grid.window_lengths asks for 300000000 window lengths; at most",
        ),
        (
            {
                "name": "v",
                "grid": {"window_lengths": {"start": 0.1, "stop": 1.0, "num": 300_000_000}},
                "cases": [{"name": "a"}],
            },
            r"grid.window_lengths asks for 300000000 window lengths",
        ),
        (
            _case(signals={"train": {"duration": 1.0e9}}),
            r"case 'a': signals.train would record 1e\+11 samples .* at most 10000000",
        ),
        (
            _case(signals={"train": {"batch": 100_000_000}}),
            r"case 'a': signals.train would record 2.83e\+11 samples \(100000000 x",
        ),
        (_case(grid={"strides": [1, "two"]}), r"cases\[0\].grid.strides\[1\] must be an integer"),
    ],
)
def test_bad_configs_are_refused_fast(config: dict, match: str) -> None:
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=match):
        validate(config)
    assert time.perf_counter() - t0 < 1.0


def test_quick_grids_are_bounded_too() -> None:
    lengths = {"start": 0.1, "stop": 1.0, "num": 300_000_000}
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"^cases\[0\].grid.window_lengths asks for 300000000"):
        validate(_case(grid={"window_lengths": lengths}), quick=True)
    assert time.perf_counter() - t0 < 1.0


BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 10)}]\n" for a, b in zip("abcdefgh", "bcdefghi")
)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (BOMB + MINI, r"not valid YAML: the document expands to 1.23e\+09 nodes .* at most"),
        (
            MINI + "name: again\n",
            r"not valid YAML: duplicate key 'name' at line \d+ \(first at line 2\)",
        ),
        (
            MINI.replace("grid: {window", "grid: {latent_grid: [1], window"),
            r"duplicate key 'latent_grid' at line 9",
        ),
        ("name: x\nloop: &l [*l]\ncases: [{name: a}]\n", r"recursive alias"),
    ],
)
def test_yaml_bombs_and_duplicate_keys_are_refused(tmp_path, text: str, match: str) -> None:
    path = write_config(tmp_path, text)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=match):
        load_config(path)
    assert time.perf_counter() - t0 < 1.0


def test_yaml_merge_keys_and_small_aliases_still_load(tmp_path) -> None:
    text = MINI.replace("grid: {", "grid: &g {", 1).replace(
        "  - {name: third, grid: {merges: [middle]}}",
        "  - {name: third, grid: {<<: *g, merges: [middle]}}",
    )
    config = load_config(write_config(tmp_path, text))
    assert config["runs"]["third"]["grid"]["merges"] == ["middle"]
    assert config["runs"]["third"]["grid"]["latent_grid"] == [1, 2, 4]


# -- 4. torchrr-train never replaces a file it did not write --------------------------------


def _train_args(tmp_path: Path) -> list[str]:
    config = yaml.safe_load((ROOT / "configs" / "nn_mlp.yaml").read_text())
    config["trainer"].update(
        max_epochs=1,
        logger=False,
        callbacks=None,
        enable_progress_bar=False,
        enable_model_summary=False,
    )
    config["model"]["map"]["init_args"]["hidden"] = [8]
    config["data"].update(
        window_size=10,
        train_signal={"kind": "aprbs", "duration": 3.0, "seed": 0},
        val_signal={"kind": "aprbs", "duration": 2.0, "seed": 1},
        test_signal={"kind": "aprbs", "duration": 2.0, "seed": 2},
        dead_time=0.3,
    )
    config["data"]["rig"]["init_args"]["fs"] = 40.0
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump(config))
    return ["fit", "--config", str(path)]


def test_torchrr_train_never_replaces_a_foreign_config(tmp_path, monkeypatch) -> None:
    from torchrr.lightning.cli import CONFIG_MARKER, build_cli

    monkeypatch.chdir(tmp_path)
    args = _train_args(tmp_path)
    mine = tmp_path / "config.yaml"
    mine.write_text("# my own notes\nkeep: me\n")
    with pytest.raises(ValueError, match=r"config.yaml', which exists and was not written by"):
        build_cli(args)
    assert mine.read_text() == "# my own notes\nkeep: me\n"
    # Without a foreign file it saves the config, and replaces only its own file later.
    mine.unlink()
    build_cli(args)
    first = mine.read_text()
    assert first.startswith(CONFIG_MARKER) and "max_epochs: 1" in first
    build_cli([*args, "--trainer.max_epochs=2"])
    assert "max_epochs: 2" in mine.read_text()
    assert {p.name for p in tmp_path.iterdir()} == {"train.yaml", "config.yaml", "checkpoints"}
