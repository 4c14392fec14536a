"""The single judge: drives through the rig, responses scored by MFFE (eq. 4.2).

Every candidate is judged by its **output** error: its reconstructed drive goes through the
rig, and the rig's response is scored against the measured response with MFFE. The search
(:mod:`torchrr.selection`), the final evaluation and the Lightning validation all score here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.functional import constant_channels, mffe
from torchrr.limits import DriveLimits
from torchrr.reconstruct import check_pairs
from torchrr.rig import RigDivergedError

__all__ = ["RigFault", "channel_names", "check_scorable", "evaluate", "score_drives", "simulate"]


@dataclass(frozen=True)
class RigFault:
    """A drive on which the rig raised an exception other than :class:`RigDivergedError`.

    Attributes:
        index: the drive's index in the ``(N, q, m)`` drives given to :func:`simulate`.
        error: the exception the rig raised.
    """

    index: int
    error: Exception


def simulate(
    rig: Any, u: Tensor, *, batch_size: int = 16, faults: list[RigFault] | None = None
) -> Tensor:
    """Run drives through a rig in batches; diverged drives give NaN responses.

    A drive that makes the rig diverge (it raises :class:`~torchrr.rig.RigDivergedError`)
    gets a NaN response, and so does a drive that is not finite, which is never sent to the
    rig. A batch whose rig call raises is retried one drive at a time, so that one bad drive
    does not discard its neighbours (and a fault that does not repeat is recovered). Any
    other exception is a fault of the rig: it propagates when ``faults`` is ``None``;
    otherwise the drive gets a NaN response and a :class:`RigFault` is appended to
    ``faults``.

    Args:
        rig: any rig of the protocol.
        u: the drives.
        batch_size: drives per rig call.
        faults: a list that collects the rig faults instead of raising them.

    Shape:
        ``(N, q, m) -> (N, o, m)``.
    """
    outs: list[Tensor | None] = []
    with torch.no_grad():
        for start in range(0, u.shape[0], batch_size):
            outs += _simulate_chunk(rig, u[start : start + batch_size], start, faults)
    done = next((z for z in outs if z is not None), None)
    dtype = u.dtype if done is None else done.dtype
    nan = torch.full((1, len(rig.sensors), u.shape[-1]), math.nan, dtype=dtype, device=u.device)
    return torch.cat([nan if z is None else z for z in outs], 0)


def _simulate_chunk(
    rig: Any, chunk: Tensor, start: int, faults: list[RigFault] | None
) -> list[Tensor | None]:
    """Responses ``(1, o, m)`` per drive of one batch; ``None`` where there is none."""
    finite = torch.isfinite(chunk).flatten(1).all(1).tolist()
    idx = [i for i, ok in enumerate(finite) if ok]
    out: list[Tensor | None] = [None] * len(finite)
    if not idx:
        return out
    sub = chunk if len(idx) == len(finite) else chunk[idx]
    try:
        z = rig(sub)
    except RigDivergedError:
        pass
    except Exception as err:
        if faults is None:
            raise
        if len(idx) == 1:
            faults.append(RigFault(start + idx[0], err))
    else:
        for k, i in enumerate(idx):
            out[i] = z[k : k + 1]
        return out
    if len(idx) > 1:  # retry one drive at a time
        for i in idx:
            out[i] = _simulate_one(rig, chunk[i : i + 1], start + i, faults)
    return out


def _simulate_one(rig: Any, u: Tensor, index: int, faults: list[RigFault] | None) -> Tensor | None:
    try:
        return rig(u)
    except RigDivergedError:
        return None
    except Exception as err:
        if faults is None:
            raise
        faults.append(RigFault(index, err))
        return None


def score_drives(
    rig: Any,
    u_hat: Tensor,
    u: Tensor,
    z: Tensor,
    *,
    mask: Tensor | None = None,
    batch_size: int = 16,
    faults: list[RigFault] | None = None,
    limits: DriveLimits | None = None,
) -> tuple[Tensor, Tensor, Tensor]:
    """Run candidate drives through the rig and score drives and responses (eq. 4.2).

    Simulate (:func:`simulate`), then MFFE against the targets on the masked samples,
    averaged over the recordings. A candidate scores ``inf`` when one of its drives is not
    finite (a map whose weights became NaN; such a drive never reaches the rig) or made the
    rig diverge (the rig raised :class:`~torchrr.rig.RigDivergedError` or returned a
    non-finite response). Any other exception from the rig propagates, unless ``faults``
    collects it (then that drive scores ``inf`` too, and the caller decides what the fault
    means). A target channel that is constant over the scored samples has no MFFE (see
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
        faults: a list that collects the rig's faults (indices into the flattened
            ``(prod(G) * B)`` drives) instead of raising them.
        limits: drive limits (:class:`~torchrr.limits.DriveLimits`): every drive is limited
            by their policy before it is played, and scored as played; a refused drive is
            not played and scores ``inf``. ``None``: no limits.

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
    if limits is not None:
        flat, _ = limits.enforce_each(flat, rig.fs)  # refused drives come back as NaN
    finite = torch.isfinite(flat).flatten(1).all(1)
    z_hat = simulate(rig, flat, batch_size=batch_size, faults=faults)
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
    limits: DriveLimits | None = None,
) -> dict[str, Any]:
    """Reconstruct ``u`` from ``z``, run it through ``rig`` and score both with MFFE.

    A reconstruction that makes the rig diverge (see :func:`score_drives`) scores ``inf``;
    any other exception from the rig propagates, since a single evaluation has no other
    candidate to fall back on.

    Args:
        rig: any rig of the protocol.
        model: a reconstructor ``(B, o, m) -> (B, q, m)``.
        u: target drives.
        z: target responses.
        mask: bool, True on the scored samples.
        batch_size: drives simulated per rig call.
        limits: drive limits checked (and enforced by their policy) before the drive is
            played; the result then has ``"limits"``, a
            :class:`~torchrr.limits.LimitAction` per recording, and ``"u_played"``, the
            drives the rig received (``NaN`` where refused); ``"u_hat"`` stays the model's.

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
    in_err, out_err, z_hat = score_drives(
        rig, u_hat, u, z, mask=mask, batch_size=batch_size, limits=limits
    )
    out = {
        "input": dict(zip(channel_names(in_err.numel()), map(float, in_err))),
        "output": {s: float(v) for s, v in zip(rig.sensors, out_err)},
        "u_hat": u_hat,
        "z_hat": z_hat,
    }
    if limits is not None:
        out["u_played"], out["limits"] = limits.enforce_each(u_hat, rig.fs)
    return out
