"""Sweep (eq. 2.7), step, dead-time padding (4.1.4), noise (eq. 5.25) and resampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchrr.signals import add_noise, aprbs, iso8608, pad, resample, step, sweep

FAST = settings(max_examples=20, deadline=None)


def _sines(t: torch.Tensor, comps) -> torch.Tensor:
    return sum(a * torch.sin(2 * math.pi * f * t + p) for a, f, p in comps)


# ----------------------------------------------------------------------------- sweep


@pytest.mark.parametrize(("f0", "f1"), [(0.1, 6.0), (8.0, 1.0)])
def test_sweep_matches_scipy_chirp(f0, f1):
    duration, fs, amp = 50.0, 100.0, 0.04
    t = np.arange(round(duration * fs)) / fs
    lin = sweep(duration, fs, f0=f0, f1=f1, amplitude=amp, method="linear")
    # scipy's chirp is a cosine; phi=-90 degrees makes it a sine.
    ref = amp * scipy.signal.chirp(t, f0, duration, f1, method="linear", phi=-90)
    np.testing.assert_allclose(lin[0, 0].numpy(), ref, atol=1e-9)
    # Eq. 2.7 as written is a linear chirp whose frequency reaches 2 f1 - f0 at t = T.
    diss = sweep(duration, fs, f0=f0, f1=f1, amplitude=amp)
    ref = amp * scipy.signal.chirp(t, f0, duration, 2 * f1 - f0, method="linear", phi=-90)
    np.testing.assert_allclose(diss[0, 0].numpy(), ref, atol=1e-9)


def test_sweep_shape_and_defaults():
    u = sweep(50.0, 100.0, batch=2)
    assert u.shape == (2, 1, 5000) and u.dtype == torch.float64
    assert torch.equal(u[0], u[1])
    assert u.abs().max() <= 0.04 and u[0, 0, 0] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"f1": 30.0}, "Nyquist"),  # eq. 2.7 reaches 2 * 30 - 0.1 Hz > 50 Hz
        ({"f0": -1.0}, "f0 must be >= 0"),
        ({"method": "log"}, "valid names are: dissertation, linear"),
        ({"fs": 0.0}, "fs must be > 0"),
        ({"duration": 0.01}, "at least 2"),
    ],
)
def test_sweep_bad_input(kwargs, match):
    args = {"duration": 10.0, "fs": 100.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        sweep(args.pop("duration"), args.pop("fs"), **args)


# ----------------------------------------------------------------------------- step


def test_step_values_and_ramp():
    fs = 100.0
    u = step(2.0, fs, amplitude=0.05, onset=0.5)[0, 0]
    t = torch.arange(200) / fs
    assert torch.all(u[t < 0.5] == 0) and torch.all(u[t >= 0.5] == 0.05)
    r = step(2.0, fs, amplitude=-0.05, onset=0.5, max_rate=1.0)[0, 0]
    assert r.diff().abs().max() <= 1.0 / fs * (1 + 1e-9)
    assert torch.all(r[t <= 0.5] == 0) and torch.all(r[t >= 0.55 + 1e-9] == -0.05)
    assert step(1.0, 10.0, batch=3).shape == (3, 1, 10)


def test_step_bad_input():
    with pytest.raises(ValueError, match="onset must be < duration"):
        step(1.0, 100.0, onset=1.0)
    with pytest.raises(ValueError, match="max_rate must be > 0"):
        step(1.0, 100.0, max_rate=0.0)
    with pytest.raises(ValueError, match="onset must be >= 0"):
        step(1.0, 100.0, onset=-0.1)


# ----------------------------------------------------------------------------- pad


def test_pad_edge_holds_end_values_and_mask():
    x = torch.randn(2, 3, 50, dtype=torch.float64)
    padded, mask = pad(x, 0.1, 100.0)
    assert padded.shape == (2, 3, 70) and mask.shape == (70,) and mask.dtype == torch.bool
    assert int(mask.sum()) == 50 and torch.equal(padded[..., mask], x)
    assert torch.all(padded[..., :10] == x[..., :1]) and torch.all(padded[..., -10:] == x[..., -1:])
    # Held ends add no jump: the largest sample step is that of the signal itself.
    assert padded.diff(dim=-1).abs().max() == x.diff(dim=-1).abs().max()


def test_pad_constant_and_asymmetric():
    x = torch.ones(1, 1, 5, dtype=torch.float32)
    padded, mask = pad(x, (0.2, 0.0), 10.0, value=0.0)
    assert padded.dtype == torch.float32
    assert padded[0, 0].tolist() == [0.0, 0.0, 1, 1, 1, 1, 1]
    assert mask.tolist() == [False, False] + [True] * 5
    same, full = pad(x, 0.0, 10.0)
    assert torch.equal(same, x) and bool(full.all())


def test_padded_rest_signals_concatenate_without_jumps():
    # A drive that starts at rest and a road that starts and ends at rest, padded with the
    # rest value, join with no jump larger than their own sample steps.
    fs = 100.0
    a = aprbs(4.0, fs, seed=0)
    a = torch.cat((a, torch.zeros(1, 1, 1, dtype=a.dtype)), dim=-1)  # return to rest
    b = iso8608(10.0, fs * 2, seed=0)[..., ::2]
    joined = torch.cat((pad(a, 0.5, fs, value=0.0)[0], pad(b, 0.5, fs, value=0.0)[0]), dim=-1)
    inner = max(a.diff(dim=-1).abs().max(), b.diff(dim=-1).abs().max())
    assert joined.diff(dim=-1).abs().max() <= inner


@pytest.mark.parametrize(
    ("x", "kwargs", "exc", "match"),
    [
        (torch.tensor([[[1.0, float("nan")]]]), {}, ValueError, "NaN or Inf"),
        (torch.tensor([[[1.0, float("inf")]]]), {}, ValueError, "NaN or Inf"),
        (torch.zeros(4, 10), {}, ValueError, "must be 3-D"),
        (np.zeros((1, 1, 4)), {}, TypeError, "torch.Tensor"),
        (torch.zeros(1, 1, 4), {"dead_time": -1.0}, ValueError, "dead_time must be >= 0"),
        (torch.zeros(1, 1, 4), {"dead_time": (1.0, 2.0, 3.0)}, ValueError, "before, after"),
        (torch.zeros(1, 1, 4), {"value": "reflect"}, ValueError, "'edge' or a number"),
        (torch.zeros(1, 1, 4), {"fs": 0.0}, ValueError, "fs must be > 0"),
    ],
)
def test_pad_bad_input(x, kwargs, exc, match):
    args = {"dead_time": 0.1, "fs": 100.0, **kwargs}
    with pytest.raises(exc, match=match):
        pad(x, args.pop("dead_time"), args.pop("fs"), **args)


# ----------------------------------------------------------------------------- noise


@FAST
@given(percent=st.sampled_from([2.0, 5.0, 20.0]), seed=st.integers(0, 2**31))
def test_noise_level_is_per_channel(percent, seed):
    g = torch.Generator().manual_seed(seed)
    scales = torch.tensor([1e-3, 1.0, 1e3], dtype=torch.float64)[None, :, None]
    t = torch.arange(20000, dtype=torch.float64) / 1000
    z = scales * torch.sin(2 * math.pi * 2 * t) + scales * torch.randn(2, 3, 20000, generator=g)
    noisy = add_noise(z, percent, seed=seed)
    e = noisy - z
    ratio = e.std(dim=-1) / z.std(dim=-1)
    torch.testing.assert_close(ratio, torch.full_like(ratio, percent / 100), rtol=0.03, atol=0)
    # 5.5 standard errors: under 1e-4 false alarms over 6 channels in 100 drawn examples.
    assert (e.mean(dim=-1).abs() < 5.5 * e.std(dim=-1) / math.sqrt(20000)).all()
    # Independent noise across channels and recordings.
    flat = (e / e.std(dim=-1, keepdim=True)).reshape(6, -1)
    corr = flat @ flat.T / flat.shape[-1]
    assert (corr - torch.eye(6, dtype=corr.dtype)).abs().max() < 0.05


def test_noise_determinism_dtype_and_no_mutation():
    z = torch.randn(2, 2, 100, generator=torch.Generator().manual_seed(0))
    z0 = z.clone()
    a = add_noise(z, 5.0, seed=1)
    assert a.dtype == torch.float32 and torch.equal(z, z0)
    assert torch.equal(a, add_noise(z, 5.0, seed=1))
    assert torch.equal(a, add_noise(z, 5.0, generator=torch.Generator().manual_seed(1)))
    assert not torch.equal(a, add_noise(z, 5.0, seed=2))
    assert torch.equal(add_noise(z, 0.0, seed=1), z)


def test_noise_scaled_on_masked_samples_is_the_same_draw_rescaled():
    """With a mask the deviation is the selected samples' (e.g. without the dead time of a
    padded record); the draw over every sample is the one without a mask."""
    g = torch.Generator().manual_seed(4)
    z = torch.randn(2, 3, 400, generator=g, dtype=torch.float64)
    z[..., :100] = 0.0  # rest before the record
    mask = torch.arange(400) >= 100
    whole, scored = add_noise(z, 5.0, seed=7), add_noise(z, 5.0, seed=7, mask=mask)
    ratio = z[..., mask].std(-1, correction=0, keepdim=True) / z.std(-1, correction=0, keepdim=True)
    torch.testing.assert_close(scored - z, (whole - z) * ratio)
    e = scored[..., mask] - z[..., mask]
    torch.testing.assert_close(
        e.std(-1) / z[..., mask].std(-1), torch.full((2, 3), 0.05, dtype=z.dtype), rtol=0.15, atol=0
    )
    assert torch.equal(add_noise(z, 5.0, seed=7, mask=torch.ones(400, dtype=torch.bool)), whole)


@pytest.mark.parametrize(
    ("mask", "exc", "match"),
    [
        (torch.ones(5), TypeError, "mask must be a boolean tensor, got torch.float32"),
        ([True] * 4, TypeError, "mask must be a boolean tensor, got list"),
        (torch.ones(5, dtype=torch.bool), ValueError, r"mask must have shape \(4,\)"),
        (torch.zeros(4, dtype=torch.bool), ValueError, "mask selects no sample"),
    ],
)
def test_noise_bad_mask(mask, exc, match):
    with pytest.raises(exc, match=match):
        add_noise(torch.randn(1, 1, 4), 2.0, mask=mask)


@pytest.mark.parametrize(
    ("z", "percent", "exc", "match"),
    [
        (torch.tensor([[[1.0, float("nan")]]]), 2.0, ValueError, "NaN or Inf"),
        (torch.zeros(10), 2.0, ValueError, "must be 3-D"),
        (torch.zeros(1, 1, 4), -2.0, ValueError, "percent must be >= 0"),
        (torch.zeros(1, 1, 4, dtype=torch.int64), 2.0, TypeError, "floating"),
        (torch.zeros(1, 1, 4), float("inf"), ValueError, "percent must be finite"),
    ],
)
def test_noise_bad_input(z, percent, exc, match):
    with pytest.raises(exc, match=match):
        add_noise(z, percent)


# ----------------------------------------------------------------------------- resample


COMPONENTS = [(0.03, 1.3, 0.2), (0.01, 17.0, 1.0), (0.005, 95.0, -0.4)]  # all below 175 Hz


def test_resample_matches_band_limited_signal_at_new_rate():
    fs_in, fs_out, m = 1000.0, 350.0, 5000
    t_in = torch.arange(m, dtype=torch.float64) / fs_in
    x = (0.05 + _sines(t_in, COMPONENTS)).expand(2, 3, m)
    y = resample(x, fs_in, fs_out)
    assert y.shape == (2, 3, math.ceil(m * 7 / 20))
    t_out = torch.arange(y.shape[-1], dtype=torch.float64) / fs_out
    ref = 0.05 + _sines(t_out, COMPONENTS)
    inner = slice(35, -35)  # the filter's edge transient, 0.1 s each side
    torch.testing.assert_close(y[..., inner], ref[inner].expand(2, 3, -1), rtol=0, atol=2e-4)


def test_resample_round_trip():
    t = torch.arange(9205, dtype=torch.float64) / 350.0  # 26.3 s at 350 Hz
    x = _sines(t, [(0.03, 1.3, 0.2), (0.01, 17.0, 1.0), (0.005, 60.0, -0.4)])[None, None]
    up = resample(x, 350.0, 1000.0)
    assert up.shape[-1] == 26300
    back = resample(up, 1000.0, 350.0)
    assert back.shape == x.shape
    torch.testing.assert_close(back[..., 20:-20], x[..., 20:-20], rtol=0, atol=2e-4)


def test_resample_suppresses_aliasing():
    fs_in, fs_out = 1000.0, 350.0
    t = torch.arange(4000, dtype=torch.float64) / fs_in
    # 300 Hz is above the new Nyquist rate (175 Hz): plain decimation would fold it to 50 Hz.
    hi = resample(torch.sin(2 * math.pi * 300.0 * t)[None, None], fs_in, fs_out)
    lo = resample(torch.sin(2 * math.pi * 50.0 * t)[None, None], fs_in, fs_out)
    inner = slice(50, -50)
    assert hi[..., inner].abs().max() < 1e-2
    t_out = torch.arange(lo.shape[-1], dtype=torch.float64) / fs_out
    ref = torch.sin(2 * math.pi * 50.0 * t_out)  # the passband tone goes through unchanged
    torch.testing.assert_close(lo[0, 0, inner], ref[inner], rtol=0, atol=5e-3)


def test_resample_dtype_device_and_identity():
    x = torch.randn(1, 2, 300, dtype=torch.float32)
    y = resample(x, 300.0, 200.0)
    assert y.dtype == torch.float32 and y.device == x.device and y.shape == (1, 2, 200)
    same = resample(x, 300.0, 300.0)
    assert torch.equal(same, x) and same.data_ptr() != x.data_ptr()


@pytest.mark.parametrize(
    ("x", "fs_in", "fs_out", "exc", "match"),
    [
        (torch.tensor([[[1.0, float("nan")]]]), 100.0, 50.0, ValueError, "NaN or Inf"),
        (torch.zeros(3, 10), 100.0, 50.0, ValueError, "must be 3-D"),
        (torch.zeros(1, 1, 10), 0.0, 50.0, ValueError, "fs_in must be > 0"),
        (torch.zeros(1, 1, 10), 100.0, -5.0, ValueError, "fs_out must be > 0"),
        (torch.zeros(1, 1, 10), 100.0, 100.0 * math.sqrt(2), ValueError, "max_denominator"),
    ],
)
def test_resample_bad_input(x, fs_in, fs_out, exc, match):
    with pytest.raises(exc, match=match):
        resample(x, fs_in, fs_out)
