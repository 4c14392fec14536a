"""docs/tutorial_lab.md: its commands run, in order, in a fresh folder; and a selection on an
identified rig agrees with one on the true rig."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from torchrr import io
from torchrr.cli import main
from torchrr.functional import mffe

ROOT = Path(__file__).resolve().parents[1]


def commands() -> list[list[str]]:
    """The page's commands; the controller command runs this interpreter and this checkout's
    examples/lab.py, wherever the test runs."""
    text = (ROOT / "docs" / "tutorial_lab.md").read_text()
    lines = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        lines += [line for line in block.splitlines() if line.strip()]
    lab = json.dumps(str(ROOT / "examples" / "lab.py"))
    lines = [
        line.replace('"python"', json.dumps(sys.executable)).replace('"examples/lab.py"', lab)
        for line in lines
    ]
    return [shlex.split(line) for line in lines]


def test_tutorial_commands_run_and_the_played_drive_reproduces_the_road(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cmds = commands()
    assert [c[0] for c in cmds] == [
        "python",
        "torchrr",
        "torchrr",
        "torchrr",
        "python",
        "torchrr",
        "python",
        "torchrr",
    ]
    for cmd in cmds:
        if cmd[0] == "torchrr":
            assert main(cmd[1:]) == 0, cmd
        else:
            script = str(ROOT / cmd[1])
            subprocess.run([sys.executable, script, *cmd[2:]], cwd=tmp_path, check=True)
    target = io.load(tmp_path / "lab" / "road.rsp")
    played = io.load(tmp_path / "lab" / "road_played.rsp")
    mask = torch.zeros(target.n_samples, dtype=torch.bool)
    mask[100:-100] = True  # 1 s of dead time at each end
    err = mffe(target.data, played.data, mask)[0]
    assert float(err[0]) < 3.0 and float(err[1]) < 10.0  # the page states ~1.4 % and ~6 %
    iterated = io.load(tmp_path / "lab" / "road_iterated.rsp")
    after = mffe(target.data, iterated.data, mask)[0]
    assert bool((after < err).all()) and float(after.max()) < 3.0  # the page: 0.68 / 1.84 %
    report = (tmp_path / "lab" / "report" / "metrics.md").read_text()
    assert "damage_b5" in report and "spring_defl" in report
    assert "| 3 | improved" in (tmp_path / "lab" / "history.md").read_text()


def test_cli_refuses_bad_input_with_one_line(tmp_path, capsys):
    assert (
        main(
            [
                "reconstruct",
                "--model",
                str(tmp_path / "none.pt"),
                "--target",
                "x.rsp",
                "--out",
                str(tmp_path / "d.drv"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such model file" in err[0]
    assert (
        main(
            [
                "fit",
                "--train-drive",
                "a.drv",
                "--train-response",
                "a.rsp",
                "--val-drive",
                "b.drv",
                "--val-response",
                "b.rsp",
                "--rig",
                "nonsense",
                "--window-sizes",
                "[10]",
                "--out",
                str(tmp_path / "m.pt"),
            ]
        )
        == 2
    )
    assert "--rig must be a .pt rig file" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["fit", "--window-sizes", "[10]"])  # missing required options: jsonargparse


def test_cli_fit_passes_the_fill_to_every_cell_and_the_model(tmp_path):
    from torchrr.persist import load_model
    from torchrr.recording import Recording
    from torchrr.rig import QuarterCar
    from torchrr.signals import aprbs

    fs, sensors = 50.0, ("sprung_acc", "spring_defl")
    rig = QuarterCar(sensors=sensors, fs=fs)
    files = []
    for name, duration, seed in (("train", 20.0, 0), ("val", 10.0, 1)):
        u = aprbs(duration, fs, seed=seed)
        for suffix, rec in (
            (".drv", Recording(u, fs, ("z_R",))),
            (".rsp", Recording(rig(u), fs, sensors)),
        ):
            io.save(tmp_path / f"{name}{suffix}", rec)
        files += [f"--{name}-drive", str(tmp_path / f"{name}.drv")]
        files += [f"--{name}-response", str(tmp_path / f"{name}.rsp")]
    rig_arg = json.dumps({"class_path": "torchrr.rig.QuarterCar", "init_args": {"fs": fs}})
    out = tmp_path / "model.pt"
    args = [*files, "--rig", rig_arg, "--window-sizes", "[50]", "--merges", "[middle]"]
    args += ["--out", str(out), "--report", str(tmp_path / "grid.csv"), "--quiet", "true"]
    assert main(["fit", *args, "--fill", "edge"]) == 0
    model, meta = load_model(out)
    assert model.spec.fill == "edge" and meta["best"]["fill"] == "edge"
    assert ",edge," in (tmp_path / "grid.csv").read_text()
    u_hat = model(io.load(tmp_path / "val.rsp").data)
    assert bool((u_hat[..., :24] != 0).all())  # no drive step to zero before the first block
    with pytest.raises(SystemExit):  # refused by the parser, before any fit
        main(["fit", *args, "--fill", "nearest", "--overwrite", "true"])


def test_selection_on_the_identified_rig_agrees_with_the_true_rig():
    import torchrr
    from torchrr.rig import QuarterCar, QuarterCarParams
    from torchrr.signals import add_noise, aprbs, pad
    from torchrr.sysid import identify

    fs = 50.0
    rig = QuarterCar(QuarterCarParams().linear(), sensors=("sprung_acc", "spring_defl"), fs=fs)
    g = torch.Generator().manual_seed(5)
    u_id = torch.randn(1, 1, 4000, dtype=torch.float64, generator=g) * 0.01
    fir = identify(u_id, add_noise(rig(u_id), 1.0, seed=1), n_taps=150, delay=2, fs=fs)
    (u_tr, _), (u_val, m_val) = (
        pad(aprbs(d, fs, seed=s), 1.0, fs) for d, s in ((26.3, 0), (15.9, 1))
    )
    z_tr, z_val = add_noise(rig(u_tr), 1.0, seed=2), add_noise(rig(u_val), 1.0, seed=3)
    sizes = [25, 50, 75, 100, 125, 150]
    chosen = {}
    for name, scorer in (("true", rig), ("identified", fir)):
        found = torchrr.grid_search(
            scorer,
            train=(u_tr, z_tr),
            val=(u_val, z_val),
            val_mask=m_val,
            window_sizes=sizes,
            regressors=["ridge"],
            refit=False,
            verbose=False,
        )
        chosen[name] = found.best["window_size"]
    step = sizes[1] - sizes[0]
    assert abs(chosen["true"] - chosen["identified"]) <= step, chosen


def test_iterate_corrects_by_least_squares_on_the_identified_rig(tmp_path, monkeypatch):
    """The tutorial's lab, then ``iterate --rig-model``: the FIR rig identified from the
    lab's run is the model of the model-based correction."""
    monkeypatch.chdir(tmp_path)
    cmds = commands()
    for cmd in cmds[:3]:  # record, identify, fit
        if cmd[0] == "torchrr":
            assert main(cmd[1:]) == 0, cmd
        else:
            subprocess.run([sys.executable, str(ROOT / cmd[1]), *cmd[2:]], check=True)
    iterate_cmd = next(c for c in cmds if c[:2] == ["torchrr", "iterate"])
    args = iterate_cmd[1:]
    out = args.index("--out") + 1
    args[out] = "lab/road_model_based.drv"
    history = args.index("--history") + 1
    args[history] = "lab/history_model_based.md"
    args += ["--rig-model", "lab/rig.pt", "--model-steps", "5", "--max-iter", "2"]
    assert main(args) == 0
    rows = (tmp_path / "lab" / "history_model_based.md").read_text().splitlines()
    errors = [float(r.split("|")[4]) for r in rows if r.startswith("| ") and r[2].isdigit()]
    assert len(errors) == 3 and min(errors[1:]) < errors[0]  # the start, two corrections
    assert main([*args[:-2], "--rig-model", "nothing.pt"]) != 0
