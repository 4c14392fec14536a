"""Numerical integration of measured signals (dissertation section 5.6).

The integration study of section 5.6 (Tables 5.17-5.18) measures the accelerations of both
masses and turns them into velocities and displacements by numerical integration, so that a
windowed inverse model can be fed states that would otherwise need implicit integration.
Integration accumulates any offset or noise in the integrand as drift; :func:`integrate`
offers the usual counter-measures per integration stage, chosen by the caller:

- ``"none"``: plain cumulative trapezoid from ``initial``;
- ``"mean"``: remove the integrand's mean over the record first (weighted as the trapezoid
  rule weights it), so the integral ends exactly where it started. Right for records that
  start and end at rest (velocity from an acceleration padded with dead time, section
  4.1.4), wrong where the integral truly changes over the record (a displacement that
  settles at a new level);
- ``"linear"``: remove the least-squares straight line from the integral afterwards. This
  suppresses the ramp that a constant offset leaves, but also a genuine trend.

None of them removes the random-walk part of integrated white noise; that drift is what
section 5.6.2 reports for the noisy displacement case.

The rule matters at low sampling rates. The trapezoid rule's transfer function
``(h / 2) (1 + z^-1) / (1 - z^-1)`` has a zero at the Nyquist frequency, so undoing it, which
an inverse model fed integrated signals must do, needs a filter with a pole at ``z = -1``:
an infinitely long, alternating impulse response that no short window holds. The rectangle
rule ``y_k = y_{k-1} + h x_k``, ``h / (1 - z^-1)``, is undone by the two-sample difference
``(1 - z^-1) / h``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from torchrr._checks import check_fs, check_int, check_real, check_signal

#: Drift treatments accepted by :func:`integrate`.
DETREND_METHODS = ("none", "mean", "linear")
#: Integration rules accepted by :func:`integrate`.
RULES = ("trapezoid", "rectangle")


def cumulative_trapezoid(x: Tensor, fs: float, *, initial: float = 0.0) -> Tensor:
    r"""Cumulative trapezoidal integral over time, starting from ``initial`` at ``t_0``.

    :math:`y_0 = y(t_0)`, :math:`y_k = y_{k-1} + \frac{h}{2}(x_{k-1} + x_k)` with
    :math:`h = 1/f_s`, the same values as ``scipy.integrate.cumulative_trapezoid(x, dx=h,
    initial=0) + initial``.

    Args:
        x: batch-first signals, finite.
        fs: sampling rate in Hz, ``> 0``.
        initial: value of the integral at the first sample.

    Returns:
        The integral, in the dtype and device of ``x``.

    Shape:
        - x: :math:`(B, C, m)`; output: :math:`(B, C, m)`.

    Example:
        >>> x = torch.ones(1, 1, 5, dtype=torch.float64)
        >>> cumulative_trapezoid(x, 4.0)[0, 0].tolist()
        [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    return _cumulative(
        x, fs, initial, lambda v, f: torch.cumsum(0.5 * (v[..., 1:] + v[..., :-1]) / f, dim=-1)
    )


def cumulative_rectangle(x: Tensor, fs: float, *, initial: float = 0.0) -> Tensor:
    r"""Cumulative rectangle-rule integral: :math:`y_0 = y(t_0)`, :math:`y_k = y_{k-1} + h x_k`.

    Args:
        x: batch-first signals, finite.
        fs: sampling rate in Hz, ``> 0``.
        initial: value of the integral at the first sample.

    Returns:
        The integral, in the dtype and device of ``x``.

    Shape:
        - x: :math:`(B, C, m)`; output: :math:`(B, C, m)`.

    Example:
        >>> x = torch.ones(1, 1, 5, dtype=torch.float64)
        >>> cumulative_rectangle(x, 4.0)[0, 0].tolist()
        [0.0, 0.25, 0.5, 0.75, 1.0]
    """
    return _cumulative(x, fs, initial, lambda v, f: torch.cumsum(v[..., 1:], dim=-1) / f)


def _cumulative(x: Tensor, fs: float, initial: float, running) -> Tensor:
    """``initial``, then ``initial`` plus ``running(x, fs)``, the integral at samples 1..m-1."""
    check_signal(x, "x")
    fs = check_fs(fs)
    initial = check_real(initial, "initial")
    head = x.new_full((*x.shape[:-1], 1), initial)
    return torch.cat((head, initial + running(x, fs)), dim=-1)


def _rectangle_mean(y: Tensor) -> Tensor:
    """The mean of the samples the rectangle rule sums, so that the integral ends at 0."""
    return y[..., 1:].mean(-1, keepdim=True)


def _trapezoid_mean(y: Tensor) -> Tensor:
    """The record mean in the trapezoid rule's weights, so that the integral ends at 0."""
    m = y.shape[-1]
    total = y.sum(-1, keepdim=True) - 0.5 * (y[..., :1] + y[..., -1:])
    return total / (m - 1)


def _remove_line(y: Tensor) -> Tensor:
    """Subtract each channel's least-squares straight line over time."""
    m = y.shape[-1]
    t = torch.arange(m, dtype=y.dtype, device=y.device)
    t = t - t.mean()
    denom = (t * t).sum().clamp_min(torch.finfo(y.dtype).tiny)
    slope = (y * t).sum(-1, keepdim=True) / denom
    return y - y.mean(-1, keepdim=True) - slope * t


def integrate(
    x: Tensor,
    fs: float,
    *,
    order: int = 1,
    detrend: str | Sequence[str] = "none",
    rule: str = "trapezoid",
) -> Tensor:
    """Integrate signals ``order`` times over time, with a drift treatment per stage.

    Each stage is a :func:`cumulative_trapezoid` (or, with ``rule="rectangle"``, a
    :func:`cumulative_rectangle`) starting at 0, preceded (``"mean"``) or
    followed (``"linear"``) by the treatment the module docstring describes. Acceleration
    to displacement is ``order=2``, e.g. ``detrend=("mean", "none")`` for records that start
    and end at rest but settle at a new position.

    Args:
        x: batch-first signals, finite (e.g. accelerations in m/s^2).
        fs: sampling rate in Hz, ``> 0``.
        order: number of integrations, ``>= 1``.
        detrend: one of :data:`DETREND_METHODS` for every stage, or one per stage.
        rule: one of :data:`RULES` (see the module docstring).

    Returns:
        The ``order``-fold integral, in the dtype and device of ``x``.

    Raises:
        ValueError: for an unknown ``detrend`` (the message lists the valid ones) or a
            sequence whose length differs from ``order``.

    Shape:
        - x: :math:`(B, C, m)`; output: :math:`(B, C, m)`.

    Example:
        >>> fs = 100.0
        >>> t = torch.arange(200, dtype=torch.float64) / fs
        >>> a = torch.cos(2 * torch.pi * t)[None, None]
        >>> v = integrate(a, fs, detrend="mean")
        >>> v.shape
        torch.Size([1, 1, 200])
    """
    check_signal(x, "x")
    fs = check_fs(fs)
    order = check_int(order, "order", minimum=1)
    stages = [detrend] * order if isinstance(detrend, str) else list(detrend)
    if len(stages) != order:
        raise ValueError(
            f"detrend has {len(stages)} entries but order={order}; give one method or one per "
            "integration stage."
        )
    for method in stages:
        if method not in DETREND_METHODS:
            raise ValueError(
                f"Unknown detrend method {method!r}; valid methods: {', '.join(DETREND_METHODS)}."
            )
    if rule not in RULES:
        raise ValueError(f"Unknown integration rule {rule!r}; valid rules: {', '.join(RULES)}.")
    step, mean = (
        (cumulative_trapezoid, _trapezoid_mean)
        if rule == "trapezoid"
        else (cumulative_rectangle, _rectangle_mean)
    )
    y = x
    for method in stages:
        if method == "mean":
            y = y - mean(y)
        y = step(y, fs)
        if method == "linear":
            y = _remove_line(y)
    return y
