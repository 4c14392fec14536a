"""Pure tensor functions with no state: windowing, merging, scaling and error measures.

All state (window size, stride, fitted means) is passed in explicitly; the modules of
:mod:`torchrr.nn` hold it and delegate here.
"""

from torchrr.functional.lowrank import ada_lowrank, window_scores
from torchrr.functional.metrics import mffe
from torchrr.functional.scaling import zscore, zscore_inverse, zscore_stats
from torchrr.functional.windows import (
    MERGE_METHODS,
    coverage,
    merge,
    n_windows,
    unfold,
    unfold_centre,
)

__all__ = [
    "MERGE_METHODS",
    "ada_lowrank",
    "coverage",
    "merge",
    "mffe",
    "n_windows",
    "unfold",
    "unfold_centre",
    "window_scores",
    "zscore",
    "zscore_inverse",
    "zscore_stats",
]
