"""The simulated nonlinear quarter car rig (dissertation chapter 2, eqs. 2.1-2.4)."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import torch
from torch import Tensor, nn

from torchrr._checks import check_choice, check_fs, check_int, check_positive
from torchrr.rig._rk4 import LureRK4, rk4_states
from torchrr.rig._variable_step import variable_step_states
from torchrr.rig.params import QuarterCarParams
from torchrr.rig.protocol import RigDivergedError, check_drive, check_sensor_names
from torchrr.rig.state_space import StateSpace, foh_simulate

__all__ = [
    "MAX_STEP_RATE",
    "MAX_SUBSTEPS",
    "QuarterCar",
    "SENSORS",
    "STEP_RATE",
    "check_substeps",
    "default_substeps",
    "section_5_1_cost",
]

#: Valid sensor names, in the order of the internal output matrix.
SENSORS: tuple[str, ...] = (
    "sprung_disp",
    "unsprung_disp",
    "spring_defl",
    "sprung_vel",
    "unsprung_vel",
    "sprung_acc",
    "unsprung_acc",
)

#: RK4 steps per second used when ``substeps`` is not given. With an APRBS of +-0.1 m on
#: the nonlinear default car, the spring deflection reaches ~0.1 m and the cubic term
#: raises the stiffest mode to ~200 rad/s. RK4 then needs h <= 1/2800 s (8 substeps at
#: 350 Hz, 3 at 1000 Hz) to keep every sensor within 1e-6 relative L2 error of a tight
#: DOP853 reference (tests/test_rig_quarter_car.py).
STEP_RATE = 2800.0

#: Most RK4 steps per second of signal, ``substeps * fs``, that :class:`QuarterCar` accepts
#: (one step per sample is always allowed). It is about 360 times :data:`STEP_RATE`: RK4's
#: error falls as ``h^4``, so steps that much shorter are already ~1e10 times more accurate
#: than the 1e-6 of the default, below the float64 rounding that accumulates over the
#: steps, and further steps only add rounding and cost (about 10 us per step for a batch
#: of 16 drives, i.e. about 10 s of compute per simulated second at this bound).
MAX_STEP_RATE = 1_000_000.0

#: Most RK4 steps per sample interval. The integrator's buffers grow with
#: ``substeps * batch`` (about 400 bytes per substep and drive with the backward pass), so
#: this bounds them to about 40 MB per drive; it also bounds the default
#: ``ceil(STEP_RATE / fs)`` to rates ``fs >= 0.028`` Hz, far below the car's modes.
MAX_SUBSTEPS = 100_000

_METHODS = ("auto", "rk4", "exact", "rk45")


#: Cost sensors of section 5.1, in order of preference.
COST_PREFERENCE = ("spring_defl", "sprung_disp")


def section_5_1_cost(sensors: Iterable[str]) -> tuple[str, ...]:
    """Spring deflection where it is measured, else the sprung-mass displacement (section
    5.1); every sensor when neither is measured."""
    sensors = tuple(sensors)
    for name in COST_PREFERENCE:
        if name in sensors:
            return (name,)
    return sensors


def default_substeps(fs: float) -> int:
    """RK4 substeps per sample at ``fs``: ``ceil(STEP_RATE / fs)``, at least 1."""
    return _default_substeps(check_fs(fs))


def check_substeps(substeps: int, fs: float) -> int:
    """Check RK4 ``substeps`` per sample at ``fs`` against :data:`MAX_SUBSTEPS` and
    :data:`MAX_STEP_RATE` (steps per second, ``substeps * fs``; one step per sample is always
    allowed), and return it."""
    substeps = check_int(substeps, "substeps", minimum=1)
    fs = check_fs(fs)
    bound = min(MAX_SUBSTEPS, max(1, math.floor(MAX_STEP_RATE / fs)))
    if substeps > bound:
        raise ValueError(
            f"substeps={substeps} at fs={fs:g} Hz means {substeps * fs:.3g} RK4 steps per second "
            f"of signal; at most {bound} substeps per sample are allowed here (substeps * fs <= "
            f"MAX_STEP_RATE = {MAX_STEP_RATE:.0e} steps/s and substeps <= MAX_SUBSTEPS = "
            f"{MAX_SUBSTEPS}). More steps only add rounding and cost: the default "
            f"{_default_substeps(fs)} substeps already meet 1e-6 relative accuracy "
            "(see STEP_RATE). Use fewer substeps (or substeps=None)."
        )
    return substeps


def _default_substeps(fs: float) -> int:
    """``ceil(STEP_RATE / fs)``, at least 1, without the bounds of :func:`check_substeps`."""
    return max(1, math.ceil(STEP_RATE / fs - 1e-9))


def _matrices(p: QuarterCarParams):
    """Linear part, cubic direction and full sensor map of eqs. 2.1-2.4.

    State ``x = [z_A, z_R, dz_A/dt, dz_R/dt]``, drive ``u = u_road``.
    """
    MA, MR = p.sprung_mass, p.unsprung_mass
    kA, kR, bA, kNL = p.spring_stiffness, p.tyre_stiffness, p.damping, p.cubic_stiffness
    A = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [-kA / MA, kA / MA, -bA / MA, bA / MA],  # eq. 2.1
            [kA / MR, -(kA + kR) / MR, bA / MR, -bA / MR],  # eq. 2.2
        ]
    )
    B = np.array([[0.0], [0.0], [0.0], [kR / MR]])
    c = np.array([1.0, -1.0, 0.0, 0.0])  # spring deflection, eq. 2.4
    e = np.array([0.0, 0.0, -kNL / MA, kNL / MR])  # cubic force of eq. 2.3
    C = np.vstack([np.eye(4)[:2], c, np.eye(4)[2:], A[2:]])  # rows in SENSORS order
    D = np.vstack([np.zeros((5, 1)), B[2:]])
    E = np.r_[np.zeros(5), e[2:]]  # cubic part of the accelerations
    return A, B, c, e, C, D, E


class QuarterCar(nn.Module):
    """The nonlinear quarter car of eqs. 2.1-2.4 as a differentiable rig.

    The drive is the road displacement ``u_road``, sampled at ``fs`` and read as piecewise
    linear between samples; the car starts at rest with zero state. The nonlinear car is
    integrated with fixed-step RK4 (``substeps`` steps per sample). The linear car
    (``cubic_stiffness == 0``) is simulated exactly by a first-order-hold discretisation
    unless ``method="rk4"``. The output follows ``u``'s dtype and device. The RK4 path
    always integrates in float64 on the CPU (a float32 drive only adds its own rounding,
    ~1e-7 relative); the exact path computes in ``u``'s dtype (float32: ~1e-5 relative).
    Gradients of the RK4 path are the exact discrete adjoint of the integrator.

    Args:
        params: the car; Table 2.1 defaults when ``None``.
        sensors: output channels, any of :data:`SENSORS`. Default is eq. 2.6:
            ``("sprung_acc", "spring_defl")``.
        fs: sampling rate in Hz.
        substeps: RK4 steps per sample. ``None`` uses :func:`default_substeps`, i.e.
            ``ceil(2800 / fs)`` (see :data:`STEP_RATE`). At most :data:`MAX_SUBSTEPS` per
            sample and :data:`MAX_STEP_RATE` steps per second (``substeps * fs``); more
            raise ``ValueError`` (see :func:`check_substeps`).
        method: ``"auto"`` (exact when linear, RK4 otherwise), ``"rk4"``, ``"exact"``
            (linear cars only) or ``"rk45"``: a variable-step Dormand-Prince solver at
            ``rtol`` / ``atol``, interpolated at the samples, as Simulink's default ode45
            runs a model (see :mod:`torchrr.rig._variable_step`). ``rk45`` is for
            reproducing such recordings; it is slow and not differentiable.
        rtol: relative tolerance of ``rk45`` (Simulink's default 1e-3).
        atol: absolute tolerance of ``rk45`` (scipy's default 1e-6).
        max_step: largest ``rk45`` step in seconds; ``None`` (unbounded) by default, which
            can step over a short drive feature after rest (see
            :func:`~torchrr.rig._variable_step.variable_step_states`).

    Shape:
        - Input ``u``: ``(B, 1, m)`` with ``m >= 2``.
        - Output: ``(B, len(sensors), m)``.

    Raises:
        RigDivergedError: when the RK4 state becomes non-finite (a softening spring,
            ``cubic_stiffness < 0``, under a large drive, or too few substeps).

    Example:
        >>> rig = QuarterCar(fs=200.0)
        >>> rig(torch.zeros(4, 1, 100, dtype=torch.float64)).shape
        torch.Size([4, 2, 100])
    """

    differentiable = True
    n_inputs = 1

    def __init__(
        self,
        params: QuarterCarParams | None = None,
        *,
        sensors: Iterable[str] | str = ("sprung_acc", "spring_defl"),
        fs: float,
        substeps: int | None = None,
        method: str = "auto",
        rtol: float = 1e-3,
        atol: float = 1e-6,
        max_step: float | None = None,
    ) -> None:
        super().__init__()
        if params is None:
            params = QuarterCarParams()
        if not isinstance(params, QuarterCarParams):
            raise TypeError(f"params must be QuarterCarParams, got {type(params).__name__}.")
        self.params = params
        self.fs = check_fs(fs)
        self.sensors = check_sensor_names(sensors)
        for s in self.sensors:
            check_choice(s, "sensor", SENSORS)
        self.substeps = check_substeps(
            default_substeps(self.fs) if substeps is None else substeps, self.fs
        )
        check_choice(method, "method", _METHODS)
        if method == "exact" and not params.is_linear:
            raise ValueError(
                "method='exact' needs a linear car (cubic_stiffness == 0), got cubic_stiffness="
                f"{params.cubic_stiffness}; use method='rk4' or params.linear()."
            )
        self.method = method
        self.rtol = check_positive(rtol, "rtol")
        self.atol = check_positive(atol, "atol")
        self.max_step = None if max_step is None else check_positive(max_step, "max_step")
        if method != "rk45" and (rtol, atol, max_step) != (1e-3, 1e-6, None):
            raise ValueError(
                f"rtol, atol and max_step set the variable-step solver; method={method!r} "
                "does not use them (use method='rk45')."
            )
        if method == "rk45":
            self.differentiable = False  # shadows the class attribute for this instance
        A, B, c, e, C, D, E = _matrices(params)
        idx = [SENSORS.index(s) for s in self.sensors]
        self._A, self._B = A, B
        self._C, self._D, self._E = C[idx], D[idx], E[idx]
        self._rk = LureRK4(A, B, e, c, 1.0 / self.fs, self.substeps)
        self._lure = (A, B, e, c)

    @property
    def default_cost(self) -> tuple[str, ...]:
        """The cost sensor of section 5.1 (see :func:`section_5_1_cost`)."""
        return section_5_1_cost(self.sensors)

    @property
    def uses_exact(self) -> bool:
        """True when forward uses the exact first-order-hold path."""
        return self.method == "exact" or (self.method == "auto" and self.params.is_linear)

    def _diverged(self, k: int, X: np.ndarray) -> None:
        items = np.flatnonzero(~np.isfinite(X[k]).all(axis=0)).tolist()
        raise RigDivergedError(
            f"QuarterCar state became non-finite at sample {k} (t = {k / self.fs:.6g} s, batch "
            f"item(s) {items}) with {self.params}, fs={self.fs}, substeps={self.substeps}. "
            "The response diverged: use "
            + ("a tighter rtol / atol" if self.method == "rk45" else "more substeps")
            + ", a smaller drive, or a non-negative cubic_stiffness."
        )

    def forward(self, u: Tensor) -> Tensor:
        check_drive(u, 1)
        dev, dt = u.device, u.dtype

        def t64(a: np.ndarray) -> Tensor:
            return torch.as_tensor(a, dtype=torch.float64, device=dev)

        if self.uses_exact:
            return foh_simulate(t64(self._A), t64(self._B), t64(self._C), t64(self._D), u, self.fs)
        u64 = u.to(torch.float64)
        if self.method == "rk45":
            u64 = u64.detach()  # not differentiable: no gradient, not a partial one
            states = variable_step_states(
                *self._lure,
                u64.cpu().numpy()[:, 0],
                self.fs,
                rtol=self.rtol,
                atol=self.atol,
                max_step=self.max_step,
            )
            for k in np.flatnonzero(~np.isfinite(states).all(axis=(0, 1)))[:1]:
                self._diverged(int(k), states.transpose(2, 1, 0))
            X = t64(states)
        else:
            X = rk4_states(self._rk, u64, self._diverged)  # (B, 4, m)
        z = torch.einsum("on,bnm->bom", t64(self._C), X) + t64(self._D)[None] * u64
        if np.any(self._E):
            defl = X[:, 0] - X[:, 1]
            z = z + t64(self._E)[None, :, None] * (defl * defl * defl)[:, None]
        return z.to(dt)

    def linearize(self) -> StateSpace:
        """The linearisation about rest (``x = 0``, ``u = 0``).

        The cubic force of eq. 2.3 has zero slope at zero deflection, so the result is the
        linear car (``params.linear()``) for the chosen sensors; its poles are eq. 2.10 and
        its zeros eq. 2.11 for the defaults.
        """
        return StateSpace(self._A, self._B, self._C, self._D, sensors=self.sensors)

    def extra_repr(self) -> str:
        return (
            f"fs={self.fs}, sensors={self.sensors}, substeps={self.substeps}, "
            f"method={self.method!r}, params={self.params}"
            + (
                f", rtol={self.rtol:g}, atol={self.atol:g}, max_step={self.max_step}"
                if self.method == "rk45"
                else ""
            )
        )
