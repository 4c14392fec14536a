"""The single judge: drives through the rig, responses scored by MFFE (eq. 4.2).

Every candidate is judged by its **output** error: its reconstructed drive goes through the
rig, and the rig's response is scored against the measured response with MFFE. The search
(:mod:`torchrr.selection`), the final evaluation and the Lightning validation all score here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.functional import constant_channels, mffe
from torchrr.reconstruct import check_pairs

__all__ = ["channel_names", "check_scorable", "evaluate", "score_drives", "simulate"]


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
) -> tuple[Tensor, Tensor, Tensor]:
    """Run candidate drives through the rig and score drives and responses (eq. 4.2).

    Simulate, then MFFE against the targets on the masked samples, averaged over the
    recordings. Candidates whose drive is not finite (a map whose weights became NaN) are
    not simulated, and they and candidates whose simulation diverged score ``inf``. A
    target channel that is constant over the scored samples has no MFFE (see
    :func:`~torchrr.functional.mffe`): it scores NaN in the recordings where it is
    constant, the mean over recordings skips those, and every other channel is scored as
    usual (a search checks its cost sensors first, :func:`check_scorable`).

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
    _checks.check_batch(z, "z")
    batch_size = _checks.check_int(batch_size, "batch_size", minimum=1)
    lead, (b, q, m), o = u_hat.shape[:-3], u_hat.shape[-3:], z.shape[1]
    flat = u_hat.reshape(-1, q, m)
    finite = torch.isfinite(flat).flatten(1).all(1)
    z_hat = _simulate_finite(rig, flat, finite, o, batch_size)
    reps = flat.shape[0] // b
    # A drive that made the rig diverge scores inf instead of failing the whole grid.
    ok = (torch.isfinite(z_hat).flatten(1).all(1) & finite)[:, None, None]
    zero = torch.zeros((), dtype=flat.dtype, device=flat.device)
    z_ok, u_ok = torch.where(ok, z_hat, zero), torch.where(ok, flat, zero)
    out_err = mffe(z.expand(reps, *z.shape).reshape(-1, o, m), z_ok, mask, undefined="nan")
    in_err = mffe(u.expand(reps, *u.shape).reshape(-1, q, m), u_ok, mask, undefined="nan")
    out_err = out_err.masked_fill(~ok[:, :, 0], math.inf)
    in_err = in_err.masked_fill(~ok[:, :, 0], math.inf)
    return (
        in_err.reshape(*lead, b, q).nanmean(-2),
        out_err.reshape(*lead, b, o).nanmean(-2),
        z_hat.reshape(*lead, b, o, m),
    )


def _simulate_finite(rig: Any, u: Tensor, finite: Tensor, o: int, batch_size: int) -> Tensor:
    """Responses to the finite drives; NaN for the others, which never reach the rig."""
    if bool(finite.all()):
        return simulate(rig, u, batch_size=batch_size)
    z_hat = u.new_full((u.shape[0], o, u.shape[-1]), math.nan)
    if bool(finite.any()):
        z_hat[finite] = simulate(rig, u[finite], batch_size=batch_size)
    return z_hat


def check_scorable(
    z: Tensor, sensors: Sequence[str], cost: Sequence[str], mask: Tensor | None = None
) -> None:
    """Check that every cost sensor has an MFFE: it is not constant in any target recording.

    A constant target (a sensor that reads a constant, a recording of an all-zero drive)
    has no MFFE (eq. 4.2 divides by its centred sum). Sensors outside the cost may be
    constant: they score NaN and do not affect the choice.

    Raises:
        ValueError: naming the cost sensors that are constant and the recordings.

    Shape:
        - z: ``(B, o, m)``; mask: ``(m,)``.
    """
    const = constant_channels(z, mask)
    bad = [s for s in cost if bool(const[:, list(sensors).index(s)].any())]
    if bad:
        recs = {s: torch.nonzero(const[:, list(sensors).index(s)]).flatten().tolist() for s in bad}
        raise ValueError(
            f"The cost sensor(s) {bad} are constant over the scored samples of the target "
            f"recording(s) {recs}, so their MFFE is undefined. Choose other cost sensors "
            "(cost=...) or targets in which they vary."
        )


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
    batch_size: int = 16,
) -> dict[str, Any]:
    """Reconstruct ``u`` from ``z``, run it through ``rig`` and score both with MFFE.

    Args:
        rig: any rig of the protocol.
        model: a reconstructor ``(B, o, m) -> (B, q, m)``.
        u: target drives.
        z: target responses.
        mask: bool, True on the scored samples.
        batch_size: drives simulated per rig call.

    Returns:
        ``{"input": {channel: MFFE}, "output": {sensor: MFFE}, "u_hat": ..., "z_hat": ...}``;
        MFFE values are means over the batch, in percent. A reconstructed drive that is not
        finite (a map whose weights became NaN) or makes the rig diverge scores ``inf``; a
        channel whose target is constant scores NaN (see :func:`score_drives`).

    Shape:
        - u: ``(B, q, m)`` target drives; z: ``(B, o, m)`` target responses.
        - mask: ``(m,)`` bool.
        - u_hat: ``(B, q, m)``; z_hat: ``(B, o, m)``.
    """
    _checks.check_signal(u, "u", channels=rig.n_inputs)
    _checks.check_signal(z, "z", channels=len(rig.sensors))
    _checks.check_batch(z, "z")
    check_pairs(list(u.unbind(0)), list(z.unbind(0)))
    with torch.no_grad():
        u_hat = model(z)
    if u_hat.shape != u.shape:
        raise ValueError(
            f"The model reconstructed drives of shape {tuple(u_hat.shape)} but u has shape "
            f"{tuple(u.shape)}; the model must map (B, o, m) responses to (B, q, m) drives."
        )
    in_err, out_err, z_hat = score_drives(rig, u_hat, u, z, mask=mask, batch_size=batch_size)
    return {
        "input": dict(zip(channel_names(in_err.numel()), map(float, in_err))),
        "output": {s: float(v) for s, v in zip(rig.sensors, out_err)},
        "u_hat": u_hat,
        "z_hat": z_hat,
    }
