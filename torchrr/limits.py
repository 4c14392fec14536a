"""Drive limits of a test rig's actuators, checked before any drive is played.

A servo-hydraulic actuator has a stroke (peak displacement), a flow limit (peak velocity)
and a force limit (peak acceleration of the moving mass); its amplifier may also bound the
RMS level. :class:`DriveLimits` holds those bounds per drive channel and a **policy** for a
drive that breaks them:

- ``"refuse"``: the drive is not played;
- ``"scale"``: each offending channel is scaled down until every bound holds;
- ``"clip"``: the displacement is limited by a smooth gain envelope (a clip with a taper,
  so that no step enters the velocity or the acceleration), then any bound still broken
  is met by scaling.

Velocity and acceleration are the first and second differences of the sampled drive times
``fs`` and ``fs**2``, the rates of the piecewise-linear drive that the simulated rigs play.
Every bound is homogeneous of degree one in the drive, so a scaled drive meets it exactly;
the enforced drives keep a relative margin of ``1e-9`` below each bound against rounding.

:class:`LimitedRig` wraps any rig so that it is never called with a drive outside its
limits; :func:`torchrr.scoring.evaluate` and :func:`torchrr.selection.grid_search` take the
same ``limits=``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

import torchrr._checks as _checks

__all__ = [
    "POLICIES",
    "QUANTITIES",
    "DriveLimitError",
    "DriveLimits",
    "LimitAction",
    "LimitedRig",
    "drive_levels",
    "worst_status",
]

#: The limited quantities, in the order they are reported.
QUANTITIES: tuple[str, ...] = ("displacement", "velocity", "acceleration", "rms")
#: What to do with a drive that breaks a limit.
POLICIES: tuple[str, ...] = ("refuse", "scale", "clip")
#: What was done to a drive, from the least to the most severe.
STATUSES: tuple[str, ...] = ("ok", "scaled", "clipped", "refused")
#: Relative margin kept below each bound by the enforced drives (rounding).
MARGIN = 1e-9

Bound = float | Sequence[float] | None


def worst_status(statuses: Iterable[str]) -> str:
    """The most severe of some :attr:`LimitAction.status` values (``"ok"`` for none)."""
    return max(statuses, key=STATUSES.index, default="ok")


class DriveLimitError(ValueError):
    """A drive breaks its limits and the policy refuses to play it."""


def drive_levels(u: Tensor, fs: float) -> dict[str, Tensor]:
    """Peak displacement, velocity and acceleration and the RMS level of each drive channel.

    Velocity and acceleration are ``fs * diff(u)`` and ``fs**2 * diff(u, n=2)``, the slopes
    and slope changes of the piecewise-linear drive between samples.

    Args:
        u: drives.
        fs: sampling rate in Hz.

    Returns:
        ``{quantity: level}`` for every name of :data:`QUANTITIES`.

    Shape:
        - u: ``(B, q, m)`` with ``m >= 3``.
        - each level: ``(B, q)``.
    """
    _checks.check_signal(u, "u")
    fs = _checks.check_fs(fs)
    if u.shape[-1] < 3:
        raise ValueError(
            f"u needs at least 3 samples for an acceleration, got shape {tuple(u.shape)}."
        )
    return {
        "displacement": u.abs().amax(-1),
        "velocity": (torch.diff(u, dim=-1) * fs).abs().amax(-1),
        "acceleration": (torch.diff(u, n=2, dim=-1) * fs**2).abs().amax(-1),
        # The floor keeps the gradient of a silent channel finite (no sqrt'(0)).
        "rms": u.square().mean(-1).clamp_min(torch.finfo(u.dtype).tiny).sqrt(),
    }


def _check_bound(value: Bound, name: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    values = (value,) if isinstance(value, (int, float)) else tuple(value)
    if not values:
        raise ValueError(f"{name} must be a positive number or one per drive channel, got ().")
    return tuple(_checks.check_positive(v, name) for v in values)


@dataclass(frozen=True)
class LimitAction:
    """What the limits did to one drive (a batch of recordings).

    Attributes:
        policy: the policy applied.
        status: ``"ok"`` (within limits, unchanged), ``"scaled"``, ``"clipped"`` or
            ``"refused"`` (not played).
        violated: the quantities that the drive broke before any change.
        ratio: per quantity, the largest level over bound before any change (``> 1`` breaks).
        factor: the smallest gain applied to any sample (``1`` when unchanged).
    """

    policy: str
    status: str
    violated: tuple[str, ...] = ()
    ratio: dict[str, float] = field(default_factory=dict)
    factor: float = 1.0

    @property
    def limited(self) -> bool:
        """True when the drive broke a limit (whatever the policy did)."""
        return bool(self.violated)

    @property
    def played(self) -> bool:
        """True unless the drive was refused."""
        return self.status != "refused"

    def describe(self) -> str:
        """One line for tables and logs, e.g. ``"scaled x0.82 (displacement 1.22)"``."""
        if not self.violated:
            return "ok"
        broken = ", ".join(f"{q} {self.ratio[q]:.3g}" for q in self.violated)
        gain = f" x{self.factor:.3g}" if self.status in ("scaled", "clipped") else ""
        return f"{self.status}{gain} ({broken})"


@dataclass(frozen=True)
class DriveLimits:
    """Peak displacement, velocity and acceleration (and RMS) bounds of each actuator.

    Each bound is one positive number for every drive channel, one per channel, or ``None``
    (not limited). At least one bound must be given.

    Args:
        displacement: peak ``|u|`` (the drive's unit, e.g. m).
        velocity: peak ``|du/dt|`` (unit/s).
        acceleration: peak ``|d2u/dt2|`` (unit/s^2).
        rms: RMS level of each channel.
        policy: ``"refuse"``, ``"scale"`` or ``"clip"`` (see the module docstring).
        taper: half-length in seconds of the gain envelope of ``"clip"``.

    Shape:
        Drives ``(B, q, m)``; a bound is a scalar or ``(q,)``.

    Example:
        >>> lim = DriveLimits(displacement=0.05, policy="scale")
        >>> u = 0.1 * torch.sin(torch.linspace(0, 6, 300, dtype=torch.float64))[None, None]
        >>> v, action = lim.enforce(u, fs=100.0)
        >>> action.status, bool(v.abs().max() <= 0.05)
        ('scaled', True)
    """

    displacement: Bound = None
    velocity: Bound = None
    acceleration: Bound = None
    rms: Bound = None
    policy: str = "scale"
    taper: float = 0.1

    def __post_init__(self) -> None:
        for q in QUANTITIES:
            object.__setattr__(self, q, _check_bound(getattr(self, q), q))
        if all(getattr(self, q) is None for q in QUANTITIES):
            raise ValueError(
                "DriveLimits needs at least one bound: displacement, velocity, acceleration or rms."
            )
        _checks.check_choice(self.policy, "policy", POLICIES)
        object.__setattr__(self, "taper", _checks.check_positive(self.taper, "taper"))

    def bounds(self, u: Tensor) -> dict[str, Tensor]:
        """The given bounds as ``(q,)`` tensors in ``u``'s dtype and device."""
        q = u.shape[1]
        out = {}
        for name in QUANTITIES:
            value = getattr(self, name)
            if value is None:
                continue
            if len(value) not in (1, q):
                raise ValueError(
                    f"{name} has {len(value)} bounds but the drive has {q} channel(s); give "
                    "one bound, or one per channel."
                )
            out[name] = torch.as_tensor(value, dtype=u.dtype, device=u.device).expand(q)
        return out

    def ratios(self, u: Tensor, fs: float) -> dict[str, Tensor]:
        """Level over bound of every limited quantity; ``> 1`` breaks the limit.

        Shape:
            - u: ``(B, q, m)``.
            - each ratio: ``(B, q)``.
        """
        levels = drive_levels(u, fs)
        return {name: levels[name] / b for name, b in self.bounds(u).items()}

    def within(self, u: Tensor, fs: float) -> Tensor:
        """True for each recording whose every channel meets every bound.

        Shape:
            ``(B, q, m) -> (B,)`` bool.
        """
        ratios = self.ratios(u, fs)
        return torch.stack([r <= 1.0 for r in ratios.values()]).all(0).all(-1)

    def check(self, u: Tensor, fs: float) -> LimitAction:
        """What :meth:`enforce` would do, without changing ``u``."""
        return self.enforce(u, fs)[1]

    def enforce(self, u: Tensor, fs: float) -> tuple[Tensor, LimitAction]:
        """Apply the policy to a drive.

        Args:
            u: the drive, one batch of recordings.
            fs: sampling rate in Hz.

        Returns:
            ``(drive, action)``: the drive to play (``u`` itself when it is within limits or
            refused; check ``action.played``) and what was done.

        Shape:
            - u: ``(B, q, m)``; the returned drive has the same shape.
        """
        ratios = self.ratios(u, fs)
        worst = {name: float(r.max()) for name, r in ratios.items()}
        violated = tuple(name for name, r in worst.items() if r > 1.0)
        if not violated:
            return u, LimitAction(self.policy, "ok", (), worst, 1.0)
        if self.policy == "refuse":
            return u, LimitAction(self.policy, "refused", violated, worst, 1.0)
        v, factor = u, 1.0
        if self.policy == "clip" and self.displacement is not None and "displacement" in violated:
            v, factor = self._clip(u, fs)
        v, scale = self._scale(v, fs)
        status = "clipped" if self.policy == "clip" and factor < 1.0 else "scaled"
        return v, LimitAction(self.policy, status, violated, worst, min(factor, scale))

    def enforce_each(self, u: Tensor, fs: float) -> tuple[Tensor, list[LimitAction]]:
        """:meth:`enforce` per recording; refused recordings come back as NaN.

        Shape:
            - u: ``(N, q, m)``; the returned drives ``(N, q, m)``.
        """
        out, actions = [], []
        for item in u.unbind(0):
            v, action = self.enforce(item[None], fs)
            out.append(v if action.played else torch.full_like(v, math.nan))
            actions.append(action)
        return torch.cat(out, 0), actions

    def scale_into(self, u: Tensor, fs: float) -> Tensor:
        """``u`` with each (recording, channel) scaled down to meet every bound; differentiable.

        The scale is ``min(1, (1 - 1e-9) / max ratio)``, so the result is always within the
        limits and equal to ``u`` where ``u`` is; gradients flow through the scale (a
        subgradient at the peaks). This is the constraint of :func:`torchrr.refine.refine`.

        Shape:
            ``(B, q, m) -> (B, q, m)``.
        """
        ratios = torch.stack(list(self.ratios(u, fs).values())).amax(0)
        # max() rather than a clamp of the quotient: no 0 * inf in the backward pass.
        return u * ((1.0 - MARGIN) / torch.clamp(ratios, min=1.0 - MARGIN))[..., None]

    def _scale(self, u: Tensor, fs: float) -> tuple[Tensor, float]:
        """Scale each (recording, channel) by its largest ratio, when above 1."""
        ratios = torch.stack(list(self.ratios(u, fs).values())).amax(0)  # (B, q)
        gain = torch.where(ratios > 1.0, (1.0 - MARGIN) / ratios, torch.ones_like(ratios))
        return u * gain[..., None], float(gain.min())

    def _clip(self, u: Tensor, fs: float) -> tuple[Tensor, float]:
        """Displacement limited by a smooth envelope that never exceeds ``bound / |u|``.

        The pointwise gain ``min(1, bound / |u|)`` is min-filtered over ``2n + 1`` samples,
        then averaged by a Hann window of the same length. Every average at ``t`` is over
        minima of windows that contain ``t``, so the envelope stays below the pointwise gain
        and the clipped drive within the bound, while rising and falling smoothly.
        """
        bound = self.bounds(u)["displacement"][None, :, None] * (1.0 - MARGIN)
        g = torch.where(u.abs() > bound, bound / u.abs(), torch.ones_like(u))
        n = max(1, round(self.taper * fs))
        B, q, m = g.shape
        flat = g.reshape(B * q, 1, m)
        low = -F.max_pool1d(-F.pad(flat, (n, n), value=1.0), 2 * n + 1, stride=1)
        hann = torch.hann_window(2 * n + 3, periodic=False, dtype=u.dtype, device=u.device)[1:-1]
        hann = (hann / hann.sum()).reshape(1, 1, -1)
        env = F.conv1d(F.pad(low, (n, n), mode="replicate"), hann).reshape(B, q, m)
        env = torch.minimum(env, g)  # rounding of the average only
        return u * env, float(env.min())


class LimitedRig:
    """A rig that is never called with a drive outside its limits.

    Every drive goes through ``limits.enforce`` first; a refused drive raises
    :class:`DriveLimitError` and the wrapped rig is not called. ``actions`` records what was
    done to each drive, in call order.

    Args:
        rig: any rig of the protocol.
        limits: the drive limits and policy.

    Shape:
        ``(B, q, m) -> (B, o, m)``.
    """

    def __init__(self, rig: Any, limits: DriveLimits) -> None:
        if not isinstance(limits, DriveLimits):
            raise TypeError(f"limits must be DriveLimits, got {type(limits).__name__}.")
        self.rig = rig
        self.limits = limits
        self.actions: list[LimitAction] = []

    @property
    def fs(self) -> float:
        return self.rig.fs

    @property
    def n_inputs(self) -> int:
        return self.rig.n_inputs

    @property
    def sensors(self) -> tuple[str, ...]:
        return self.rig.sensors

    @property
    def default_cost(self) -> tuple[str, ...] | None:
        return getattr(self.rig, "default_cost", None)

    @property
    def differentiable(self) -> bool:
        return bool(getattr(self.rig, "differentiable", False))

    def __call__(self, u: Tensor) -> Tensor:
        v, action = self.limits.enforce(u, self.rig.fs)
        self.actions.append(action)
        if not action.played:
            raise DriveLimitError(
                f"The drive breaks its limits ({action.describe()}) and the policy is "
                "'refuse'; it was not played. Lower the drive or choose policy 'scale' or "
                "'clip'."
            )
        return self.rig(v)

    def __repr__(self) -> str:
        return f"LimitedRig({self.rig!r}, {self.limits!r})"
