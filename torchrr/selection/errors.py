"""The warnings a search issues."""

from __future__ import annotations

__all__ = ["RefitRankWarning", "RigErrorWarning", "SkippedCellsWarning"]


class SkippedCellsWarning(UserWarning):
    """Explicit latent-grid values above a configuration's rank were skipped."""


class RigErrorWarning(UserWarning):
    """The rig raised on a grid cell's validation drive; the cell scored ``error_score``.

    Issued by :func:`grid_search` for any exception from the rig other than
    :class:`~torchrr.rig.RigDivergedError` (a lost connection, a bug in a user's rig), once
    per cell, naming the exception and the cell.
    """


class RefitRankWarning(UserWarning):
    """The refit data offer fewer latent variables than the chosen cell; the refit clamps.

    See :func:`refit_best`.
    """
