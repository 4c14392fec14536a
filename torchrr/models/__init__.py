"""Trainable maps from response windows to drive windows (dissertation chapter 8).

Each map is a plain ``nn.Module`` from ``(..., o*s)`` to ``(..., q*s)``, so it can stand
anywhere a closed-form regressor does: inside :class:`torchrr.ResponseReconstructor`-style
pipelines, in :class:`torchrr.lightning.ReconstructionModule`, or in a user's own
``nn.Sequential(Window(s), map, ADA(s))``. Nothing here imports Lightning.
"""

from torchrr.models.maps import MLP, TemporalConvMap

__all__ = ["MLP", "TemporalConvMap"]
