"""The single judge: drives through the rig, responses scored by MFFE (eq. 4.2).

Every candidate is judged by its **output** error: its reconstructed drive goes through the
rig, and the rig's response is scored against the measured response with MFFE. The search
(:mod:`torchrr.selection`), the final evaluation and the Lightning validation all score here.
"""

from __future__ import annotations

import math
from typing import Any

import torch
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.functional import mffe
from torchrr.limits import DriveLimits
from torchrr.reconstruct import check_pairs

__all__ = ["channel_names", "evaluate", "score_drives", "simulate"]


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


def score_drives(
    rig: Any,
    u_hat: Tensor,
    u: Tensor,
    z: Tensor,
    *,
    mask: Tensor | None = None,
    batch_size: int = 16,
    limits: DriveLimits | None = None,
) -> tuple[Tensor, Tensor, Tensor]:
    """Run candidate drives through the rig and score drives and responses (eq. 4.2).

    Simulate, then MFFE against the targets on the masked samples, averaged over the
    recordings. Candidates whose simulation diverged score ``inf``. With ``limits``, every
    drive is limited by its policy before it is played (and scored as played); a refused
    drive is not played and scores ``inf``.

    Args:
        rig: any rig of the protocol.
        u_hat: candidate drives, one set of ``B`` recordings per leading index.
        u: target drives.
        z: target responses.
        mask: bool ``(m,)``, True on the scored samples.
        batch_size: drives simulated per rig call.
        limits: drive limits (:class:`~torchrr.limits.DriveLimits`), or ``None``.

    Returns:
        ``(input_mffe, output_mffe, z_hat)``.

    Shape:
        - u_hat: ``(*G, B, q, m)``; u: ``(B, q, m)``; z: ``(B, o, m)``.
        - input_mffe: ``(*G, q)``; output_mffe: ``(*G, o)``; z_hat: ``(*G, B, o, m)``.
    """
    lead, (b, q, m), o = u_hat.shape[:-3], u_hat.shape[-3:], z.shape[1]
    flat = u_hat.reshape(-1, q, m)
    if limits is None:
        z_hat = simulate(rig, flat, batch_size=batch_size)
    else:
        flat, _ = limits.enforce_each(flat, rig.fs)
        z_hat = _simulate_played(rig, flat, batch_size)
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


def _simulate_played(rig: Any, flat: Tensor, batch_size: int) -> Tensor:
    """Simulate the finite drives only; refused (NaN) drives get NaN responses."""
    played = torch.isfinite(flat).flatten(1).all(1)
    z_hat = torch.full(
        (flat.shape[0], len(rig.sensors), flat.shape[-1]),
        math.nan,
        dtype=flat.dtype,
        device=flat.device,
    )
    if bool(played.any()):
        z_hat[played] = simulate(rig, flat[played], batch_size=batch_size).to(flat.dtype)
    return z_hat


def channel_names(q: int) -> list[str]:
    """Names of the drive channels in result tables: ``u``, or ``u0, u1, ...``."""
    return ["u"] if q == 1 else [f"u{j}" for j in range(q)]


def evaluate(
    rig: Any,
    model: nn.Module,
    u: Tensor,
    z: Tensor,
    *,
    mask: Tensor | None = None,
    limits: DriveLimits | None = None,
) -> dict[str, Any]:
    """Reconstruct ``u`` from ``z``, run it through ``rig`` and score both with MFFE.

    Args:
        rig: any rig of the protocol.
        model: a reconstructor ``(B, o, m) -> (B, q, m)``.
        u: target drives.
        z: target responses.
        mask: bool, True on the scored samples.
        limits: drive limits checked (and enforced by their policy) before the drive is
            played; the result then has ``"limits"``, a
            :class:`~torchrr.limits.LimitAction` per recording.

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
    check_pairs(list(u.unbind(0)), list(z.unbind(0)))
    with torch.no_grad():
        u_hat = model(z)
    if u_hat.shape != u.shape:
        raise ValueError(
            f"The model reconstructed drives of shape {tuple(u_hat.shape)} but u has shape "
            f"{tuple(u.shape)}; the model must map (B, o, m) responses to (B, q, m) drives."
        )
    in_err, out_err, z_hat = score_drives(rig, u_hat, u, z, mask=mask, limits=limits)
    out = {
        "input": dict(zip(channel_names(in_err.numel()), map(float, in_err))),
        "output": {s: float(v) for s, v in zip(rig.sensors, out_err)},
        "u_hat": u_hat,
        "z_hat": z_hat,
    }
    if limits is not None:
        out["limits"] = limits.enforce_each(u_hat, rig.fs)[1]
    return out
