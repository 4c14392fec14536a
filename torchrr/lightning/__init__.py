"""Lightning workflow for trained (neural) maps, with the rig-scored validation of
:mod:`torchrr.selection` (dissertation chapter 8).

- :class:`WindowDataModule`: training windows or segments, full validation/test signals,
  scalers fitted on the training windows only.
- :class:`ReconstructionModule`: the reconstruction pipeline around any ``nn.Module`` map,
  trained on the ``"input"`` or ``"response"`` loss, or fitted in closed form.
- :func:`torchrr.lightning.cli.main`: the ``torchrr-train`` LightningCLI entry point.

This is the only part of torchrr that imports Lightning.
"""

from torchrr.lightning.data import WindowDataModule, simulate_split
from torchrr.lightning.module import LOSSES, ReconstructionModule

__all__ = ["LOSSES", "ReconstructionModule", "WindowDataModule", "simulate_split"]
