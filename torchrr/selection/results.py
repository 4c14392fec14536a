"""What a search returns, how its best cell is chosen, and the one refit (section 4.4.3)."""

from __future__ import annotations

import csv
import io
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from torch import Tensor, nn

from torchrr.nn.regressors import LatentRankError
from torchrr.params import clone
from torchrr.reconstruct import (
    ResponseReconstructor,
    resolve_regressor,
    with_rate,
)
from torchrr.selection.errors import RefitRankWarning

__all__ = ["GridSearchResult", "choose", "flat_rows", "refit_best", "rows_to_csv"]


@dataclass
class GridSearchResult:
    """What :func:`grid_search` found.

    Attributes:
        best: the winning cell: window_size, stride, merge, regressor, regularisation (name
            and value), val_mffe per sensor, cost.
        table: one row per grid cell with the validation output MFFE per sensor, the
            validation input MFFE, the cost, the latent variables available
            (``max_components``) and ``rig_error``: ``None``, or the exception the rig raised
            on the cell's drives as ``"Type: message"`` (the cell scored ``error_score``).
        model: the final model refit on training + validation (section 4.4.3), or ``None``.
        timings: wall seconds per stage (summed over the workers, with an executor).
        sensors: the rig's sensor names.
        cost: the sensors whose mean MFFE is minimised.
    """

    best: dict[str, Any]
    table: list[dict[str, Any]]
    model: nn.Module | None
    timings: dict[str, float]
    sensors: tuple[str, ...]
    cost: tuple[str, ...]
    extra: dict[str, Any] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        """Flat rows (per-sensor MFFE as ``val_<sensor>`` columns) for CSV or DataFrames."""
        return flat_rows(self.table)

    def to_csv(self) -> str:
        """The table as CSV text."""
        return rows_to_csv(self.rows())


def flat_rows(table: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Table rows with the per-sensor and per-channel MFFE as ``val_<name>`` columns."""
    flat = []
    for row in table:
        r = {k: v for k, v in row.items() if k not in ("val_mffe", "val_input_mffe")}
        r.update({f"val_{s}": v for s, v in row["val_mffe"].items()})
        r.update({f"val_{c}": v for c, v in row["val_input_mffe"].items()})
        flat.append(r)
    return flat


def rows_to_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV text of flat rows (the columns of the first row)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def choose(table: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The row of lowest cost; refuses an empty table or one where every cell scored inf.

    The error for an all-``inf`` table says which cells the drive limits refused (their
    ``limits``), on which the rig raised (their ``rig_error``) and whether it diverged on
    the rest.
    """
    if not table:
        raise ValueError(
            "No grid cell could be evaluated: every explicit latent_grid value exceeds the "
            "latent variables available for these window sizes."
        )
    best = dict(min(table, key=lambda r: r["cost"]))
    if not math.isfinite(best["cost"]):
        faulted = [r["rig_error"] for r in table if r.get("rig_error")]
        refused = sum(r.get("limits") == "refused" for r in table)
        causes = []
        if refused:
            causes.append(
                f"the drive limits refused the validation drives of {refused} cell(s) (their "
                "'limits' column; relax the limits or use policy 'scale' or 'clip')"
            )
        if faulted:
            causes.append(
                f"the rig raised on {len(faulted)} cell(s) (last: {faulted[-1]}; see the "
                "RigErrorWarning messages)"
            )
        if not causes:
            raise RuntimeError("Every candidate's validation drive made the rig diverge.")
        rest = sum(r.get("limits") != "refused" and not r.get("rig_error") for r in table)
        tail = f", and the validation drives of the other {rest} made it diverge" if rest else ""
        raise RuntimeError(f"Every grid cell scored inf: {'; '.join(causes)}{tail}.")
    return best


def refit_best(
    best: Mapping[str, Any],
    regressor: Any,
    u: Sequence[Tensor],
    z: Sequence[Tensor],
    *,
    fs_rig: float,
    fs_model: float | None = None,
) -> nn.Module:
    """The final model (section 4.4.3): the chosen cell fitted on the given recordings.

    A latent count chosen on the training windows can exceed the numerical rank of the
    refit windows, because the rank cutoff ``s_max * max(n, p) * eps``
    (:func:`~torchrr.nn.regressors.base.matrix_rank_tol`) grows with the number of windows
    ``n``. The refit then **clamps** ``n_components`` to the rank of the refit data, with a
    :class:`RefitRankWarning`, instead of failing after a successful search; the fitted
    regressor's ``n_components`` says what was used.

    Args:
        best: the chosen row (window_size, stride, merge, fill, regularisation, value; a
            row without ``fill``, from an earlier table, fills with 0).
        regressor: the candidate's unfitted template (its other hyper-parameters are kept),
            or a regressor class or name.
        u: drive recordings ``(B_i, q, m_i)`` at the rig rate.
        z: response recordings ``(B_i, o, m_i)`` at the rig rate.
        fs_rig: the rig's rate in Hz.
        fs_model: the model's rate, when lower (then the model resamples, section 6.1.1).

    Returns:
        A fitted :class:`~torchrr.ResponseReconstructor`, or a
        :class:`~torchrr.reconstruct.ResampledReconstructor` around one.
    """
    name = best.get("regularisation")
    value = best.get("value")
    try:
        return _refit(best, regressor, name, value, u, z, fs_rig, fs_model)
    except LatentRankError as err:
        if name != "n_components":
            raise
        warnings.warn(
            f"The chosen n_components={value} exceeds the {err.bound} latent variables of the "
            "refit data (the numerical-rank cutoff s_max * max(n, p) * eps grows with the "
            f"number of windows); the final model uses n_components={err.bound}.",
            RefitRankWarning,
            stacklevel=2,
        )
        return _refit(best, regressor, name, err.bound, u, z, fs_rig, fs_model)


def _refit(
    best: Mapping[str, Any],
    regressor: Any,
    name: str | None,
    value: Any,
    u: Sequence[Tensor],
    z: Sequence[Tensor],
    fs_rig: float,
    fs_model: float | None,
) -> nn.Module:
    reg = clone(resolve_regressor(regressor))
    if name is not None:
        reg.set_params(**{name: value})
    kw = {"stride": best["stride"], "merge": best["merge"], "fill": best.get("fill", 0.0)}
    rec = ResponseReconstructor(best["window_size"], reg, **kw)
    return with_rate(rec, fs_rig, fs_model).fit(list(u), list(z))
