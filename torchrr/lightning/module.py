"""``ReconstructionModule``: a map trained (or fitted) in Lightning, validated through the rig."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import lightning as L
import torch
from torch import Tensor, nn

from torchrr import _checks
from torchrr.nn import Merge, Standardize, Window
from torchrr.selection import default_cost, evaluate

__all__ = ["LOSSES", "ReconstructionModule"]

#: Training losses: ``"input"`` (drive windows) and ``"response"`` (through the rig).
LOSSES = ("input", "response")
_SCHEDULES = ("constant", "cosine")


def is_closed_form(map: nn.Module) -> bool:
    """True for maps with a closed-form ``fit(X, Y)`` (the regressors of torchrr.nn)."""
    return callable(getattr(map, "fit", None))


def _is_fitted(map: nn.Module) -> bool:
    names = getattr(map, "_fitted_buffers", None) or ("coef_",)
    return all(getattr(map, n, None) is not None for n in names)


class ReconstructionModule(L.LightningModule):
    """Reconstruction map in Lightning: ``z (B, o, m) -> u_hat (B, q, m)``.

    The pipeline is that of :class:`torchrr.ResponseReconstructor` (Fig. 4.4), built from the
    same layers: :class:`~torchrr.nn.Window` -> :class:`~torchrr.nn.Standardize` -> ``map``
    -> inverse ``Standardize`` -> :class:`~torchrr.nn.Merge` (ADA by default). Only the way
    the map is obtained differs:

    - a **trainable** map (e.g. :class:`torchrr.models.MLP`) is trained with AdamW on one of
      two losses:

      - ``"input"``: MSE between predicted and measured drive windows, both standardized.
        Use it with any rig, including a real one behind :class:`torchrr.rig.FunctionRig`:
        it needs recorded drives only. It targets the drive, which is not unique
        (section 2.3), so a low input loss does not guarantee a low output error.
      - ``"response"``: MSE of ``rig(merge(Y_hat))`` against the measured response, each
        channel divided by its training standard deviation. It targets what is scored, the
        response, and back-propagates through the simulated rig, so it needs a rig with
        ``differentiable = True`` (:class:`~torchrr.rig.QuarterCar`,
        :class:`~torchrr.rig.LinearRig`) and training *segments* (``segment=`` of
        :class:`WindowDataModule`). Each segment is simulated from rest, so its first
        ``burn_in`` samples, where the true state is not at rest, are left out of the loss.

    - a **closed-form** map (any module with ``fit(X, Y)``, e.g. ``torchrr.nn.Ridge``) is
      fitted on the standardized training windows in :meth:`setup`. It takes no optimizer
      steps: ``configure_optimizers`` returns ``None`` (Lightning then steps a no-op
      optimizer and warns so) and ``training_step`` returns ``None`` (skipped, with a
      warning). One epoch with ``limit_train_batches=1`` fits, validates and checkpoints
      it; ``Trainer.validate(model, datamodule)`` without training works as well.

    Validation and test reconstruct each whole recording, merge, run the drive through the
    rig with :func:`torchrr.selection.evaluate` (the code path of
    :func:`torchrr.selection.grid_search`) and log ``<stage>_mffe/<sensor>``, the input MFFE
    ``<stage>_input_mffe`` and ``<stage>_mffe``, the mean over the ``cost`` sensors (section
    5.1 by default), which ``ModelCheckpoint`` and ``EarlyStopping`` monitor. A drive that
    makes the rig diverge scores ``inf``.

    The scalers are fitted by the data module on the training windows and copied here in
    :meth:`setup`; they are buffers, so a checkpoint carries them. The rig is not part of
    the state: it comes from ``rig=`` or the data module.

    Args:
        map: ``nn.Module`` from ``(..., o*s)`` to ``(..., q*s)``.
        window_size: window length ``s`` in samples (linked to the data module's by the CLI).
        stride: window stride of the reconstruction.
        merge: merge method, one of :data:`torchrr.functional.MERGE_METHODS`; ``"ada"``.
        loss: ``"input"`` or ``"response"``.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        schedule: learning-rate schedule, ``"constant"`` or ``"cosine"`` (over all steps).
        burn_in: leading samples of each training segment left out of the response loss.
        cost: sensor name(s) whose mean MFFE is ``<stage>_mffe``; default as section 5.1.
        rig: the rig that scores reconstructions; default: the data module's ``rig``.
        rig_batch: drives simulated per rig call during evaluation.
        fill: value of drive samples that no window covers.

    Shape:
        - forward: ``(B, o, m) -> (B, q, m)``, in the dtype of the input.
    """

    def __init__(
        self,
        map: nn.Module,
        window_size: int,
        *,
        stride: int = 1,
        merge: str = "ada",
        loss: str = "input",
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        schedule: str = "constant",
        burn_in: int = 0,
        cost: str | Sequence[str] | None = None,
        rig: nn.Module | None = None,
        rig_batch: int = 16,
        fill: float = 0.0,
    ) -> None:
        super().__init__()
        # Module objects stay out of the hyper-parameters so checkpoints load weights_only.
        self.save_hyperparameters(ignore=["map", "rig"])
        if not isinstance(map, nn.Module):
            raise TypeError(f"map must be an nn.Module, got {type(map).__name__}.")
        self.window_size = _checks.check_int(window_size, "window_size", minimum=1)
        self.stride = _checks.check_int(stride, "stride", minimum=1)
        self.loss_name = _checks.check_choice(loss, "loss", LOSSES)
        self.lr = _checks.check_positive(lr, "lr")
        self.weight_decay = _checks.check_positive(weight_decay, "weight_decay", allow_zero=True)
        self.schedule = _checks.check_choice(schedule, "schedule", _SCHEDULES)
        self.burn_in = _checks.check_int(burn_in, "burn_in", minimum=0)
        self.cost = (cost,) if isinstance(cost, str) else None if cost is None else tuple(cost)
        self.rig_batch = _checks.check_int(rig_batch, "rig_batch", minimum=1)
        if getattr(map, "target", "window") == "centre":
            raise ValueError(
                f"{type(map).__name__} predicts window centres (an FIR model); "
                "ReconstructionModule trains window maps. Use ResponseReconstructor or "
                "grid_search for FIR models."
            )
        self.map = map
        self.closed_form = is_closed_form(map)
        if self.closed_form and loss == "response":
            raise ValueError(
                f"{type(map).__name__} is fitted in closed form on drive windows; the "
                "'response' loss needs a trainable map (e.g. torchrr.models.MLP)."
            )
        self.window = Window(self.window_size, self.stride)
        self.merger = Merge(merge, self.window_size, self.stride, fill=fill)
        self.x_scaler = Standardize()
        self.y_scaler = Standardize()
        # Training-time scale of the response loss; the data module refits it, so not persistent.
        self.register_buffer("z_scale_", None, persistent=False)
        self._rig = rig  # a plain attribute: the rig is not saved with the map

    # ----------------------------------------------------------------------------- helpers
    @property
    def rig(self) -> Any:
        """The rig that scores reconstructions (and that the response loss runs through)."""
        if self._rig is not None:
            return self._rig
        dm = getattr(self._trainer, "datamodule", None) if self._trainer is not None else None
        if dm is not None and getattr(dm, "rig", None) is not None:
            return dm.rig
        raise RuntimeError(
            "ReconstructionModule has no rig: pass rig=... or use a WindowDataModule with rig=."
        )

    def _work_dtype(self, fallback: torch.dtype) -> torch.dtype:
        # Trainable maps run in their parameters' dtype; closed-form ones in the data's.
        p = next(self.map.parameters(), None)
        return fallback if p is None else p.dtype

    def _sensors(self) -> tuple[str, ...]:
        return tuple(self.rig.sensors)

    def forward(self, z: Tensor) -> Tensor:
        """Reconstruct drives: window, standardize, map, unscale, merge.

        Shape:
            ``(B, o, m) -> (B, q, m)``.
        """
        _checks.check_signal(z, "z")
        dtype = self.x_scaler.mean_.dtype if self.x_scaler.mean_ is not None else z.dtype
        X = self.x_scaler(self.window(z.to(dtype)))
        Y = self.y_scaler.inverse(self.map(X))
        return self.merger(Y, length=z.shape[-1]).to(z.dtype)

    # ------------------------------------------------------------------------------- setup
    def setup(self, stage: str) -> None:
        """Copy the scalers from the data module and fit a closed-form map."""
        dm = getattr(self.trainer, "datamodule", None)
        if dm is None or getattr(dm, "x_scaler", None) is None or dm.x_scaler.mean_ is None:
            if self.x_scaler.mean_ is None:
                raise RuntimeError(
                    "ReconstructionModule needs fitted scalers: train with a WindowDataModule "
                    "or load a checkpoint."
                )
            return
        if getattr(dm, "window_size", self.window_size) != self.window_size:
            raise ValueError(
                f"The data module windows {dm.window_size} samples but the model "
                f"{self.window_size}; link data.window_size to model.window_size."
            )
        dtype = self._work_dtype(dm.x_scaler.mean_.dtype)
        for name in ("x_scaler", "y_scaler"):
            src, dst = getattr(dm, name), getattr(self, name)
            dst.mean_ = src.mean_.to(dtype=dtype, device=self.device).clone()
            dst.std_ = src.std_.to(dtype=dtype, device=self.device).clone()
        self.z_scale_ = dm.z_scale.to(self.device).clone()
        if self.loss_name == "response" and stage == "fit":
            rig = self.rig
            if not getattr(rig, "differentiable", False):
                raise TypeError(
                    f"The 'response' loss back-propagates through the rig, but "
                    f"{type(rig).__name__} has differentiable=False. Use loss='input' for "
                    "rigs that torch cannot differentiate (a real rig, a FunctionRig), or a "
                    "differentiable simulated rig."
                )
            if getattr(dm, "segment", None) is None:
                raise ValueError(
                    "The 'response' loss merges neighbouring windows into a drive, so it needs "
                    "training segments: set WindowDataModule(segment=...) (samples)."
                )
            if self.burn_in >= dm.segment:
                raise ValueError(
                    f"burn_in={self.burn_in} leaves nothing of segment={dm.segment} to score; "
                    "use a longer segment or a shorter burn_in."
                )
        if self.closed_form and not _is_fitted(self.map):
            X, Y = dm.train_windows
            X = X.to(device=self.device, dtype=dtype)
            Y = Y.to(device=self.device, dtype=dtype)
            self.map.fit(self.x_scaler(X), self.y_scaler(Y))

    # ------------------------------------------------------------------------------- steps
    def _input_loss(self, batch: dict[str, Tensor]) -> Tensor:
        if "x" in batch:
            X, Y = batch["x"], batch["y"]
        else:  # segments: window them like the training windows
            X, Y = self.window(batch["z"]), self.window(batch["u"])
        dtype = self.x_scaler.mean_.dtype
        pred = self.map(self.x_scaler(X.to(dtype)))
        return nn.functional.mse_loss(pred, self.y_scaler(Y.to(dtype)))

    def _response_loss(self, batch: dict[str, Tensor]) -> Tensor:
        if "z" not in batch:
            raise ValueError(
                "The 'response' loss needs segment batches {'u', 'z'}; set "
                "WindowDataModule(segment=...)."
            )
        z = batch["z"]
        z_hat = self.rig(self(z))
        scale = self.z_scale_.to(z.dtype)[None, :, None]
        err = (z_hat - z)[..., self.burn_in :] / scale
        return err.pow(2).mean()

    def _evaluate(self, batch: dict[str, Tensor]) -> tuple[dict[str, float], float]:
        u, z, mask = batch["u"], batch["z"], batch.get("mask")
        # Diverged candidates score inf inside evaluate, as they do in grid_search.
        res = evaluate(self.rig, self, u, z, mask=mask)
        return res["output"], sum(res["input"].values()) / len(res["input"])

    def _common_step(self, batch: dict[str, Tensor], stage: str) -> Tensor | None:
        if stage == "train":
            if self.closed_form:
                return None  # fitted in setup
            loss = (
                self._input_loss(batch) if self.loss_name == "input" else self._response_loss(batch)
            )
            n = next(iter(batch.values())).shape[0]
            self.log("train_loss", loss, on_step=False, on_epoch=True, prog_bar=True, batch_size=n)
            return loss
        out, inp = self._evaluate(batch)
        sensors = self._sensors()
        cost = self.cost if self.cost is not None else default_cost(sensors)
        for s in cost:
            _checks.check_choice(s, "cost sensor", sensors)
        n = batch["z"].shape[0]
        metrics = {f"{stage}_mffe/{s}": out[s] for s in sensors}
        metrics[f"{stage}_input_mffe"] = inp
        metrics[f"{stage}_mffe"] = sum(out[s] for s in cost) / len(cost)
        for key, value in metrics.items():
            self.log(
                key,
                torch.tensor(value, dtype=torch.float64),
                batch_size=n,
                prog_bar=key == f"{stage}_mffe",
                sync_dist=True,
            )
        return torch.tensor(metrics[f"{stage}_mffe"])

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor | None:
        return self._common_step(batch, "train")

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor | None:
        return self._common_step(batch, "val")

    def test_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor | None:
        return self._common_step(batch, "test")

    def predict_step(self, batch: Any, batch_idx: int) -> Tensor:
        return self(batch["z"] if isinstance(batch, dict) else batch)

    def configure_optimizers(self) -> Any:
        if self.closed_form:
            return None
        opt = torch.optim.AdamW(self.map.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        if self.schedule == "constant":
            return opt
        steps = max(1, int(self.trainer.estimated_stepping_batches))
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}
