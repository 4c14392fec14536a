"""A variable-step reference integration of the quarter car, as a block-diagram tool runs it.

Simulink's default for a continuous model is a variable-step Dormand-Prince (ode45) solver
at a relative tolerance of 1e-3 whose output is interpolated at the requested sampling
instants. :func:`variable_step_states` does the same with ``scipy.integrate.solve_ivp``
(``RK45``, dense output), so that the simulation error such a tool leaves in its recordings
can be reproduced and its effect on the fitted maps measured. It is not differentiable.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["variable_step_states"]


def variable_step_states(
    A: np.ndarray,
    B: np.ndarray,
    e: np.ndarray,
    c: np.ndarray,
    u: np.ndarray,
    fs: float,
    *,
    rtol: float,
    atol: float,
    max_step: float | None = None,
) -> np.ndarray:
    """States of ``x' = A x + B u(t) + e (c . x)^3`` from rest, at the samples ``k / fs``.

    ``u`` is read as piecewise linear between its samples, as by the fixed-step paths.

    Args:
        A: ``(n, n)``; B: ``(n, 1)``; e: ``(n,)``; c: ``(n,)``.
        u: drives ``(batch, m)``.
        fs: sampling rate in Hz.
        rtol: the solver's relative tolerance.
        atol: its absolute tolerance.
        max_step: its largest step in seconds; ``None``: unbounded, scipy's default. At
            rest the step grows tenfold per step, so an unbounded solver can step over a
            short drive feature that follows rest (a one-sample pulse then gives no
            response at all); ``1 / fs`` keeps it from doing so.

    Returns:
        ``(batch, n, m)``; ``NaN`` from the first sample the solver could not reach.
    """
    n, m = A.shape[0], u.shape[-1]
    t = np.arange(m) / fs
    out = np.full((u.shape[0], n, m), np.nan)
    b = B[:, 0]
    for i, drive in enumerate(u):

        def rhs(time: float, x: np.ndarray, drive=drive) -> np.ndarray:
            return A @ x + b * np.interp(time, t, drive) + e * float(c @ x) ** 3

        bound = np.inf if max_step is None else max_step
        sol = solve_ivp(
            rhs, (t[0], t[-1]), np.zeros(n), dense_output=True, rtol=rtol, atol=atol, max_step=bound
        )
        reached = t <= sol.t[-1]
        out[i][:, reached] = sol.sol(t[reached])
    return out
