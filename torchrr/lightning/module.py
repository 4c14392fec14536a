"""``ReconstructionModule``: a reconstructor's map trained (or fitted) in Lightning, validated
through the rig."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import lightning as L
import torch
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.maps import is_closed_form
from torchrr.reconstruct import ResponseReconstructor
from torchrr.rig import check_cost
from torchrr.scoring import check_scorable, evaluate

__all__ = ["LOSSES", "ReconstructionModule"]

#: Training losses: ``"input"`` (drive windows) and ``"response"`` (through the rig).
LOSSES = ("input", "response")
_SCHEDULES = ("constant", "cosine")


class ReconstructionModule(L.LightningModule):
    """A reconstructor trained in Lightning: ``z (B, o, m) -> u_hat (B, q, m)``.

    The module holds a :class:`torchrr.ResponseReconstructor` (Fig. 4.4), the one pipeline
    of the library, and trains its ``map`` in place; it has no pipeline code of its own.
    Give it the reconstructor, or a ``map`` and ``window_size`` (and ``stride``, ``merge``,
    ``fill``) to build one. After training, ``module.reconstructor`` is saved, loaded,
    evaluated and composed exactly like a reconstructor fitted in closed form. Only the way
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
      fitted with the scalers by :meth:`~torchrr.ResponseReconstructor.fit` in
      :meth:`setup`, on the data module's training recordings. It takes no optimizer
      steps: ``configure_optimizers`` returns ``None`` (Lightning then steps a no-op
      optimizer and warns so) and ``training_step`` returns ``None`` (skipped, with a
      warning). One epoch with ``limit_train_batches=1`` fits, validates and checkpoints
      it; ``Trainer.validate(model, datamodule)`` without training works as well.

    Validation and test reconstruct each whole recording, merge, run the drive through the
    rig with :func:`torchrr.scoring.evaluate` (the scoring of
    :func:`torchrr.selection.grid_search`) and log ``<stage>_mffe/<sensor>``, the input MFFE
    ``<stage>_input_mffe`` and ``<stage>_mffe``, the mean over the ``cost`` sensors (section
    5.1 by default), which ``ModelCheckpoint`` and ``EarlyStopping`` monitor. A drive that
    makes the rig diverge scores ``inf`` (:class:`~torchrr.rig.RigDivergedError`, or a
    non-finite response), and so does a map whose weights became NaN: the run goes on and
    ``ModelCheckpoint`` keeps the best finite epoch. Any other exception from the rig is a
    fault of the rig and stops the run, as :func:`~torchrr.scoring.evaluate` re-raises it.
    A cost sensor whose validation target is constant has no MFFE and raises ``ValueError``.

    The scalers are fitted in :meth:`setup` by
    :meth:`~torchrr.ResponseReconstructor.fit_scalers` on the data module's training
    recordings (windowed by the same function), unless the reconstructor is already fitted;
    they are buffers, so a checkpoint carries them. The rig is not part of the state: it
    comes from ``rig=`` or the data module.

    Args:
        map: ``nn.Module`` from ``(..., o*s)`` to ``(..., q*s)``, when no ``reconstructor``
            is given.
        window_size: window length ``s`` in samples (linked to the data module's by the CLI).
        reconstructor: the pipeline whose map is trained; replaces ``map``, ``window_size``,
            ``stride``, ``merge`` and ``fill``.
        stride: window stride of the reconstruction.
        merge: merge method, one of :data:`torchrr.functional.MERGE_METHODS`; ``"ada"``.
        loss: ``"input"`` or ``"response"``.
        lr: AdamW learning rate.
        weight_decay: AdamW weight decay.
        schedule: learning-rate schedule, ``"constant"`` or ``"cosine"`` (over all steps).
        burn_in: leading samples of each training segment left out of the response loss.
        cost: sensor name(s) whose mean MFFE is ``<stage>_mffe``; default: the rig's
            ``default_cost`` (section 5.1 for the quarter car).
        rig: the rig that scores reconstructions; default: the data module's ``rig``.
        rig_batch: drives simulated per rig call during evaluation.
        fill: value of drive samples that no window covers, or ``"edge"``.

    Shape:
        - forward: ``(B, o, m) -> (B, q, m)``, in the dtype of the input.
    """

    def __init__(
        self,
        map: nn.Module | None = None,
        window_size: int | None = None,
        *,
        reconstructor: ResponseReconstructor | None = None,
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
        fill: float | str = 0.0,
    ) -> None:
        super().__init__()
        # Module objects stay out of the hyper-parameters so checkpoints load weights_only.
        self.save_hyperparameters(ignore=["map", "rig", "reconstructor"])
        self.reconstructor = _build_reconstructor(
            map, window_size, reconstructor, stride, merge, fill
        )
        spec = self.reconstructor.spec
        self.hparams.update(window_size=spec.size, stride=spec.stride, merge=spec.merge)
        self.loss_name = _checks.check_choice(loss, "loss", LOSSES)
        self.lr = _checks.check_positive(lr, "lr")
        self.weight_decay = _checks.check_positive(weight_decay, "weight_decay", allow_zero=True)
        self.schedule = _checks.check_choice(schedule, "schedule", _SCHEDULES)
        self.burn_in = _checks.check_int(burn_in, "burn_in", minimum=0)
        self.cost = cost
        self.rig_batch = _checks.check_int(rig_batch, "rig_batch", minimum=1)
        if spec.predicts_centre:
            raise ValueError(
                f"{type(self.map).__name__} predicts window centres (an FIR model); "
                "ReconstructionModule trains window maps. Use ResponseReconstructor or "
                "grid_search for FIR models."
            )
        self.closed_form = is_closed_form(self.map)
        if self.closed_form and loss == "response":
            raise ValueError(
                f"{type(self.map).__name__} is fitted in closed form on drive windows; the "
                "'response' loss needs a trainable map (e.g. torchrr.models.MLP)."
            )
        # Training-time scale of the response loss; the data module refits it, so not persistent.
        self.register_buffer("z_scale_", None, persistent=False)
        self._rig = rig  # a plain attribute: the rig is not saved with the map

    # ----------------------------------------------------------------------------- helpers
    @property
    def map(self) -> nn.Module:
        """The reconstructor's map, the module that training updates."""
        return self.reconstructor.map

    @property
    def window_size(self) -> int:
        """Window length ``s`` of the reconstructor."""
        return self.reconstructor.spec.size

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

    def forward(self, z: Tensor) -> Tensor:
        """Reconstruct drives with the reconstructor.

        Shape:
            ``(B, o, m) -> (B, q, m)``.
        """
        return self.reconstructor(z)

    # ------------------------------------------------------------------------------- setup
    def setup(self, stage: str) -> None:
        """Fit the scalers (and a closed-form map) on the data module's training recordings."""
        dm = getattr(self.trainer, "datamodule", None)
        recordings = getattr(dm, "train_recordings", None)
        fitted = self.reconstructor.x_scaler.mean_ is not None
        if recordings is None:
            if not fitted:
                raise RuntimeError(
                    "ReconstructionModule needs fitted scalers: train with a WindowDataModule, "
                    "pass a fitted reconstructor or load a checkpoint."
                )
            return
        if dm.window_size != self.window_size:
            raise ValueError(
                f"The data module windows {dm.window_size} samples but the model "
                f"{self.window_size}; link data.window_size to model.window_size."
            )
        rig = self._rig if self._rig is not None else getattr(dm, "rig", None)
        if rig is not None:
            check_cost(rig, self.cost)  # a wrong cost fails here, not after the first epoch
        if dm.z_scale is not None:
            self.z_scale_ = dm.z_scale.to(self.device).clone()
        if stage == "fit" and self.loss_name == "response":
            self._check_response_setup(dm)
        if not fitted:
            us, zs = ([r[None].to(self.device) for r in part] for part in recordings)
            if self.closed_form:
                self.reconstructor.fit(us, zs)
            else:
                self.reconstructor.fit_scalers(us, zs)

    def _check_response_setup(self, dm: Any) -> None:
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

    # ------------------------------------------------------------------------------- steps
    def _input_loss(self, batch: dict[str, Tensor]) -> Tensor:
        rec = self.reconstructor
        if "x" in batch:
            X, Y = batch["x"], batch["y"]
        else:  # segments: window them like the training windows
            X, Y = rec.training_windows(batch["u"], batch["z"])
        dtype = rec.x_scaler.mean_.dtype
        pred = self.map(rec.x_scaler(X.to(dtype)))
        return nn.functional.mse_loss(pred, rec.y_scaler(Y.to(dtype)))

    def _response_loss(self, batch: dict[str, Tensor]) -> Tensor:
        if "z" not in batch:
            raise ValueError(
                "The 'response' loss needs segment batches {'u', 'z'}; set "
                "WindowDataModule(segment=...)."
            )
        z = batch["z"]
        u_hat = self(z)
        if not bool(torch.isfinite(u_hat).all()):
            # The map predicts NaN/Inf (its weights diverged): a NaN loss, which Lightning
            # logs, instead of a NaN drive that the rig would refuse.
            return u_hat.sum()
        z_hat = self.rig(u_hat)
        scale = self.z_scale_.to(z.dtype)[None, :, None]
        err = (z_hat - z)[..., self.burn_in :] / scale
        return err.pow(2).mean()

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
        u, z, mask = batch["u"], batch["z"], batch.get("mask")
        cost = check_cost(self.rig, self.cost)
        check_scorable(z, self.rig.sensors, cost, mask)
        # Diverged candidates, and a map whose weights became NaN, score inf inside
        # evaluate, as they do in grid_search: the run goes on and checkpoints keep the
        # best finite epoch. A rig fault (any other exception) propagates.
        res = evaluate(self.rig, self.reconstructor, u, z, mask=mask, batch_size=self.rig_batch)
        out, inp = res["output"], sum(res["input"].values()) / len(res["input"])
        metrics = {f"{stage}_mffe/{s}": out[s] for s in self.rig.sensors}
        metrics[f"{stage}_input_mffe"] = inp
        metrics[f"{stage}_mffe"] = sum(out[s] for s in cost) / len(cost)
        for key, value in metrics.items():
            self.log(
                key,
                torch.tensor(value, dtype=torch.float64),
                batch_size=z.shape[0],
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


def _build_reconstructor(
    map: nn.Module | None,
    window_size: int | None,
    reconstructor: ResponseReconstructor | None,
    stride: int,
    merge: str,
    fill: float | str,
) -> ResponseReconstructor:
    """The given reconstructor, or one built from a map and its window settings."""
    if reconstructor is not None:
        if map is not None:
            raise ValueError("Give either reconstructor= or map= (with window_size), not both.")
        if not isinstance(reconstructor, ResponseReconstructor):
            raise TypeError(
                "reconstructor must be a ResponseReconstructor, got "
                f"{type(reconstructor).__name__}."
            )
        return reconstructor
    if map is None or window_size is None:
        raise ValueError(
            "ReconstructionModule needs reconstructor=ResponseReconstructor(...), or map= and "
            "window_size= to build one."
        )
    return ResponseReconstructor(window_size, map, stride=stride, merge=merge, fill=fill)
