"""APRBS (section 4.1.1): sample count, determinism, LHS levels, ramps and hold times."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from torchrr.signals import aprbs

FAST = settings(max_examples=25, deadline=None)


def _step_levels(u: torch.Tensor, fs: float, hold: float, n_steps: int) -> torch.Tensor:
    """Value at the last sample of each step: the held level (the ramp fits in one step)."""
    last = [min(round((k + 1) * hold * fs) - 1, u.shape[-1] - 1) for k in range(n_steps)]
    return u[..., last]


@pytest.mark.parametrize(("duration", "fs", "m"), [(26.3, 350.0, 9205), (15.9, 1000.0, 15900)])
def test_shape_dtype_and_sample_count(duration, fs, m):
    u = aprbs(duration, fs, seed=0, batch=3)
    assert u.shape == (3, 1, m)
    assert u.dtype == torch.float64


@FAST
@given(duration=st.floats(0.05, 5.0), fs=st.floats(20.0, 400.0))
def test_sample_count_is_round_duration_times_fs(duration, fs):
    assume(round(duration * fs) >= 2)
    u = aprbs(duration, fs, hold=0.05, max_rate=100.0, seed=1)
    assert u.shape[-1] == round(duration * fs)


def test_same_seed_same_signal_and_generator_equivalence():
    a = aprbs(5.0, 200.0, seed=7, batch=2)
    b = aprbs(5.0, 200.0, seed=7, batch=2)
    c = aprbs(5.0, 200.0, generator=torch.Generator().manual_seed(7), batch=2)
    assert torch.equal(a, b)
    assert torch.equal(a, c)
    assert not torch.equal(a, aprbs(5.0, 200.0, seed=8, batch=2))
    assert not torch.equal(a[0], a[1])  # batch items are independent draws


def test_global_generator_is_used_without_seed():
    torch.manual_seed(3)
    a = aprbs(2.0, 100.0)
    torch.manual_seed(3)
    assert torch.equal(a, aprbs(2.0, 100.0))


def test_generator_is_advanced():
    g = torch.Generator().manual_seed(0)
    assert not torch.equal(aprbs(2.0, 100.0, generator=g), aprbs(2.0, 100.0, generator=g))


def test_float32_is_the_rounded_float64_signal():
    a = aprbs(3.0, 100.0, seed=2)
    b = aprbs(3.0, 100.0, seed=2, dtype=torch.float32)
    assert b.dtype == torch.float32
    assert torch.equal(b, a.float())


@FAST
@given(
    n_steps=st.integers(2, 60),
    hold=st.sampled_from([0.05, 0.1, 0.2]),
    low=st.floats(-1.0, 0.5),
    width=st.floats(0.01, 1.0),
    seed=st.integers(0, 2**31),
)
def test_levels_are_latin_hypercube_stratified(n_steps, hold, low, width, seed):
    fs = 1000.0
    high = low + width
    max_rate = 2 * width / hold  # ramps take at most half a step
    u = aprbs(
        n_steps * hold, fs, hold=hold, max_rate=max_rate, low=low, high=high, start=None, seed=seed
    )
    levels = _step_levels(u, fs, hold, n_steps)[0, 0]
    strata = torch.floor((levels - low) / width * n_steps).long()
    # One level in each of the n_steps equal strata of [low, high).
    assert sorted(strata.tolist()) == list(range(n_steps))


def test_step_order_is_random():
    fs, hold, n = 100.0, 0.2, 50
    levels = _step_levels(aprbs(n * hold, fs, seed=0, batch=4), fs, hold, n)[:, 0]
    # Sorted order would give increasing levels; a random order has many descents.
    descents = (levels.diff(dim=-1) < 0).sum(dim=-1)
    assert bool((descents > n // 4).all())
    assert not torch.equal(levels[0].argsort(), levels[1].argsort())


@FAST
@given(
    fs=st.floats(50.0, 2000.0),
    max_rate=st.floats(1.0, 50.0),
    seed=st.integers(0, 2**31),
)
def test_ramps_respect_max_rate(fs, max_rate, seed):
    hold = max(0.2, 2 * 0.2 / max_rate, 1 / fs)
    u = aprbs(3.0, fs, hold=hold, max_rate=max_rate, seed=seed, batch=2)
    slope = u.diff(dim=-1).abs().max() * fs
    assert slope <= max_rate * (1 + 1e-9)


def test_ramps_run_at_max_rate():
    fs, max_rate = 1000.0, 10.0
    u = aprbs(20.0, fs, max_rate=max_rate, seed=4)
    d = u.diff(dim=-1).abs()[0, 0]
    moving = d[d > 0] * fs
    # Inside a ramp every sample step moves at exactly max_rate; only the two samples that
    # straddle a ramp's start or end move less.
    at_rate = torch.isclose(moving, torch.tensor(max_rate, dtype=moving.dtype), rtol=1e-9)
    assert at_rate.float().mean() > 0.5
    assert moving.max() == pytest.approx(max_rate, rel=1e-9)


def test_hold_durations():
    fs, hold, max_rate, n = 500.0, 0.2, 10.0, 40
    u = aprbs(n * hold, fs, hold=hold, max_rate=max_rate, seed=5)[0, 0]
    per = round(hold * fs)
    levels = _step_levels(u[None, None], fs, hold, n)[0, 0]
    prev = torch.cat((torch.zeros(1, dtype=u.dtype), levels[:-1]))
    for k in range(n):
        seg = u[k * per : (k + 1) * per]
        ramp_samples = math.ceil(abs(float(levels[k] - prev[k])) / max_rate * fs)
        # After its ramp each step holds its level to the end of the step.
        assert torch.all(seg[ramp_samples:] == levels[k])
        plateau = int((seg == levels[k]).sum())
        assert plateau >= per - ramp_samples
    # Level changes start only on step boundaries k * hold.
    change = (u.diff() != 0).nonzero().flatten() + 1
    starts = change[torch.cat((torch.tensor([True]), change.diff() > 1))]
    assert all(int(s) % per in (0, 1) for s in starts)


def test_starts_from_rest_or_on_first_level():
    u = aprbs(2.0, 100.0, seed=0)
    assert u[0, 0, 0] == 0.0
    v = aprbs(2.0, 100.0, start=None, seed=0)[0, 0]
    assert torch.all(v[:20] == v[0]) and v[0] != 0.0


def test_range():
    u = aprbs(10.0, 200.0, low=-0.05, high=0.15, seed=1, batch=3)
    assert u.min() >= -0.05 and u.max() < 0.15


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"fs": 0.0}, ValueError, "fs must be > 0"),
        ({"fs": -5.0}, ValueError, "fs must be > 0"),
        ({"duration": 0.001}, ValueError, "at least 2"),
        ({"duration": -1.0}, ValueError, "duration must be > 0"),
        ({"low": 0.1, "high": 0.1}, ValueError, "low must be < high"),
        ({"low": 0.2, "high": 0.1}, ValueError, "low must be < high"),
        ({"hold": 0.0}, ValueError, "hold must be > 0"),
        ({"hold": 0.001}, ValueError, "shorter than one sample"),
        ({"max_rate": 0.0}, ValueError, "max_rate must be > 0"),
        ({"max_rate": 0.5}, ValueError, "longer than hold"),
        ({"low": float("nan")}, ValueError, "low must be finite"),
        ({"seed": 1, "generator": torch.Generator()}, ValueError, "not both"),
        ({"generator": 3}, TypeError, "torch.Generator"),
        ({"batch": 0}, ValueError, "batch must be >= 1"),
        ({"dtype": torch.int64}, TypeError, "floating"),
        ({"hold": "0.2"}, TypeError, "real number"),
    ],
)
def test_bad_input(kwargs, exc, match):
    args = {"duration": 2.0, "fs": 100.0, **kwargs}
    with pytest.raises(exc, match=match):
        aprbs(args.pop("duration"), args.pop("fs"), **args)


def _rank_of_windows(u: torch.Tensor, size: int, stride: int) -> int:
    windows = u[0, 0].unfold(0, size, stride)
    return int(torch.linalg.matrix_rank(windows - windows.mean(0)))


def test_antialias_removes_the_staircase_parity_at_even_strides():
    # 50 Hz, hold 0.2 s: every jump of the plain staircase falls after a multiple of 10
    # samples, so stride-2 windows of 6 s hold only half as many independent rows.
    plain = aprbs(26.3, 50.0, seed=0)
    smooth = aprbs(26.3, 50.0, seed=0, antialias=True)
    size = 300
    assert _rank_of_windows(plain, size, 1) == size
    assert _rank_of_windows(plain, size, 2) <= size // 2 + 1
    assert _rank_of_windows(smooth, size, 2) == size


def test_antialias_is_one_continuous_signal_at_every_rate():
    fast = aprbs(26.3, 100.0, seed=3, antialias=True)
    slow = aprbs(26.3, 50.0, seed=3, antialias=True)
    import scipy.signal

    decimated = scipy.signal.resample_poly(fast[0, 0].numpy(), 1, 2, padtype="edge")
    interior = slice(10, -10)
    gap = abs(decimated[interior] - slow[0, 0].numpy()[interior]).max()
    assert gap < 0.005 * 0.2  # 0.5 % of the amplitude span, against steps of up to 100 %
    # At rest for one step, then a Latin hypercube: every stratum's level is held once.
    assert float(slow[..., :5].abs().max()) < 1e-3 * 0.2
    # From 2 kHz nothing is filtered: one hold at rest, then a Latin hypercube over the
    # steps that follow, every stratum held once (the last step cut by the record's end).
    fine = aprbs(5.0, 2000.0, seed=3, antialias=True)[0, 0]
    assert not fine[:400].any()
    n_steps = math.floor(((fine.numel() - 1) / 2000.0 - 0.2) / 0.2 + 1e-9) + 1
    held = torch.cat([fine[799::400][: n_steps - 1], fine[-1:]])
    strata = torch.floor((held + 0.1) / 0.2 * n_steps).long()
    assert sorted(strata.tolist()) == list(range(n_steps))
    with pytest.raises(ValueError, match="leaves no step"):
        aprbs(0.2, 50.0, antialias=True)
