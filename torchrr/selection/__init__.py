"""Cross-validation scored through the rig (dissertation sections 4.2-4.4).

Every candidate is judged by its **output** error (:mod:`torchrr.scoring`). The outer loop
runs over window configurations and regressors (Fig. 4.2); the inner loop runs over the
regularisation path of one decomposition (Fig. 4.3). The search is built from small steps:
:func:`expand_candidates` and :func:`check_search` (everything knowable is checked before the
first fit), :func:`score_candidate`, :func:`choose` and :func:`refit_best`, the one refit that
:func:`grid_search` and the experiments share. A drive that makes the rig diverge scores
``inf``; any other exception from the rig follows ``error_score`` (scikit-learn's
convention), so that one rig fault does not lose the table. Given an executor,
:func:`grid_search` runs one work unit per window configuration (:func:`score_unit`) on it
and reassembles the table in the serial order.
"""

from torchrr.selection.cells import CandidateOutcome, score_candidate, score_search, score_unit
from torchrr.selection.errors import RefitRankWarning, RigErrorWarning, SkippedCellsWarning
from torchrr.selection.plan import (
    DEFAULT_GRIDS,
    Candidate,
    SearchData,
    check_grid_spec,
    check_search,
    expand_candidates,
    plan_search,
    regressor_templates,
    regularisation_grid,
    search_data,
    template_for,
)
from torchrr.selection.results import GridSearchResult, choose, flat_rows, refit_best, rows_to_csv
from torchrr.selection.search import grid_search

__all__ = [
    "DEFAULT_GRIDS",
    "Candidate",
    "CandidateOutcome",
    "GridSearchResult",
    "RefitRankWarning",
    "RigErrorWarning",
    "SearchData",
    "SkippedCellsWarning",
    "check_grid_spec",
    "check_search",
    "choose",
    "expand_candidates",
    "flat_rows",
    "grid_search",
    "plan_search",
    "refit_best",
    "regressor_templates",
    "regularisation_grid",
    "rows_to_csv",
    "score_candidate",
    "score_search",
    "score_unit",
    "search_data",
    "template_for",
]
