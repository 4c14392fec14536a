"""Iterative drive correction: play, measure, correct, repeat, within the drive limits.

The one-shot inverse of the dissertation gives a drive ``u_0 = R(z_target)``. A rig in the
lab then corrects it from the measured response ``z_k`` of each played drive ``u_k``:

    u_{k+1} = u_k + gain * w * (R(z_target) - R(z_k))

with the fitted reconstructor ``R`` (or a second inverse) as the inverse model. ``R`` is
affine (its scalers add offsets), so the correction is the difference of two
reconstructions, which is its linear part applied to the error ``z_target - z_k``; with an
exact inverse and ``gain = 1`` one step lands on the target. ``gain`` is one number or one
per drive channel; ``w`` confines the correction to the scored samples (``mask``), with a
raised-cosine taper of ``taper`` seconds into the unscored dead time, where the reconstructed
inverse is least reliable (the edges of the ADA merge, section 5.5) and the target is rest.

Every drive is checked against the :class:`~torchrr.limits.DriveLimits` before it is
played. The loop stops when every sensor reaches ``target_mffe``; when the error rises or
stalls it halves the gain and restarts from the best drive, and stops when the gain falls
below ``min_gain``; it also stops after ``max_iter`` corrections, when limited drives keep
failing to improve (the drive saturates its limits), or when the callback says so. It always
returns the best drive it played, never a worse one than its start.

The rig can be any rig of the protocol: a simulation, a :class:`~torchrr.rig.FunctionRig`
around a lab's file exchange, with or without gradients.

**Model-based correction.** Where a differentiable model of the rig exists (the simulated
car the reconstructor was fitted on), ``model=`` replaces the correction above by

    u_{k+1} = u_k + gain * (argmin_u J_k(u) - u_k),
    J_k(u) = || z_target - (z_k + model(u) - model(u_k)) ||^2

solved approximately by ``model_steps`` L-BFGS iterations of :func:`torchrr.refine.refine`
(preconditioned by the inverse, from ``u_k``): the model's response, corrected by the
discrepancy measured on the rig. Its fixed point is the drive of least squared output error
(on the scored samples, each sensor normalised), so noise in the target enters the drive
only through an orthogonal projection. The correction with ``R`` converges instead to
``R(z_target) = R(z_k)``: with fewer drives than sensors that is an oblique projection,
which scales the target's noise up where ``R`` inverts the rig poorly. The price is the
model's gradients: each of the ``model_steps`` L-BFGS iterations runs the model forward and
back once or more (its line search), about ``2 model_steps + 2`` runs per correction. The
inverse preconditions the search, so gradients must flow through it too (a fitted
reconstructor does). The limits bind inside the search (by
:meth:`~torchrr.limits.DriveLimits.scale_into`), so its drives already lie within them and
are never reported as limited; the ``"saturated"`` stop applies to the correction by the
inverse only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor
from tqdm.auto import tqdm

import torchrr._checks as _checks
from torchrr._correction import band_limit, check_band, check_start, correction_window
from torchrr.functional import mffe
from torchrr.limits import DriveLimitError, DriveLimits, LimitAction
from torchrr.refine import refine
from torchrr.rig import check_rig

__all__ = [
    "STOP_REASONS",
    "IterationHistory",
    "IterationRecord",
    "IterationResult",
    "IterationStep",
    "band_limit",
    "correction_window",
    "iterate",
]

#: Why :func:`iterate` stopped.
STOP_REASONS: tuple[str, ...] = ("target", "max_iter", "stalled", "saturated", "callback")


@dataclass
class IterationRecord:
    """One drive proposed by the loop, and what the rig gave back.

    Attributes:
        iteration: 0 for the starting drive, then one per correction.
        drive: the drive played (after the limits), or the proposal when it was not played.
        response: the rig's response, or ``None`` when the drive was not played.
        mffe: output MFFE [%] per sensor (mean over the recordings); ``inf`` when not played.
        score: the largest MFFE over the sensors (what the loop minimises).
        gain: the per-channel gain that made this drive (zeros for the start).
        limits: what the limits did, or ``None`` without limits.
        event: ``"start"``, ``"improved"``, ``"stall"``, ``"rise"``, ``"refused"`` (the
            limits refused it) or ``"diverged"`` (the rig failed).
        best: True when this drive became the best so far.
    """

    iteration: int
    drive: Tensor
    response: Tensor | None
    mffe: dict[str, float]
    score: float
    gain: tuple[float, ...]
    limits: LimitAction | None
    event: str
    best: bool = False

    @property
    def limited(self) -> bool:
        """True when the drive broke a limit (and was scaled, clipped or refused)."""
        return self.limits is not None and self.limits.limited


@dataclass
class IterationHistory:
    """Every drive of an iteration, in order."""

    sensors: tuple[str, ...]
    records: list[IterationRecord] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, i: int) -> IterationRecord:
        return self.records[i]

    def errors(self) -> Tensor:
        """Output MFFE per iteration and sensor, ``(K, o)`` (``inf`` where not played)."""
        return torch.tensor([[r.mffe[s] for s in self.sensors] for r in self.records])

    def limited_iterations(self) -> list[int]:
        """The iterations whose drive broke a limit."""
        return [r.iteration for r in self.records if r.limited]

    def rows(self) -> list[dict[str, Any]]:
        """One flat row per iteration: iteration, event, gain, MFFE per sensor, limits."""
        return [
            {
                "iteration": r.iteration,
                "event": r.event,
                "gain": max(r.gain),
                **{s: r.mffe[s] for s in self.sensors},
                "limits": "-" if r.limits is None else r.limits.describe(),
                "best": r.best,
            }
            for r in self.records
        ]

    def to_markdown(self, digits: int = 3) -> str:
        """The rows as a Markdown table."""
        head = "| k | event | gain | " + " | ".join(self.sensors) + " | limits |"
        rule = "|---:|---|---:|" + "---:|" * len(self.sensors) + "---|"
        body = [
            f"| {r['iteration']} | {r['event']} | {r['gain']:.3g} | "
            + " | ".join(f"{r[s]:.{digits}g}" for s in self.sensors)
            + f" | {r['limits']} |"
            for r in self.rows()
        ]
        return "\n".join([head, rule, *body])

    def plot(self, path: str | Path, *, title: str | None = None) -> Path:
        """Save a figure of the output MFFE against the iteration (atomic write).

        Limited iterations are ringed, rejected ones (rise, stall) drawn hollow. Needs
        matplotlib (``pip install torchrr[plot]``).
        """
        return _plot_history(self, Path(path), title)


@dataclass
class IterationResult:
    """What :func:`iterate` found.

    Attributes:
        drive: the best drive played ``(B, q, m)``.
        response: its response ``(B, o, m)``.
        mffe: its output MFFE [%] per sensor.
        iteration: the iteration that played it.
        reason: why the loop stopped, one of :data:`STOP_REASONS`.
        history: every drive of the loop.
        gain: the per-channel gain at the end.
    """

    drive: Tensor
    response: Tensor
    mffe: dict[str, float]
    iteration: int
    reason: str
    history: IterationHistory
    gain: tuple[float, ...]

    @property
    def score(self) -> float:
        """The largest output MFFE over the sensors of the best drive."""
        return max(self.mffe.values())

    @property
    def n_played(self) -> int:
        """How many drives the rig received."""
        return sum(r.response is not None for r in self.history.records)


@dataclass
class IterationStep:
    """What a callback sees before a drive is played.

    Attributes:
        iteration: the iteration about to be played.
        drive: the proposed drive ``(B, q, m)`` (before the limits).
        gain: the per-channel gain that made it.
        history: the history so far.
    """

    iteration: int
    drive: Tensor
    gain: tuple[float, ...]
    history: IterationHistory


def _gains(gain: float | Sequence[float] | Tensor, q: int) -> Tensor:
    values = gain.tolist() if isinstance(gain, Tensor) else gain
    values = [values] if isinstance(values, (int, float)) else list(values)
    if len(values) not in (1, q):
        raise ValueError(
            f"gain must be one number or one per drive channel (q={q}), got {len(values)}."
        )
    out = [_checks.check_positive(v, "gain") for v in values]
    return torch.tensor(out * q if len(out) == 1 else out, dtype=torch.float64)


class _Player:
    """Plays drives on the rig (within limits) and scores the responses."""

    def __init__(self, rig: Any, z_target: Tensor, mask: Tensor | None, limits: Any) -> None:
        self.rig, self.z_target, self.mask, self.limits = rig, z_target, mask, limits
        self.sensors = tuple(rig.sensors)

    def play(self, k: int, u: Tensor, gain: Tensor, event: str) -> IterationRecord:
        action = None
        if self.limits is not None:
            u, action = self.limits.enforce(u, self.rig.fs)
            if not action.played:
                return self._unplayed(k, u, gain, action, "refused")
        try:
            with torch.no_grad():
                z = self.rig(u)
        except RuntimeError:
            return self._unplayed(k, u, gain, action, "diverged")
        if not isinstance(z, Tensor) or tuple(z.shape) != tuple(self.z_target.shape):
            got = tuple(z.shape) if isinstance(z, Tensor) else type(z).__name__
            raise ValueError(
                f"The rig returned {got} for a drive of shape {tuple(u.shape)}; expected "
                f"responses of the target's shape {tuple(self.z_target.shape)}."
            )
        if not bool(torch.isfinite(z).all()):
            return self._unplayed(k, u, gain, action, "diverged")
        err = mffe(self.z_target, z.to(self.z_target.dtype), self.mask).mean(0)
        errors = {s: float(e) for s, e in zip(self.sensors, err)}
        return IterationRecord(
            k, u, z, errors, max(errors.values()), tuple(gain.tolist()), action, event
        )

    def _unplayed(
        self, k: int, u: Tensor, gain: Tensor, action: Any, event: str
    ) -> IterationRecord:
        errors = dict.fromkeys(self.sensors, math.inf)
        return IterationRecord(k, u, None, errors, math.inf, tuple(gain.tolist()), action, event)


def _reconstruct(inverse: Callable[[Tensor], Tensor], z: Tensor, q: int) -> Tensor:
    with torch.no_grad():
        u = inverse(z)
    if not isinstance(u, Tensor) or u.shape != (z.shape[0], q, z.shape[-1]):
        got = tuple(u.shape) if isinstance(u, Tensor) else type(u).__name__
        raise ValueError(
            f"The inverse must map responses {tuple(z.shape)} to drives "
            f"{(z.shape[0], q, z.shape[-1])}, got {got}."
        )
    return u.to(z.dtype)


def iterate(
    rig: Any,
    reconstructor: Callable[[Tensor], Tensor],
    z_target: Tensor,
    *,
    u0: Tensor | None = None,
    gain: float | Sequence[float] | Tensor = 1.0,
    inverse: Callable[[Tensor], Tensor] | None = None,
    model: Any = None,
    model_steps: int = 10,
    limits: DriveLimits | None = None,
    mask: Tensor | None = None,
    taper: float = 0.25,
    band: tuple[float, float] | None = None,
    target_mffe: float = 0.5,
    max_iter: int = 10,
    stall: float = 0.02,
    gain_factor: float = 0.5,
    min_gain: float = 0.05,
    callback: Callable[[IterationStep], Any] | None = None,
    progress: bool | None = None,
) -> IterationResult:
    """Correct a drive iteratively on a rig until its responses match the target.

    Args:
        rig: any rig of the protocol (simulated, a :class:`~torchrr.rig.FunctionRig`, a lab
            rig behind a callable); gradients are not needed.
        reconstructor: the fitted inverse ``R``, responses ``(B, o, m)`` to drives
            ``(B, q, m)``; gives the starting drive ``R(z_target)`` unless ``u0`` is given.
        z_target: the target responses.
        u0: the starting drive; default ``reconstructor(z_target)``.
        gain: correction gain, one number or one per drive channel, in ``(0, inf)``.
        inverse: a second inverse for the correction (e.g. a fitted FIR reconstructor);
            default ``reconstructor``.
        model: a differentiable model of the rig, at the rig's rate, with its sensors and
            drives, for the model-based correction (see the module docstring); default
            none, the correction by the inverse.
        model_steps: L-BFGS iterations on the model per correction, ``>= 1``.
        limits: drive limits checked before every drive is played; none by default.
        mask: bool ``(m,)``, the scored samples (dead time excluded); the correction is
            confined to them (see :func:`correction_window`).
        taper: seconds over which the correction fades out beyond the mask.
        band: ``(low, high)`` Hz: correct only the error in this band (see
            :func:`band_limit`), e.g. to leave broadband measurement noise in the target
            alone; default the whole error.
        target_mffe: stop when every sensor's output MFFE [%] is at most this.
        max_iter: the most corrections played after the start.
        stall: a drive that lowers the best score by less than this fraction counts as a
            stall; a stall or a rise halves (``gain_factor``) the gain and restarts from the
            best drive.
        gain_factor: factor in ``(0, 1)`` applied to the gain on a stall or a rise.
        min_gain: stop (``"stalled"``) when the largest gain falls below this.
        callback: called with an :class:`IterationStep` before each correction is played;
            return ``False`` to stop, a tensor to play that drive instead, else ``None``.
        progress: show a progress bar; default for ``max_iter >= 20``.

    Returns:
        An :class:`IterationResult` holding the best drive and the history.

    Raises:
        DriveLimitError: the limits refuse the starting drive, so nothing can be played.

    Shape:
        - z_target: ``(B, o, m)``; u0 and the drives: ``(B, q, m)``; mask: ``(m,)``.
    """
    check_start(rig, z_target, u0, mask, limits)
    q, m = int(rig.n_inputs), z_target.shape[-1]
    g = _gains(gain, q)
    target_mffe = _checks.check_positive(target_mffe, "target_mffe", allow_zero=True)
    max_iter = _checks.check_int(max_iter, "max_iter", minimum=0)
    stall = _checks.check_positive(stall, "stall", allow_zero=True)
    gain_factor = _checks.check_positive(gain_factor, "gain_factor")
    if gain_factor >= 1:
        raise ValueError(f"gain_factor must be in (0, 1), got {gain_factor}.")
    min_gain = _checks.check_positive(min_gain, "min_gain")
    taper_n = round(_checks.check_positive(taper, "taper", allow_zero=True) * float(rig.fs))
    inverse = reconstructor if inverse is None else inverse
    if u0 is None:
        u0 = _reconstruct(reconstructor, z_target, q)
    window = correction_window(mask, m, taper_n, dtype=z_target.dtype).to(z_target.device)
    band = check_band(band, float(rig.fs))
    loop = _Loop(
        _Player(rig, z_target, mask, limits),
        inverse,
        _reconstruct(inverse, z_target, q),
        window,
        dict(target=target_mffe, stall=stall, factor=gain_factor, min_gain=min_gain),
        callback,
        band,
    )
    model_steps = _checks.check_int(model_steps, "model_steps", minimum=1)
    if model is not None:
        loop.model = _ModelCorrection(model, rig, mask, limits, inverse, taper, model_steps)
    show = max_iter >= 20 if progress is None else bool(progress)
    return loop.run(u0.to(z_target.dtype), g.to(z_target.dtype), max_iter, show)


class _Loop:
    """The state of one iteration: the best and current drives, the gain, the history."""

    def __init__(self, player, inverse, r_target, window, rules, callback, band) -> None:
        self.player, self.inverse, self.r_target = player, inverse, r_target
        self.window, self.rules, self.callback, self.band = window, rules, callback, band
        self.history = IterationHistory(player.sensors)
        self.saturated = 0
        self.model: _ModelCorrection | None = None

    def start(self, u0: Tensor, gain: Tensor) -> IterationRecord:
        rec = self.player.play(0, u0, torch.zeros_like(gain), "start")
        if rec.response is None:
            raise DriveLimitError(
                f"The starting drive cannot be played ({rec.event}: "
                f"{rec.limits.describe() if rec.limits else 'the rig failed'}); lower it, or "
                "choose the limit policy 'scale' or 'clip'."
            )
        rec.best = True
        self.history.records.append(rec)
        return rec

    def propose(self, k: int, current: IterationRecord, gain: Tensor) -> Tensor | None:
        q, z_k = current.drive.shape[1], current.response.to(self.r_target.dtype)
        error = self.player.z_target - z_k
        if self.band is not None:
            error = band_limit(error, self.player.rig.fs, self.band)
        if self.model is not None:
            diff = self.model.step(current.drive, error)  # windowed by refine
        else:
            r_k = _reconstruct(self.inverse, z_k, q)
            # R is affine: R(z_k + e) - R(z_k) is its linear part applied to e.
            r_goal = (
                self.r_target if self.band is None else _reconstruct(self.inverse, z_k + error, q)
            )
            diff = self.window * (r_goal - r_k)
        step = gain[None, :, None] * diff
        proposal = current.drive + step
        if self.callback is None:
            return proposal
        answer = self.callback(IterationStep(k, proposal, tuple(gain.tolist()), self.history))
        if answer is False:
            return None
        if answer is None or answer is True:
            return proposal
        _checks.check_signal(answer, "the callback's drive")
        if answer.shape != proposal.shape:
            raise ValueError(
                f"The callback returned a drive of shape {tuple(answer.shape)}; expected "
                f"{tuple(proposal.shape)}, or None, True or False."
            )
        return answer.to(proposal.dtype)

    def judge(self, rec: IterationRecord, best: IterationRecord) -> str:
        """The event of a played drive against the best so far."""
        if rec.response is None:
            return rec.event
        if rec.score < best.score * (1.0 - self.rules["stall"]):
            return "improved"
        return "stall" if rec.score < best.score else "rise"

    def run(self, u0: Tensor, gain: Tensor, max_iter: int, show: bool) -> IterationResult:
        best = current = self.start(u0, gain)
        reason = "max_iter"
        bar = tqdm(total=max_iter, disable=not show, desc="iterate")
        for k in range(1, max_iter + 1):
            if best.score <= self.rules["target"]:
                reason = "target"
                break
            proposal = self.propose(k, current, gain)
            if proposal is None:
                reason = "callback"
                break
            rec = self.player.play(k, proposal, gain, "")
            rec.event = self.judge(rec, best)
            self.history.records.append(rec)
            bar.update(1)
            bar.set_postfix(mffe=f"{min(best.score, rec.score):.3g}")
            if rec.event in ("improved", "stall") and rec.score < best.score:
                rec.best, best = True, rec
            if rec.event == "improved":
                current, self.saturated = rec, 0
                continue
            self.saturated = self.saturated + 1 if rec.limited else 0
            gain, current = gain * self.rules["factor"], best
            if self.saturated >= 2:
                reason = "saturated"
                break
            if float(gain.max()) < self.rules["min_gain"]:
                reason = "stalled"
                break
        else:
            if best.score <= self.rules["target"]:
                reason = "target"
        bar.close()
        return IterationResult(
            best.drive,
            best.response,
            dict(best.mffe),
            best.iteration,
            reason,
            self.history,
            tuple(gain.tolist()),
        )


class _ModelCorrection:
    """The model-based correction: L-BFGS on the model, its response shifted by the
    discrepancy measured on the rig (see the module docstring)."""

    def __init__(self, model, rig, mask, limits, inverse, taper, steps) -> None:
        check_rig(model)
        if not getattr(model, "differentiable", False):
            raise TypeError(
                f"model={type(model).__name__} is not differentiable; the model-based "
                "correction needs its gradients (or leave model=None)."
            )
        same = (tuple(model.sensors), int(model.n_inputs), float(model.fs)) == (
            tuple(rig.sensors),
            int(rig.n_inputs),
            float(rig.fs),
        )
        if not same:
            raise ValueError(
                f"model has sensors {tuple(model.sensors)}, {model.n_inputs} drive(s) and "
                f"fs={model.fs}; the rig {tuple(rig.sensors)}, {rig.n_inputs} and fs={rig.fs}."
            )
        self.model, self.mask, self.limits, self.inverse = model, mask, limits, inverse
        self.taper, self.steps = taper, steps
        self._last: tuple[Tensor, Tensor, Tensor] | None = None

    def step(self, u_k: Tensor, error: Tensor) -> Tensor:
        # After a rise or a stall the loop corrects the same drive again at a lower gain.
        if self._last is not None and self._last[0] is u_k and torch.equal(self._last[1], error):
            return self._last[2]
        with torch.no_grad():
            shifted = self.model(u_k).to(error.dtype) + error
        try:
            found = refine(
                self.model,
                shifted,
                u_k,
                mask=self.mask,
                limits=self.limits,
                precondition=self.inverse,
                taper=self.taper,
                max_iter=self.steps,
            )
        except RuntimeError as err:
            if "does not require grad" not in str(err):
                raise
            raise TypeError(
                "The model-based correction differentiates through the inverse, which "
                "preconditions its search; this inverse passes no gradients. Give a torch "
                "reconstructor as the inverse, or leave model=None."
            ) from err
        diff = found.drive - u_k
        self._last = (u_k, error, diff)
        return diff


def _plot_history(history: IterationHistory, path: Path, title: str | None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from torchrr._files import atomic_write

    errors = history.errors()
    ks = [r.iteration for r in history.records]
    fig, ax = plt.subplots(figsize=(7, 4))
    for j, sensor in enumerate(history.sensors):
        ax.semilogy(ks, errors[:, j].clamp(max=1e6), "-", color=f"C{j}", lw=1, label=sensor)
        for r, e in zip(history.records, errors[:, j]):
            if not math.isfinite(float(e)):
                continue
            hollow = r.event in ("rise", "stall")
            ax.plot(r.iteration, float(e), "o", color=f"C{j}", mfc="white" if hollow else None)
            if r.limited:
                ax.plot(r.iteration, float(e), "o", ms=12, mfc="none", mec="k")
    ax.set_xlabel("iteration")
    ax.set_ylabel("output MFFE [%]")
    ax.set_xticks(ks)
    ax.legend(title="hollow: rejected; ringed: limited", fontsize=8)
    ax.set_title(title or "Iterative drive correction")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
    return path
