"""torchrr: response reconstruction for durability testing, in PyTorch.

Find the rig drive ``u`` that makes a test rig reproduce measured responses ``z``: a
direct-inverse map fitted on sliding windows, merged by AntiDiagonal Averaging (ADA), and
cross-validated by the **output** MFFE after the reconstructed drive has gone through the rig.

Subpackages, from the bottom up: :mod:`torchrr.functional`, :mod:`torchrr.nn`,
:mod:`torchrr.rig`, :mod:`torchrr.signals`, :mod:`torchrr.reconstruct` (the one pipeline,
with the map protocol of :mod:`torchrr.maps`), :mod:`torchrr.scoring`,
:mod:`torchrr.selection`, :mod:`torchrr.priors`, the lab workflow
(:mod:`torchrr.limits`, :mod:`torchrr.iterate`, :mod:`torchrr.refine`,
:mod:`torchrr.metrics`), and :mod:`torchrr.lightning` (imported on
demand, so that ``import torchrr`` does not import Lightning).
"""

from torchrr import functional, nn, rig, signals
from torchrr.functional import WindowSpec
from torchrr.limits import DriveLimits, LimitedRig
from torchrr.metrics import compare
from torchrr.params import clone
from torchrr.reconstruct import ReconstructionPath, ResampledReconstructor, ResponseReconstructor
from torchrr.scoring import evaluate, score_drives, simulate
from torchrr.selection import GridSearchResult, grid_search

__version__ = "0.1.0"

__all__ = [
    "DriveLimits",
    "GridSearchResult",
    "LimitedRig",
    "ReconstructionPath",
    "ResampledReconstructor",
    "ResponseReconstructor",
    "WindowSpec",
    "clone",
    "compare",
    "evaluate",
    "functional",
    "grid_search",
    "nn",
    "rig",
    "score_drives",
    "signals",
    "simulate",
]
