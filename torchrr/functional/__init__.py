"""Pure tensor functions with no state: windowing, merging, scaling and error measures.

All state (a :class:`WindowSpec`, fitted means) is passed in explicitly; the modules of
:mod:`torchrr.nn` hold it and delegate here.
"""

from torchrr.functional.ada_fir import ada_fir_taps, ada_path_fir, ada_path_fir_is_cheaper
from torchrr.functional.gram import WindowMoments, window_moments
from torchrr.functional.lowrank import ada_lowrank, ada_path, window_scores
from torchrr.functional.metrics import constant_channels, mffe
from torchrr.functional.psd_eigh import gram_eigh
from torchrr.functional.scaling import zscore, zscore_inverse, zscore_stats
from torchrr.functional.spec import EDGE, TARGETS, WindowSpec
from torchrr.functional.window_qr import (
    TriangularFactor,
    stacked_triangular_factor,
    window_triangular_factor,
)
from torchrr.functional.windows import (
    MERGE_METHODS,
    block_columns,
    coverage,
    fill_edges,
    merge,
    merge_block_columns,
    n_windows,
    unfold,
    unfold_centre,
    window_pairs,
)

__all__ = [
    "EDGE",
    "MERGE_METHODS",
    "TARGETS",
    "TriangularFactor",
    "WindowMoments",
    "WindowSpec",
    "ada_fir_taps",
    "ada_lowrank",
    "ada_path",
    "ada_path_fir",
    "ada_path_fir_is_cheaper",
    "block_columns",
    "constant_channels",
    "coverage",
    "fill_edges",
    "gram_eigh",
    "merge",
    "merge_block_columns",
    "mffe",
    "n_windows",
    "stacked_triangular_factor",
    "unfold",
    "unfold_centre",
    "window_moments",
    "window_pairs",
    "window_scores",
    "window_triangular_factor",
    "zscore",
    "zscore_inverse",
    "zscore_stats",
]
