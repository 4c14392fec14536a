"""Amplitude modulated pseudo random binary signal (dissertation section 4.1.1)."""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.signal import resample_poly
from scipy.stats import qmc
from torch import Tensor

from torchrr._checks import check_duration, check_fs, check_int, check_positive, check_real

from ._common import check_dtype, finish, make_generator, numpy_rng


def _lhs_levels(n: int, low: float, high: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` levels in ``[low, high)``, one in each of ``n`` equal strata, in random order."""
    try:
        sampler = qmc.LatinHypercube(d=1, rng=rng)
    except TypeError:  # scipy < 1.15 names the argument ``seed``
        sampler = qmc.LatinHypercube(d=1, seed=rng)
    levels = low + (high - low) * sampler.random(n)[:, 0]
    # qmc already permutes the strata; shuffling again keeps the random step order explicit
    # and independent of scipy's internals.
    return levels[rng.permutation(n)]


def aprbs(
    duration: float,
    fs: float,
    *,
    hold: float = 0.2,
    max_rate: float = 10.0,
    low: float = -0.1,
    high: float = 0.1,
    start: float | None = 0.0,
    batch: int = 1,
    antialias: bool = False,
    generator: torch.Generator | None = None,
    seed: int | None = None,
    dtype: torch.dtype = torch.float64,
    device: torch.device | str | None = None,
) -> Tensor:
    r"""Amplitude modulated pseudo random binary signal (APRBS), section 4.1.1.

    The signal is a sequence of ``N`` steps, each ``hold`` seconds long (the hold time
    :math:`T_h`). Step ``k`` starts at ``t = k * hold`` with a ramp of slope ``max_rate``
    (:math:`v_{\max}`, the actuator's velocity limit) from the previous level to the level
    :math:`d_k`, and holds :math:`d_k` for the rest of the step. The ``N`` levels are a
    Latin hypercube design over ``[low, high)`` (``scipy.stats.qmc.LatinHypercube``): one
    level in each of ``N`` equal strata, placed at random inside it, in random order.
    In one dimension a Latin hypercube is already evenly spread, so the distance
    optimisation mentioned in section 4.1.1 is not needed. The defaults are those of
    Table 5.1 (``T_h = 0.2 s``, ``v_max = 10 m/s``, ``u in [-0.1, 0.1] m``).

    The signal starts from ``start`` (rest, ``0.0``, by default) and ramps to the first
    level within the first step, so a rig that starts from rest sees no jump. With
    ``start=None`` the first step holds its level from ``t = 0``. The last step is cut at
    the end of the record.

    Sampling: ``m = round(duration * fs)`` samples at ``t_k = k / fs``, ``k = 0 .. m-1``;
    ``N = floor((m - 1) / (fs * hold)) + 1`` steps, the fewest that cover the record.
    Between samples the signal is piecewise linear, so consecutive samples never differ by
    more than ``max_rate / fs``.

    Where a ramp is shorter than a sample (at 50 Hz every ramp of Table 5.1 is), the
    samples of the piecewise linear signal are a staircase whose jumps all fall between
    samples ``k * fs * hold`` and the next: at 50 Hz with ``hold = 0.2 s`` on multiples of
    10, so windows at an even stride see jumps at one parity only, and their matrix loses
    half its rank. ``antialias=True`` samples the continuous signal the way an
    acquisition system would: built at ``r = ceil(2000 / fs)`` times the rate, low-passed
    at the output's Nyquist frequency and decimated (``scipy.signal.resample_poly``,
    zero phase), so the levels and step times are the same at every rate and only the
    band changes. It holds ``start`` for one extra step first (every step begins ``hold``
    later, and the levels are a Latin hypercube over the steps that follow), so that the
    zero-phase filter's spread of the first ramp does not lift the first samples off
    rest. The filter may overshoot ``[low, high]`` by a few percent of a step, and the
    ``max_rate / fs`` bound on consecutive samples by a few percent too.

    Args:
        duration: record length in seconds; ``round(duration * fs) >= 2``.
        fs: sampling rate in Hz, ``> 0``.
        hold: step length :math:`T_h` in seconds, ``>= 1 / fs``.
        max_rate: ramp slope limit in units per second (m/s for a displacement drive).
            Every ramp, including the one from ``start``, must fit inside one step:
            ``(high - low) / max_rate <= hold``.
        low: lower end of the amplitude range (m).
        high: upper end of the amplitude range (m), ``> low``.
        start: initial value, or ``None`` to start on the first level.
        batch: number of independent signals.
        antialias: sample the continuous signal through an anti-aliasing filter (above).
        generator: random source; it is advanced. See ``seed``.
        seed: seed for a fresh generator when ``generator`` is ``None``; with neither,
            torch's global generator is used. Passing both raises ``ValueError``.
        dtype: real floating output dtype (the signal is built in float64).
        device: output device.

    Returns:
        The drive signals.

    Shape:
        - Output: :math:`(B, 1, m)` with ``B = batch``, ``m = round(duration * fs)``.

    Example:
        >>> u = aprbs(26.3, 350.0, seed=0)
        >>> u.shape
        torch.Size([1, 1, 9205])
    """
    fs = check_fs(fs)
    m = check_duration(duration, fs)
    hold = check_positive(hold, "hold")
    max_rate = check_positive(max_rate, "max_rate")
    low = check_real(low, "low")
    high = check_real(high, "high")
    batch = check_int(batch, "batch", minimum=1)
    dtype = check_dtype(dtype)
    if low >= high:
        raise ValueError(f"low must be < high, got low={low} and high={high}.")
    if hold * fs < 1:
        raise ValueError(
            f"hold={hold} s is shorter than one sample (1/fs = {1 / fs:g} s); increase hold or fs."
        )
    span = high - low
    if start is not None:
        start = check_real(start, "start")
        span = max(span, abs(start - low), abs(start - high))
    if span / max_rate > hold:
        raise ValueError(
            f"A ramp of {span:g} at max_rate={max_rate} takes {span / max_rate:g} s, longer "
            f"than hold={hold} s; increase max_rate or hold, or narrow [low, high]."
        )

    gen = make_generator(generator, seed)
    rng = numpy_rng(gen)
    # Small tolerance so that a boundary landing on the last sample by rounding still counts.
    # Filtered, a ramp starting at t = 0 would already lift the first sample off ``start``:
    # the anti-aliased signal holds ``start`` for one step before the first ramp.
    lead = hold if antialias and start is not None else 0.0
    if (m - 1) / fs <= lead:
        raise ValueError(
            f"duration={duration} s leaves no step after the anti-aliased signal's lead-in of "
            f"one hold ({hold} s) at rest; lengthen it or use antialias=False."
        )
    n_steps = math.floor(((m - 1) / fs - lead) / hold + 1e-9) + 1
    factor = math.ceil(2000.0 / fs) if antialias else 1
    t = np.arange(m * factor) / (fs * factor)
    begins = lead + np.arange(n_steps) * hold
    out = np.empty((batch, m))
    for b in range(batch):
        levels = _lhs_levels(n_steps, low, high, rng)
        prev = np.concatenate(([levels[0] if start is None else start], levels[:-1]))
        # Clamp so that rounding never lets a ramp run into the next step.
        ends = np.minimum(begins + np.abs(levels - prev) / max_rate, begins + hold)
        knots_t = np.stack((begins, ends), axis=1).ravel()
        knots_u = np.stack((prev, levels), axis=1).ravel()
        fine = np.interp(t, knots_t, knots_u)
        out[b] = fine if factor == 1 else resample_poly(fine, 1, factor, padtype="edge")
    return finish(out, dtype, device)
