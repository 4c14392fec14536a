"""Drive refinement through a differentiable rig: minimise the output error over the drive.

Where the rig is a differentiable model (the simulated :class:`~torchrr.rig.QuarterCar`
with its exact discrete adjoint, a :class:`~torchrr.rig.LinearRig`), the drive can be
optimised directly, starting from the reconstructed one:

    minimise  J(u) = mean over channels of  sum_t w_t (z_t - rig(u)_t)^2 / sum_t w_t z0_t^2

(each channel normalised by the energy of its mean-centred target ``z0`` on the scored
samples, so that sensors of different units weigh alike) by L-BFGS with a strong-Wolfe line
search. The drive is ``u = u_0 + w * delta`` with the correction window ``w`` of
:func:`torchrr.iterate.correction_window`; with limits, every evaluated drive is
``limits.scale_into(u)``, a differentiable scaling that always meets the bounds, so the rig
model never sees a drive outside them. A file-exchange lab rig has no gradients: use
:func:`torchrr.iterate.iterate` there, and this offline, on the model, before the test.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor

import torchrr._checks as _checks
from torchrr._correction import check_start, correction_window
from torchrr.functional import mffe
from torchrr.limits import DriveLimits
from torchrr.rig import check_rig

__all__ = ["RefineResult", "refine"]


@dataclass
class RefineResult:
    """What :func:`refine` found.

    Attributes:
        drive: the best drive evaluated ``(B, q, m)`` (within the limits, when given).
        response: the rig's response to it ``(B, o, m)``.
        mffe: its output MFFE [%] per sensor.
        history: per L-BFGS iteration, ``{"iteration", "objective", "evaluations",
            "seconds", <sensor>: MFFE}`` of the best drive so far.
        evaluations: rig evaluations (each a forward and a backward pass).
        seconds: wall time.
        reason: ``"target"``, ``"converged"`` or ``"max_iter"``.
    """

    drive: Tensor
    response: Tensor
    mffe: dict[str, float]
    history: list[dict[str, float]] = field(default_factory=list)
    evaluations: int = 0
    seconds: float = 0.0
    reason: str = "max_iter"

    @property
    def score(self) -> float:
        """The largest output MFFE over the sensors."""
        return max(self.mffe.values())


class _Objective:
    """The normalised squared output error, keeping the best drive evaluated."""

    def __init__(self, rig, z_target, mask, limits, u0, window, precondition) -> None:
        self.rig, self.z_target, self.mask, self.limits = rig, z_target, mask, limits
        self.u0, self.precondition = u0, precondition
        # The unknown is in units of each channel's RMS (of the drive, or of the target
        # response when preconditioned), so that its scale is one.
        ref = u0 if precondition is None else z_target
        scale = ref.square().mean(-1, keepdim=True).sqrt()
        self.scale = torch.where(scale > 0, scale, torch.ones_like(scale))
        self.window = window
        if precondition is not None:
            with torch.no_grad():
                self.p_target = precondition(z_target)
        w = torch.ones(z_target.shape[-1], dtype=z_target.dtype) if mask is None else mask
        self.w = w.to(z_target.dtype).to(z_target.device)
        centred = z_target - (z_target * self.w).sum(-1, keepdim=True) / self.w.sum()
        self.energy = (centred.square() * self.w).sum(-1)  # (B, o)
        if bool((self.energy == 0).any()):
            raise ValueError(
                "A target channel is constant over the scored samples; its normalised error "
                "is undefined. Drop the channel or score another region."
            )
        self.sensors = tuple(rig.sensors)
        self.evaluations = 0
        self.best: dict[str, Any] = {"score": math.inf}

    def drive(self, delta: Tensor) -> Tensor:
        step = self.scale * delta
        if self.precondition is not None:
            # A response-space step mapped by the inverse model: G R ~ I is well conditioned.
            step = self.precondition(self.z_target + step) - self.p_target
        u = self.u0 + self.window * step
        return u if self.limits is None else self.limits.scale_into(u, self.rig.fs)

    def __call__(self, delta: Tensor) -> Tensor:
        u = self.drive(delta)
        z = self.rig(u)
        self.evaluations += 1
        # In percent squared, the scale of an MFFE squared.
        loss = 1e4 * ((self.z_target - z).square() * self.w).sum(-1).div(self.energy).mean()
        self.last = loss.detach()
        with torch.no_grad():
            err = mffe(self.z_target, z.detach(), self.mask).mean(0)
            score = float(err.max())
            if math.isfinite(float(loss)) and score < self.best["score"]:
                self.best = {
                    "score": score,
                    "drive": u.detach().clone(),
                    "response": z.detach().clone(),
                    "mffe": {s: float(e) for s, e in zip(self.sensors, err)},
                    "objective": float(loss),
                }
        return loss


def refine(
    rig: Any,
    z_target: Tensor,
    u0: Tensor,
    *,
    mask: Tensor | None = None,
    limits: DriveLimits | None = None,
    precondition: Callable[[Tensor], Tensor] | None = None,
    taper: float = 0.25,
    max_iter: int = 20,
    history_size: int = 10,
    target_mffe: float = 0.0,
    tolerance: float = 1e-12,
    callback: Callable[[dict[str, float]], Any] | None = None,
) -> RefineResult:
    """Minimise the output error over the drive by L-BFGS through a differentiable rig.

    Args:
        rig: a rig with ``differentiable = True`` (gradients flow from response to drive).
        z_target: the target responses.
        u0: the starting drive, e.g. a reconstructor's ``R(z_target)`` or the result of
            :func:`~torchrr.iterate.iterate`.
        mask: bool ``(m,)``, the scored samples; the drive changes only there and within
            ``taper`` seconds beyond.
        limits: drive limits, met by every evaluated drive (see the module docstring).
        taper: seconds over which the change fades out beyond the mask.
        max_iter: L-BFGS iterations (each may evaluate the rig several times).
        history_size: L-BFGS memory.
        target_mffe: stop when every sensor's output MFFE [%] is at most this.
        tolerance: stop when an iteration changes the objective by less than this.
        callback: called with each history row; return ``False`` to stop.

    Returns:
        A :class:`RefineResult` with the best drive evaluated (never worse than ``u0``
        within the limits).

    Shape:
        - z_target: ``(B, o, m)``; u0: ``(B, q, m)``; mask: ``(m,)``.
    """
    t0 = time.perf_counter()
    objective, delta = _setup(rig, z_target, u0, mask, limits, taper, precondition)
    max_iter = _checks.check_int(max_iter, "max_iter", minimum=0)
    target_mffe = _checks.check_positive(target_mffe, "target_mffe", allow_zero=True)
    tolerance = _checks.check_positive(tolerance, "tolerance", allow_zero=True)
    optimizer = torch.optim.LBFGS(
        [delta],
        lr=1.0,
        max_iter=1,
        # One iteration per step (for the history); its line search may still zoom.
        max_eval=25,
        history_size=_checks.check_int(history_size, "history_size", minimum=1),
        line_search_fn="strong_wolfe",
        tolerance_grad=0.0,
        tolerance_change=0.0,
    )

    def closure() -> Tensor:
        optimizer.zero_grad()
        loss = objective(delta)
        loss.backward()
        return loss

    with torch.enable_grad():
        closure()  # the start: u0 itself (within the limits)
    history = [_row(objective, 0, t0)]
    reason = "max_iter"
    for k in range(1, max_iter + 1):
        if objective.best["score"] <= target_mffe:
            reason = "target"
            break
        with torch.enable_grad():
            start = float(optimizer.step(closure).detach())
        history.append(_row(objective, k, t0))
        if callback is not None and callback(history[-1]) is False:
            break
        if abs(start - float(objective.last)) <= tolerance:
            reason = "converged"
            break
    if objective.best["score"] <= target_mffe:
        reason = "target"
    best = objective.best
    return RefineResult(
        best["drive"],
        best["response"],
        best["mffe"],
        history,
        objective.evaluations,
        time.perf_counter() - t0,
        reason,
    )


def _setup(rig, z_target, u0, mask, limits, taper, precondition) -> tuple[_Objective, Tensor]:
    check_rig(rig)
    if not getattr(rig, "differentiable", False):
        raise TypeError(
            f"{type(rig).__name__} is not differentiable (differentiable=False); refine needs "
            "gradients through the rig. Use torchrr.iterate.iterate, which needs none."
        )
    _checks.check_signal(u0, "u0", channels=rig.n_inputs)
    check_start(rig, z_target, u0, mask, limits)
    m = z_target.shape[-1]
    taper_n = round(_checks.check_positive(taper, "taper", allow_zero=True) * float(rig.fs))
    window = correction_window(mask, m, taper_n, dtype=z_target.dtype).to(z_target.device)
    u0 = u0.detach().to(z_target.dtype)
    objective = _Objective(rig, z_target.detach(), mask, limits, u0, window, precondition)
    unknown = u0 if precondition is None else z_target
    return objective, torch.zeros_like(unknown, requires_grad=True)


def _row(objective: _Objective, k: int, t0: float) -> dict[str, float]:
    best = objective.best
    return {
        "iteration": k,
        "objective": best["objective"],
        "evaluations": objective.evaluations,
        "seconds": time.perf_counter() - t0,
        **best["mffe"],
    }
