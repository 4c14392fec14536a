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

The resolved config is saved as ``config.yaml`` in the trainer's ``log_dir`` (a logger's
fresh version folder, or ``trainer.default_root_dir``, by default the working folder, with
``logger: false``). It never replaces a file that ``torchrr-train`` did not write: its
first line marks the files it writes (:data:`CONFIG_MARKER`), and any other existing
``config.yaml`` there stops the run before training with a ``ValueError``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.cli import LightningArgumentParser, LightningCLI, SaveConfigCallback

from torchrr.lightning.data import WindowDataModule
from torchrr.lightning.module import ReconstructionModule

__all__ = ["CONFIG_MARKER", "ReconstructionCLI", "SaveOwnConfig", "build_cli", "main"]

#: The first line of every config file that ``torchrr-train`` writes.
CONFIG_MARKER = "# Written by torchrr-train: the resolved config of the last run saved here.\n"


def _written_by_us(path: Path) -> bool:
    try:
        with open(path) as f:
            return f.readline() == CONFIG_MARKER
    except (OSError, UnicodeDecodeError):
        return False


class SaveOwnConfig(SaveConfigCallback):
    """Save the resolved config into the trainer's ``log_dir``, never over a foreign file.

    Unlike Lightning's callback with ``overwrite=True``, an existing file is replaced only
    when its first line is :data:`CONFIG_MARKER`; otherwise ``setup`` raises ``ValueError``
    before anything is trained. The file is written atomically and follows the umask.
    """

    def setup(self, trainer: Any, pl_module: Any, stage: str) -> None:
        if self.already_saved:
            return
        path = Path(trainer.log_dir) / self.config_filename
        foreign = trainer.is_global_zero and path.exists() and not _written_by_us(path)
        if trainer.strategy.broadcast(foreign):
            raise ValueError(
                f"torchrr-train saves the run's config as {str(path)!r}, which exists and was "
                "not written by torchrr-train; refusing to replace it. Move that file, or "
                "choose another folder with --trainer.default_root_dir=DIR or a logger (each "
                "run of a logger gets a fresh version folder)."
            )
        if trainer.is_global_zero:
            text = CONFIG_MARKER + self.parser.dump(self.config, skip_none=False)
            _write_atomically(path, text)
            self.save_config(trainer, pl_module, stage)
            self.already_saved = True
        self.already_saved = trainer.strategy.broadcast(self.already_saved)


def _write_atomically(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
        save_config_callback=SaveOwnConfig,
        args=args,
        run=run,
    )


def main(args: list[str] | None = None) -> None:
    """The ``torchrr-train`` console script."""
    build_cli(args)


if __name__ == "__main__":
    main()
