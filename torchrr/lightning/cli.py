"""``torchrr-train``: the LightningCLI entry point for reconstruction maps.

Usage::

    torchrr-train fit --config configs/nn_mlp.yaml
    torchrr-train fit --config configs/nn_mlp.yaml --trainer.max_epochs=5 --data.window_size=80
    torchrr-train validate --config configs/nn_mlp.yaml --ckpt_path runs/.../best.ckpt
    torchrr-train test --config configs/nn_mlp.yaml --ckpt_path best

The model is :class:`~torchrr.lightning.ReconstructionModule`, whose ``map`` is any
``nn.Module`` given by ``class_path`` / ``init_args``; the data are a
:class:`~torchrr.lightning.WindowDataModule`. ``data.window_size`` is linked to
``model.window_size`` and, when the map's class takes one, to the map's ``window_size``.
Seeds are fixed by ``seed_everything`` (default 0). A ``ModelCheckpoint`` (``checkpoint.*``
options) keeps the best ``val_mffe``; it loads with ``weights_only=True``
(``--weights_only=true`` on validate/test), since every saved hyper-parameter is a plain
value and the map and the rig are left out of them.
"""

from __future__ import annotations

from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.cli import LightningArgumentParser, LightningCLI

from torchrr.lightning.data import WindowDataModule
from torchrr.lightning.module import ReconstructionModule

__all__ = ["ReconstructionCLI", "build_cli", "main"]


class ReconstructionCLI(LightningCLI):
    """LightningCLI with the window size linked and best-``val_mffe`` checkpointing."""

    def add_arguments_to_parser(self, parser: LightningArgumentParser) -> None:
        parser.link_arguments("data.window_size", "model.window_size")
        # Skipped by jsonargparse for maps without the argument (the closed-form regressors).
        parser.link_arguments("data.window_size", "model.map.init_args.window_size")
        parser.add_lightning_class_args(ModelCheckpoint, "checkpoint")
        parser.set_defaults(
            {
                "checkpoint.monitor": "val_mffe",
                "checkpoint.mode": "min",
                "checkpoint.save_top_k": 1,
                "checkpoint.filename": "best-{epoch}",
            }
        )


def build_cli(args: list[str] | None = None, *, run: bool = True) -> ReconstructionCLI:
    """Parse ``args`` (default ``sys.argv[1:]``), instantiate, and run the subcommand."""
    return ReconstructionCLI(
        ReconstructionModule,
        WindowDataModule,
        seed_everything_default=0,
        save_config_kwargs={"overwrite": True},
        args=args,
        run=run,
    )


def main(args: list[str] | None = None) -> None:
    """The ``torchrr-train`` console script."""
    build_cli(args)


if __name__ == "__main__":
    main()
