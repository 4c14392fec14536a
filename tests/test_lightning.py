"""Lightning workflow: data module, training, response loss, checkpoints, CLI, errors."""

from __future__ import annotations

import lightning as L
import pytest
import torch
import yaml

from torchrr.lightning import ReconstructionModule, WindowDataModule
from torchrr.lightning.cli import build_cli
from torchrr.models import MLP, TemporalConvMap
from torchrr.nn.regressors import Ridge
from torchrr.reconstruct import ResponseReconstructor
from torchrr.rig import FunctionRig, QuarterCar
from torchrr.scoring import evaluate

FS, S = 50.0, 25


def _trainer(tmp_path=None, **kw) -> L.Trainer:
    opts = dict(
        accelerator="cpu",
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        enable_checkpointing=False,
        max_epochs=2,
    )
    if tmp_path is not None:
        opts["default_root_dir"] = tmp_path
    opts.update(kw)
    return L.Trainer(**opts)


@pytest.fixture(scope="module")
def rig():
    return QuarterCar(fs=FS)


@pytest.fixture(scope="module")
def sets(rig):
    from torchrr.lightning import simulate_split

    out = {}
    for name, spec in {
        "train": {"kind": "aprbs", "duration": 8.0, "seed": 0},
        "val": {"kind": "aprbs", "duration": 5.0, "seed": 1},
    }.items():
        out[name] = simulate_split(rig, spec, dead_time=0.5)
    return out


def _dm(rig, sets, **kw) -> WindowDataModule:
    (u, z, _), (uv, zv, mv) = sets["train"], sets["val"]
    return WindowDataModule(S, train=(u, z), val=(uv, zv), val_mask=mv, rig=rig, **kw)


def test_data_module_windows_and_scalers(rig, sets):
    dm = _dm(rig, sets, batch_size=32)
    dm.setup("fit")
    X, Y = dm.train_windows
    m = sets["train"][1].shape[-1]
    assert X.shape == (m - S + 1, 2 * S) and Y.shape == (m - S + 1, S)
    # The data module windows with the reconstructor's own function.
    rec = ResponseReconstructor(S, MLP(S, 2, 1))
    X_rec, Y_rec = rec.training_windows(sets["train"][0], sets["train"][1])
    assert torch.equal(X, X_rec) and torch.equal(Y, Y_rec)
    batch = next(iter(dm.train_dataloader()))
    assert batch["x"].shape == (32, 2 * S)
    val = next(iter(dm.val_dataloader()))
    assert val["z"].shape == sets["val"][1].shape and val["mask"].dtype == torch.bool


def test_fast_dev_run(rig, sets, tmp_path):
    model = ReconstructionModule(MLP(S, 2, 1, hidden=(16,)), S)
    before = [p.detach().clone() for p in model.parameters()]
    trainer = _trainer(tmp_path, fast_dev_run=True)
    trainer.fit(model, _dm(rig, sets))
    # One optimizer step and one rig-scored validation pass ran.
    assert trainer.global_step == 1
    assert any(not torch.equal(a, b) for a, b in zip(before, model.parameters()))
    assert torch.isfinite(trainer.callback_metrics["val_mffe"])


def test_two_epoch_training_logs_val_mffe(rig, sets):
    model = ReconstructionModule(MLP(S, 2, 1, hidden=(32,)), S, lr=3e-3)
    trainer = _trainer()
    trainer.fit(model, _dm(rig, sets, batch_size=64))
    metrics = trainer.callback_metrics
    assert {"val_mffe", "val_mffe/sprung_acc", "val_mffe/spring_defl", "train_loss"} <= set(metrics)
    # Default cost sensor (section 5.1) is the spring deflection.
    assert float(metrics["val_mffe"]) == float(metrics["val_mffe/spring_defl"])
    assert torch.isfinite(metrics["val_mffe"])


def test_validation_is_the_selection_code_path(rig, sets):
    # A closed-form Ridge trained through the LightningModule scores exactly as the same
    # Ridge fitted directly in a ResponseReconstructor and scored by torchrr.evaluate.
    (u, z, _), (uv, zv, mv) = sets["train"], sets["val"]
    model = ReconstructionModule(Ridge(alpha=1.0), S)
    trainer = _trainer(max_epochs=1, limit_train_batches=1)
    trainer.fit(model, _dm(rig, sets))
    rec = ResponseReconstructor(S, Ridge(alpha=1.0)).fit(u, z)
    ref = evaluate(rig, rec, uv, zv, mask=mv)["output"]
    for s, v in ref.items():
        assert float(trainer.callback_metrics[f"val_mffe/{s}"]) == v
    assert torch.equal(model.reconstructor.map.coef_, rec.map.coef_)


def test_trained_mlp_is_a_plain_reconstructor(rig, sets, tmp_path):
    import io

    from torchrr import ResampledReconstructor, clone

    (u, z, _), (uv, zv, mv) = sets["train"], sets["val"]
    rec = ResponseReconstructor(S, MLP(S, 2, 1, hidden=(16,)))
    model = ReconstructionModule(reconstructor=rec, lr=3e-3)
    trainer = _trainer(tmp_path, max_epochs=1)
    trainer.fit(model, _dm(rig, sets, batch_size=64))
    assert model.reconstructor is rec  # trained in place
    out = evaluate(rig, rec, uv, zv, mask=mv)["output"]
    assert float(trainer.callback_metrics["val_mffe/spring_defl"]) == out["spring_defl"]
    # Saved and reloaded weights_only into a fresh object: identical drives.
    buf = io.BytesIO()
    torch.save(rec.state_dict(), buf)
    buf.seek(0)
    fresh = ResponseReconstructor(S, MLP(S, 2, 1, hidden=(16,)))
    fresh.load_state_dict(torch.load(buf, weights_only=True))
    assert torch.equal(fresh(zv), rec(zv))
    # Composes like any reconstructor; clone gives an unfitted copy with the same params.
    twice = ResampledReconstructor(rec, fs_rig=FS, fs_model=FS)
    assert torch.equal(twice(zv), rec(zv))
    copy = clone(rec)
    assert copy.get_params(deep=True)["map__hidden"] == (16,)
    with pytest.raises(RuntimeError, match="fit_scalers"):
        copy(zv)
    with pytest.raises(TypeError, match="fit_scalers"):
        copy.fit(u, z)


def test_response_loss_reaches_the_map_through_the_rig(rig, sets):
    dm = _dm(rig, sets, segment=100, segment_hop=25, batch_size=4)
    dm.setup("fit")
    model = ReconstructionModule(
        TemporalConvMap(S, 2, 1, channels=4, layers=2), S, loss="response", burn_in=25
    )
    trainer = _trainer(max_steps=1)
    trainer.fit(model, dm)  # runs setup checks and one optimizer step through the rig
    model.zero_grad()
    batch = next(iter(dm.train_dataloader()))
    loss = model._response_loss(batch)
    loss.backward()
    grads = [p.grad for p in model.map.parameters()]
    assert all(g is not None for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0


def test_response_loss_refuses_non_differentiable_rig(rig, sets):
    frig = FunctionRig(lambda u: rig(u), fs=FS, n_inputs=1, sensors=rig.sensors)
    model = ReconstructionModule(MLP(S, 2, 1, hidden=(8,)), S, loss="response")
    with pytest.raises(TypeError, match="differentiable=False.*loss='input'"):
        _trainer(fast_dev_run=True).fit(model, _dm(frig, sets, segment=100))


def test_response_loss_needs_segments(rig, sets):
    model = ReconstructionModule(MLP(S, 2, 1, hidden=(8,)), S, loss="response")
    with pytest.raises(ValueError, match="segment="):
        _trainer(fast_dev_run=True).fit(model, _dm(rig, sets))


def test_bad_arguments():
    with pytest.raises(ValueError, match="valid names are: input, response"):
        ReconstructionModule(MLP(S, 2, 1), S, loss="output")
    with pytest.raises(ValueError, match="needs a trainable map"):
        ReconstructionModule(Ridge(alpha=1.0), S, loss="response")
    with pytest.raises(ValueError, match="needs training data"):
        WindowDataModule(S)


def test_checkpoint_reload_reproduces_val_mffe(rig, sets, tmp_path):
    from lightning.pytorch.callbacks import ModelCheckpoint

    ckpt = ModelCheckpoint(dirpath=tmp_path, monitor="val_mffe", mode="min")
    model = ReconstructionModule(MLP(S, 2, 1, hidden=(16,)), S, lr=3e-3)
    trainer = _trainer(tmp_path, max_epochs=2, enable_checkpointing=True, callbacks=[ckpt])
    trainer.fit(model, _dm(rig, sets, batch_size=64))
    best = float(ckpt.best_model_score)
    # weights_only: every saved hyper-parameter is a plain value.
    raw = torch.load(ckpt.best_model_path, weights_only=True)
    assert "map" not in raw["hyper_parameters"]
    fresh = ReconstructionModule.load_from_checkpoint(
        ckpt.best_model_path, map=MLP(S, 2, 1, hidden=(16,)), rig=rig, weights_only=True
    )
    out = _trainer().validate(fresh, _dm(rig, sets), verbose=False)[0]
    assert out["val_mffe"] == best


def test_cli_fit_and_validate_from_checkpoint(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    config = yaml.safe_load(open(_repo("configs/nn_mlp.yaml")))
    config["trainer"].update(
        max_epochs=2,
        enable_progress_bar=False,
        enable_model_summary=False,
        logger={
            "class_path": "lightning.pytorch.loggers.CSVLogger",
            "init_args": {"save_dir": str(tmp_path)},
        },
    )
    config["model"]["map"]["init_args"]["hidden"] = [16]
    config["data"].update(
        window_size=S,
        train_signal={"kind": "aprbs", "duration": 6.0, "seed": 0},
        val_signal={"kind": "aprbs", "duration": 4.0, "seed": 1},
        test_signal={"kind": "aprbs", "duration": 4.0, "seed": 2},
        dead_time=0.5,
    )
    config["data"]["rig"]["init_args"]["fs"] = FS
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(config))
    cli = build_cli(["fit", "--config", str(path)])
    # The window size was linked into the model and the map.
    assert cli.model.window_size == S and cli.model.map.window_size == S
    best = cli.trainer.checkpoint_callback
    assert best.monitor == "val_mffe" and best.best_model_path
    cli2 = build_cli(
        [
            "validate",
            "--config",
            str(path),
            "--ckpt_path",
            best.best_model_path,
            "--weights_only",
            "true",
        ]
    )
    assert float(cli2.trainer.callback_metrics["val_mffe"]) == float(best.best_model_score)


def _repo(rel: str) -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parents[1] / rel)


def test_centre_target_maps_are_refused():
    from torchrr.nn import FIRRidge

    with pytest.raises(ValueError, match="window centres"):
        ReconstructionModule(FIRRidge(0.1), S)
