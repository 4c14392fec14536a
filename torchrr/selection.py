"""Cross-validation scored through the rig (dissertation sections 4.2-4.4).

Every candidate is judged by its **output** error: its reconstructed validation drive goes
through the rig, and the rig's response is scored against the measured validation response
with MFFE (eq. 4.2). The outer loop runs over window configurations (Fig. 4.2); the inner loop
runs over the regularisation path of one decomposition (Fig. 4.3).
"""

from __future__ import annotations

import csv
import io
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor, nn
from tqdm.auto import tqdm

from torchrr import _checks
from torchrr.functional import mffe
from torchrr.reconstruct import (
    ReconstructionPath,
    ResponseReconstructor,
    as_recordings,
    check_pairs,
    resolve_regressor,
    resolve_stride,
)
from torchrr.rig import check_rig
from torchrr.signals import resample


class SkippedCellsWarning(UserWarning):
    """Explicit latent-grid values above a configuration's rank were skipped."""


#: Cost sensors of section 5.1, in order of preference.
_DEFAULT_COST = ("spring_defl", "sprung_disp")


def default_cost(sensors: Sequence[str]) -> tuple[str, ...]:
    """The dissertation's cost sensor (section 5.1), or every sensor of a foreign rig.

    Spring deflection where it is measured, else the sprung-mass displacement; rigs that
    measure neither are scored by the mean over all their sensors.
    """
    for name in _DEFAULT_COST:
        if name in sensors:
            return (name,)
    return tuple(sensors)


def simulate(rig: Any, u: Tensor, *, batch_size: int = 16) -> Tensor:
    """Run drives through a rig in batches; diverged drives give NaN responses.

    A batch whose simulation fails is retried one drive at a time, so that one unstable
    candidate does not discard its neighbours.

    Shape:
        ``(N, q, m) -> (N, o, m)``.
    """
    outs = []
    with torch.no_grad():
        for start in range(0, u.shape[0], batch_size):
            chunk = u[start : start + batch_size]
            try:
                outs.append(rig(chunk))
            except RuntimeError:
                outs.append(torch.cat([_simulate_one(rig, c[None]) for c in chunk], 0))
    return torch.cat(outs, 0)


def _simulate_one(rig: Any, u: Tensor) -> Tensor:
    try:
        return rig(u)
    except RuntimeError:
        return torch.full(
            (1, len(rig.sensors), u.shape[-1]), math.nan, dtype=u.dtype, device=u.device
        )


def to_rig_rate(u: Tensor, fs_model: float, fs_rig: float, length: int) -> Tensor:
    """Upsample drives from the model rate to the rig rate, to exactly ``length`` samples."""
    if fs_model == fs_rig:
        return u
    shape = u.shape
    up = resample(u.reshape(-1, shape[-2], shape[-1]), fs_model, fs_rig)
    if up.shape[-1] >= length:
        up = up[..., :length]
    else:
        up = torch.cat([up, up[..., -1:].expand(*up.shape[:-1], length - up.shape[-1])], -1)
    return up.reshape(*shape[:-1], length)


class ResampledReconstructor(nn.Module):
    """Model at a lower rate than the rig runs at (section 6.1.1).

    Responses at the rig rate are downsampled (anti-aliased) to ``fs_model``, reconstructed,
    and the drive is upsampled back to the rig rate, with the input's length.

    Shape:
        ``(B, o, m) -> (B, q, m)`` at the rig rate.
    """

    def __init__(self, reconstructor: nn.Module, *, fs_rig: float, fs_model: float) -> None:
        super().__init__()
        self.reconstructor = reconstructor
        self.fs_rig = _checks.check_fs(fs_rig, "fs_rig")
        self.fs_model = _checks.check_fs(fs_model, "fs_model")

    def extra_repr(self) -> str:
        return f"fs_rig={self.fs_rig}, fs_model={self.fs_model}"

    def forward(self, z: Tensor) -> Tensor:
        _checks.check_signal(z, "z")
        z_model = resample(z, self.fs_rig, self.fs_model)
        return to_rig_rate(self.reconstructor(z_model), self.fs_model, self.fs_rig, z.shape[-1])


def score_drives(
    rig: Any,
    u_hat: Tensor,
    u: Tensor,
    z: Tensor,
    *,
    mask: Tensor | None = None,
    batch_size: int = 16,
) -> tuple[Tensor, Tensor, Tensor]:
    """Run candidate drives through the rig and score drives and responses (eq. 4.2).

    The one scoring path shared by :func:`grid_search`, :func:`evaluate` and the Lightning
    validation: simulate, then MFFE against the targets on the masked samples, averaged over
    the recordings. Candidates whose simulation diverged score ``inf``.

    Args:
        rig: any rig of the protocol.
        u_hat: candidate drives, one set of ``B`` recordings per leading index.
        u: target drives.
        z: target responses.
        mask: bool ``(m,)``, True on the scored samples.
        batch_size: drives simulated per rig call.

    Returns:
        ``(input_mffe, output_mffe, z_hat)``.

    Shape:
        - u_hat: ``(*G, B, q, m)``; u: ``(B, q, m)``; z: ``(B, o, m)``.
        - input_mffe: ``(*G, q)``; output_mffe: ``(*G, o)``; z_hat: ``(*G, B, o, m)``.
    """
    lead, (b, q, m), o = u_hat.shape[:-3], u_hat.shape[-3:], z.shape[1]
    flat = u_hat.reshape(-1, q, m)
    z_hat = simulate(rig, flat, batch_size=batch_size)
    reps = flat.shape[0] // b
    # A drive that made the rig diverge scores inf instead of failing the whole grid.
    ok = torch.isfinite(z_hat).flatten(1).all(1) & torch.isfinite(flat).flatten(1).all(1)
    bad = ~ok[:, None]
    out_err = mffe(z.expand(reps, *z.shape).reshape(-1, o, m), z_hat.nan_to_num(0.0), mask)
    in_err = mffe(u.expand(reps, *u.shape).reshape(-1, q, m), flat.nan_to_num(0.0), mask)
    out_err = out_err.masked_fill(bad, math.inf)
    in_err = in_err.masked_fill(bad, math.inf)
    return (
        in_err.reshape(*lead, b, q).mean(-2),
        out_err.reshape(*lead, b, o).mean(-2),
        z_hat.reshape(*lead, b, o, m),
    )


def evaluate(
    rig: Any, model: nn.Module, u: Tensor, z: Tensor, *, mask: Tensor | None = None
) -> dict[str, Any]:
    """Reconstruct ``u`` from ``z``, run it through ``rig`` and score both with MFFE.

    Returns:
        ``{"input": {channel: MFFE}, "output": {sensor: MFFE}, "u_hat": ..., "z_hat": ...}``;
        MFFE values are means over the batch, in percent.

    Shape:
        - u: ``(B, q, m)`` target drives; z: ``(B, o, m)`` target responses.
        - mask: ``(m,)`` bool.
        - u_hat: ``(B, q, m)``; z_hat: ``(B, o, m)``.
    """
    _checks.check_signal(u, "u", channels=rig.n_inputs)
    _checks.check_signal(z, "z", channels=len(rig.sensors))
    check_pairs(list(z.unbind(0)), list(u.unbind(0)))
    with torch.no_grad():
        u_hat = model(z)
    if u_hat.shape != u.shape:
        raise ValueError(
            f"The model reconstructed drives of shape {tuple(u_hat.shape)} but u has shape "
            f"{tuple(u.shape)}; the model must map (B, o, m) responses to (B, q, m) drives."
        )
    in_err, out_err, z_hat = score_drives(rig, u_hat, u, z, mask=mask)
    return {
        "input": {f"u{j}" if in_err.numel() > 1 else "u": float(v) for j, v in enumerate(in_err)},
        "output": {s: float(v) for s, v in zip(rig.sensors, out_err)},
        "u_hat": u_hat,
        "z_hat": z_hat,
    }


@dataclass
class GridSearchResult:
    """What :func:`grid_search` found.

    Attributes:
        best: the winning cell: window_size, stride, merge, regressor, regularisation (name
            and value), val_mffe per sensor, cost.
        table: one row per grid cell with the validation output MFFE per sensor, the
            validation input MFFE, the cost and the latent variables available (``max_components``).
        model: the final model refit on training + validation (section 4.4.3), or ``None``.
        timings: wall seconds per stage.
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
        flat = []
        for row in self.table:
            r = {k: v for k, v in row.items() if k not in ("val_mffe", "val_input_mffe")}
            r.update({f"val_{s}": v for s, v in row["val_mffe"].items()})
            r.update({f"val_{c}": v for c, v in row["val_input_mffe"].items()})
            flat.append(r)
        return flat

    def to_csv(self) -> str:
        """The table as CSV text."""
        rows = self.rows()
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
        return buf.getvalue()


def _resolve_grid(path: ReconstructionPath, spec: Any, kind: str) -> list[Any]:
    if isinstance(spec, str):
        expected = "eq5.1" if kind == "n_components" else "dissertation"
        if spec != expected:
            raise ValueError(
                f"{'latent_grid' if kind == 'n_components' else 'alpha_grid'} must be "
                f"{expected!r} or an explicit sequence, got {spec!r}."
            )
        return path.default_grid()
    grid = list(spec)
    if not grid:
        raise ValueError(
            "An explicit regularisation grid must not be empty; give at least one value."
        )
    if kind == "n_components":
        values = [_checks.check_int(v, "latent_grid value", minimum=1) for v in grid]
        # Cells above this configuration's rank do not exist; they are skipped, not clipped.
        kept = [v for v in values if v <= path.max_components]
        if len(kept) < len(values):
            warnings.warn(
                f"latent_grid values {[v for v in values if v > path.max_components]} exceed "
                f"the {path.max_components} latent variables available for window "
                f"{path.window_size} (stride {path.stride}); those cells are skipped.",
                SkippedCellsWarning,
                stacklevel=3,
            )
        return kept
    return [_checks.check_positive(v, "alpha_grid value", allow_zero=True) for v in grid]


def grid_search(
    rig: Any,
    *,
    train: tuple[Any, Any],
    val: tuple[Tensor, Tensor],
    window_sizes: Sequence[int],
    strides: Sequence[int] = (1,),
    merges: Sequence[str] = ("ada",),
    regressors: Sequence[Any] = ("ridge",),
    cost: str | Sequence[str] | None = None,
    latent_grid: str | Sequence[int] = "eq5.1",
    alpha_grid: str | Sequence[float] = "dissertation",
    val_mask: Tensor | None = None,
    fs_model: float | None = None,
    rig_batch: int = 16,
    refit: bool = True,
    verbose: bool = True,
    decomposition: str | None = None,
) -> GridSearchResult:
    """Choose window, merge, regressor and regularisation by validation output MFFE.

    Args:
        rig: any rig of the protocol (``fs``, ``n_inputs``, ``sensors``, callable
            ``(B, q, m) -> (B, o, m)``).
        train: ``(u, z)`` training drives ``(B, q, m)`` and responses ``(B, o, m)``, or
            sequences of recordings; windows never straddle two recordings.
        val: ``(u, z)`` validation recordings, held out before windowing (section 4.2).
        window_sizes: window lengths in samples (at ``fs_model`` when it is given).
        strides: strides to try; merge ``"none"`` always uses stride = window size.
        merges: merge methods to try.
        regressors: regressor classes or lower-case names (``"pcr"``, ``"ridge"``, ...).
        cost: sensor name(s) whose mean validation MFFE is minimised; default as section 5.1.
        latent_grid: ``"eq5.1"`` or explicit latent-variable counts.
        alpha_grid: ``"dissertation"`` (30 log-spaced values in ``[s_min 1e-5, s_max]``,
            section 7.1) or explicit ridge constants.
        val_mask: bool ``(m,)``, True on the scored validation samples (dead time excluded).
        fs_model: model at this rate (section 6.1.1); drives are upsampled to ``rig.fs``
            and scored at the rig rate.
        rig_batch: drives simulated per rig call.
        refit: refit the best cell on training + validation (section 4.4.3).
        verbose: show a progress bar.
        decomposition: ``"svd"`` or ``"gram"`` for the PCR and Ridge paths (see
            :class:`~torchrr.reconstruct.ReconstructionPath`); ``None``: their default.

    Returns:
        A :class:`GridSearchResult`.

    Shape:
        - train: ``u`` ``(B, q, m)`` and ``z`` ``(B, o, m)``, or sequences of ``(B_i, ., m_i)``.
        - val: ``u`` ``(B_v, q, m_v)`` and ``z`` ``(B_v, o, m_v)``; val_mask ``(m_v,)``.
    """
    t_start = time.perf_counter()
    u_tr, z_tr = as_recordings(train[0], "train u"), as_recordings(train[1], "train z")
    check_pairs(z_tr, u_tr, "train z", "train u")
    u_val, z_val = val
    _checks.check_signal(u_val, "val u")
    _checks.check_signal(z_val, "val z")
    check_pairs(list(z_val.unbind(0)), list(u_val.unbind(0)), "val z", "val u")
    q, o = u_tr[0].shape[0], z_tr[0].shape[0]
    if u_val.shape[1] != q or z_val.shape[1] != o:
        raise ValueError(
            f"Validation channels (q={u_val.shape[1]}, o={z_val.shape[1]}) differ from "
            f"training (q={q}, o={o})."
        )
    check_rig(rig, n_inputs=q)
    if len(rig.sensors) != o:
        raise ValueError(
            f"The rig measures {len(rig.sensors)} sensors {tuple(rig.sensors)} but the "
            f"responses have {o} channels."
        )
    sensors = tuple(rig.sensors)
    cost_sensors = (
        default_cost(sensors) if cost is None else (cost,) if isinstance(cost, str) else tuple(cost)
    )
    for s in cost_sensors:
        _checks.check_choice(s, "cost sensor", sensors)
    cost_idx = [sensors.index(s) for s in cost_sensors]
    for name, seq in (("window_sizes", window_sizes), ("strides", strides), ("merges", merges)):
        _checks.check_nonempty(list(seq), name)
    _checks.check_nonempty(list(regressors), "regressors")
    classes = [resolve_regressor(r) for r in regressors]
    m_val = z_val.shape[-1]
    if val_mask is not None:
        if val_mask.dtype != torch.bool or val_mask.shape != (m_val,):
            raise ValueError(
                f"val_mask must be a bool tensor of shape ({m_val},), got "
                f"{val_mask.dtype} {tuple(val_mask.shape)}."
            )

    fs_model = float(rig.fs) if fs_model is None else _checks.check_fs(fs_model, "fs_model")
    reduced = fs_model != float(rig.fs)
    if reduced:
        u_fit = [resample(r[None], rig.fs, fs_model)[0] for r in u_tr]
        z_fit = [resample(r[None], rig.fs, fs_model)[0] for r in z_tr]
        z_val_model = resample(z_val, rig.fs, fs_model)
    else:
        u_fit, z_fit, z_val_model = u_tr, z_tr, z_val
    m_model = z_val_model.shape[-1]
    largest = max(int(s) for s in window_sizes)
    if largest > m_model:
        raise ValueError(
            f"The validation set has {m_model} samples (at {fs_model} Hz) but the largest "
            f"window is {largest}; use shorter windows or a longer validation recording."
        )

    configs = []
    for size in window_sizes:
        size = _checks.check_int(size, "window size", minimum=1)
        for merge in merges:
            for stride in (size,) if merge == "none" else strides:
                for cls in classes:
                    target = getattr(cls, "target", "window")
                    eff_merge = "centre" if target == "centre" else merge
                    configs.append((size, resolve_stride(size, stride, eff_merge), eff_merge, cls))
    configs = list(dict.fromkeys(configs))  # "none" and FIR models repeat across strides/merges

    timings = {"fit_path": 0.0, "reconstruct": 0.0, "rig_and_score": 0.0, "refit": 0.0}
    table: list[dict[str, Any]] = []
    for size, stride, merge, cls in tqdm(configs, disable=not verbose, desc="grid_search"):
        t0 = time.perf_counter()
        path = ReconstructionPath(
            size,
            stride=stride,
            merge=merge,
            regressor=cls,
            decomposition=decomposition if cls.__name__ in ("PCR", "Ridge") else None,
        ).fit([r[None] for r in z_fit], [r[None] for r in u_fit])
        t1 = time.perf_counter()
        kind = cls.regularisation
        grid = _resolve_grid(path, latent_grid if kind == "n_components" else alpha_grid, kind)
        if not grid:
            continue
        u_hat = path.reconstruct_path(z_val_model, grid)
        if reduced:
            u_hat = to_rig_rate(u_hat, fs_model, float(rig.fs), m_val)
        t2 = time.perf_counter()
        in_err, out_err, _ = score_drives(
            rig, u_hat, u_val, z_val, mask=val_mask, batch_size=rig_batch
        )
        t3 = time.perf_counter()
        costs = out_err[:, cost_idx].mean(1)
        for g, value in enumerate(grid):
            c = float(costs[g])
            table.append(
                {
                    "window_size": size,
                    "stride": stride,
                    "merge": merge,
                    "regressor": cls.__name__,
                    "regularisation": kind,
                    "value": value,
                    "max_components": path.max_components,
                    "val_mffe": {s: float(out_err[g, i]) for i, s in enumerate(sensors)},
                    "val_input_mffe": {
                        (f"u{j}" if q > 1 else "u"): float(in_err[g, j]) for j in range(q)
                    },
                    "cost": c if math.isfinite(c) else math.inf,
                }
            )
        timings["fit_path"] += t1 - t0
        timings["reconstruct"] += t2 - t1
        timings["rig_and_score"] += t3 - t2

    if not table:
        raise ValueError(
            "No grid cell could be evaluated: every explicit latent_grid value exceeds the "
            "latent variables available for these window sizes."
        )
    best = dict(min(table, key=lambda r: r["cost"]))
    if not math.isfinite(best["cost"]):
        raise RuntimeError("Every candidate's validation drive made the rig diverge.")

    model = None
    if refit:
        t0 = time.perf_counter()
        cls = next(c for c in classes if c.__name__ == best["regressor"])
        extra: dict[str, Any] = {}
        if getattr(cls, "target", "window") == "centre":
            extra["channels"] = o
        if decomposition is not None and cls.__name__ in ("PCR", "Ridge"):
            extra["decomposition"] = decomposition
        z_all = z_fit + (list(z_val_model.unbind(0)))
        u_val_model = resample(u_val, rig.fs, fs_model) if reduced else u_val
        u_all = u_fit + list(u_val_model.unbind(0))
        model = ResponseReconstructor(
            best["window_size"],
            stride=best["stride"],
            merge=best["merge"],
            regressor=cls(**{best["regularisation"]: best["value"]}, **extra),
        ).fit([r[None] for r in z_all], [r[None] for r in u_all])
        if reduced:
            model = ResampledReconstructor(model, fs_rig=float(rig.fs), fs_model=fs_model)
        timings["refit"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    return GridSearchResult(
        best=best, table=table, model=model, timings=timings, sensors=sensors, cost=cost_sensors
    )
