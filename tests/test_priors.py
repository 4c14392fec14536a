"""Tests for the a priori hyper-parameters of dissertation chapter 6 (``torchrr.priors``)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import scipy.signal
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchrr.priors import (
    PriorReport,
    StepResponse,
    autocorrelation_frequency,
    correlation,
    correlation_window_length,
    step_response_times,
    suggest,
)
from torchrr.rig import QuarterCar, QuarterCarParams

FS = 1000.0
SAMPLE = 1.0 / FS


@pytest.fixture(scope="module")
def linear_default() -> dict[str, StepResponse]:
    return step_response_times(QuarterCarParams().linear(), fs=FS, duration=3.0)


def hand_built_linear_car(p: QuarterCarParams) -> scipy.signal.StateSpace:
    """Linear quarter car written out from eqs. 2.1-2.4 (k_NL = 0), independent of torchrr.

    State ``[z_A, dz_A/dt, z_R, dz_R/dt]``; outputs the absolute displacements z_A, z_R.
    """
    MA, MR, kA, kR, bA = 70.0, 12.0, 1.6e3, p.tyre_stiffness, p.damping
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-kA / MA, -bA / MA, kA / MA, bA / MA],
            [0.0, 0.0, 0.0, 1.0],
            [kA / MR, bA / MR, -(kA + kR) / MR, -bA / MR],
        ]
    )
    B = np.array([[0.0], [0.0], [0.0], [kR / MR]])
    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return scipy.signal.StateSpace(A, B, C, np.zeros((2, 1)))


def figures_from_fine_grid(t: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """T_c, t_95 and t_99 of a unit step response read off a very fine time grid."""
    t_c = t[np.argmax(y >= 0.63)]
    t95 = t[np.nonzero(np.abs(y - 1.0) > 0.05)[0][-1]]
    t99 = t[np.nonzero(np.abs(y - 1.0) > 0.01)[0][-1]]
    return float(t_c), float(t95), float(t99)


# --------------------------------------------------------------------------- step test


# Table 6.4, linear case, b_A = 500: (t_95, t_99) per mass.
TABLE_6_4_LINEAR = {"unsprung": (0.14, 0.31), "sprung": (0.90, 1.09)}


@pytest.mark.parametrize("mass", ["unsprung", "sprung"])
def test_linear_default_settling_times_match_table_6_4(linear_default, mass):
    t95, t99 = TABLE_6_4_LINEAR[mass]
    rec = linear_default[mass]
    assert rec.settling_95 == pytest.approx(t95, abs=0.01)
    assert rec.settling_99 == pytest.approx(t99, abs=0.01)


# Table 6.2, linear case, k_R = 80e3: f_step per mass and the T_c it stands for.
TABLE_6_2_LINEAR = {"unsprung": (62.50, 0.016), "sprung": (8.70, 0.115)}


@pytest.mark.parametrize("mass", ["unsprung", "sprung"])
def test_linear_default_time_constants_match_table_6_2(linear_default, mass):
    f_step, t_c = TABLE_6_2_LINEAR[mass]
    rec = linear_default[mass]
    assert rec.time_constant == pytest.approx(t_c, abs=SAMPLE)
    assert rec.frequency == pytest.approx(1.0 / rec.time_constant)
    # One sample of T_c, expressed as a frequency band around the table's f_step.
    assert 1.0 / (1.0 / f_step + SAMPLE) <= rec.frequency <= 1.0 / (1.0 / f_step - SAMPLE)


@pytest.mark.parametrize("tyre_stiffness, damping", [(80e3, 500.0), (20e3, 500.0), (80e3, 2000.0)])
def test_step_figures_match_scipy_reference(tyre_stiffness, damping):
    p = dataclasses.replace(
        QuarterCarParams(), tyre_stiffness=tyre_stiffness, damping=damping
    ).linear()
    sys = hand_built_linear_car(p)
    # The rig's response to a constant drive is the ideal step response from t = 0.
    t_coarse = np.arange(3000) / FS
    _, ref = scipy.signal.step(sys, T=t_coarse)
    drive = torch.full((1, 1, 3000), 1.0, dtype=torch.float64)
    z = QuarterCar(p, sensors=("sprung_disp", "unsprung_disp"), fs=FS)(drive)[0].numpy()
    np.testing.assert_allclose(z.T, ref, atol=1e-9)
    # Figures against a 50 kHz reading of the scipy step response.
    t_fine = np.arange(100_001) * 2e-5
    _, fine = scipy.signal.step(sys, T=t_fine)
    res = step_response_times(p, fs=FS, duration=3.0)
    for col, mass in enumerate(("sprung", "unsprung")):
        t_c, t95, t99 = figures_from_fine_grid(t_fine, fine[:, col])
        assert res[mass].time_constant == pytest.approx(t_c, abs=1e-4)
        assert res[mass].settling_95 == pytest.approx(t95, abs=1e-4)
        assert res[mass].settling_99 == pytest.approx(t99, abs=1e-4)


@pytest.mark.parametrize("amplitude", [-0.05, 0.01, 0.2])
def test_linear_step_figures_do_not_depend_on_amplitude(linear_default, amplitude):
    res = step_response_times(QuarterCarParams().linear(), fs=FS, amplitude=amplitude, duration=3.0)
    for mass in ("sprung", "unsprung"):
        for name, value in res[mass].to_dict().items():
            assert value == pytest.approx(getattr(linear_default[mass], name), rel=1e-9)


def test_step_figures_depend_little_on_fs(linear_default):
    # Crossings are interpolated, so a coarser rate changes them by far less than a sample.
    res = step_response_times(QuarterCarParams().linear(), fs=250.0, duration=3.0)
    for mass in ("sprung", "unsprung"):
        assert res[mass].time_constant == pytest.approx(
            linear_default[mass].time_constant, abs=5e-4
        )
        assert res[mass].settling_99 == pytest.approx(linear_default[mass].settling_99, abs=1e-3)


def test_nonlinear_default_is_consistent_with_tables_at_the_default_amplitude():
    # The dissertation does not state its step height; the default (0.2 m) was inferred from
    # these rows, so this guards that inference (six figures from one choice), nothing more.
    res = step_response_times(QuarterCarParams(), fs=FS, duration=4.0)
    assert res["unsprung"].settling_95 == pytest.approx(0.95, abs=0.01)  # Table 6.4, b_A = 500
    assert res["unsprung"].settling_99 == pytest.approx(1.19, abs=0.01)
    assert res["sprung"].settling_95 == pytest.approx(1.57, abs=0.01)
    assert res["sprung"].settling_99 == pytest.approx(2.22, abs=0.01)
    assert res["unsprung"].time_constant == pytest.approx(1 / 55.56, abs=SAMPLE)  # Table 6.2
    assert res["sprung"].time_constant == pytest.approx(1 / 21.28, abs=SAMPLE)


def test_step_record_is_frozen(linear_default):
    with pytest.raises(dataclasses.FrozenInstanceError):
        linear_default["sprung"].time_constant = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fs": 0.0}, r"fs must be > 0"),
        ({"fs": -10.0}, r"fs must be > 0"),
        ({"fs": FS, "amplitude": 0.0}, r"amplitude must be nonzero"),
        ({"fs": FS, "duration": 0.5}, r"still outside .* band .* increase duration"),
    ],
)
def test_step_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        step_response_times(QuarterCarParams().linear(), **kwargs)


# --------------------------------------------------------------------------- correlation


def eq_6_1_reference(x: np.ndarray, y: np.ndarray, lags: int) -> np.ndarray:
    """Eq. 6.1 written out lag by lag."""
    xc, yc = x - x.mean(), y - y.mean()
    den = np.sqrt((xc**2).sum()) * np.sqrt((yc**2).sum())
    return np.array([(xc[: len(x) - tau] * yc[tau:]).sum() / den for tau in range(lags + 1)])


def test_correlation_matches_eq_6_1():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(3, 2, 97, dtype=torch.float64, generator=g)
    y = torch.randn(3, 2, 97, dtype=torch.float64, generator=g) + 0.5 * x
    phi = correlation(x, y, 40)
    assert phi.shape == (3, 2, 41)
    for b in range(3):
        for c in range(2):
            ref = eq_6_1_reference(x[b, c].numpy(), y[b, c].numpy(), 40)
            np.testing.assert_allclose(phi[b, c].numpy(), ref, atol=1e-12)
    assert correlation(x, x)[..., 0] == pytest.approx(torch.ones(3, 2, dtype=torch.float64))


def sinusoids(freqs: list[float], m: int, fs: float, offset: float = 0.0) -> torch.Tensor:
    t = torch.arange(m, dtype=torch.float64) / fs
    return torch.stack([offset + torch.sin(2 * math.pi * f * t) for f in freqs])


def test_autocorrelation_of_sinusoid_has_first_minimum_at_half_period():
    # Periods of 200, 80 and 50 samples: first minimum at 100, 40 and 25 samples, so the
    # suggestion 1 / lag is twice the sinusoid's frequency.
    freqs = [5.0, 12.5, 20.0]
    z = sinusoids(freqs, 2000, FS)
    f = autocorrelation_frequency(z, FS)
    assert f.shape == (3,)
    assert f.dtype == torch.float64
    torch.testing.assert_close(f, torch.tensor([10.0, 25.0, 40.0], dtype=torch.float64))


def test_squared_autocorrelation_of_sinusoid_removes_offset_then_squares():
    # sin^2 = (1 - cos(2 w t)) / 2: first minimum at a quarter period, whatever the offset.
    z = sinusoids([5.0, 12.5], 2000, FS, offset=3.0)
    f = autocorrelation_frequency(z, FS, squared=True)
    torch.testing.assert_close(f, torch.tensor([20.0, 50.0], dtype=torch.float64))


def test_autocorrelation_batch_consistency_and_float32():
    z = torch.stack([sinusoids([5.0, 20.0], 2000, FS), sinusoids([12.5, 5.0], 2000, FS)])
    f = autocorrelation_frequency(z, FS)
    assert f.shape == (2, 2)
    for b in range(2):
        torch.testing.assert_close(f[b], autocorrelation_frequency(z[b], FS))
    f32 = autocorrelation_frequency(z.float(), FS)
    assert f32.dtype == torch.float32
    torch.testing.assert_close(f32, f.float())


@settings(max_examples=25, deadline=None)
@given(half_period=st.integers(5, 60), phase=st.floats(0.0, 2 * math.pi))
def test_autocorrelation_sinusoid_property(half_period, phase):
    fs = 100.0
    m = 40 * half_period + 7  # about 20 periods, not a whole number of them
    t = torch.arange(m, dtype=torch.float64)
    z = torch.sin(math.pi * t / half_period + phase)[None]
    lag = fs / float(autocorrelation_frequency(z, fs)[0])
    assert abs(lag - half_period) <= 1.0


# --------------------------------------------------------------------------- window length


def test_correlation_window_of_fir_response_is_its_length():
    # An impulse through a moving sum of L taps: |phi(u, z)| ~ 1/sqrt(L) for lags < L, and
    # ~ sqrt(L)/N (from the means) afterwards, far inside the band 1.96/sqrt(N).
    fs, n = 100.0, 4000
    u = torch.zeros(1, n, dtype=torch.float64)
    u[0, 0] = 1.0
    z = torch.zeros(2, n, dtype=torch.float64)
    z[0, :50] = 1.0
    z[1, :120] = 1.0
    t_w = correlation_window_length(u, z, fs)
    assert t_w.shape == (1, 2)
    torch.testing.assert_close(t_w, torch.tensor([[0.5, 1.2]], dtype=torch.float64))
    batched = correlation_window_length(u[None].repeat(3, 1, 1), z[None].repeat(3, 1, 1), fs)
    assert batched.shape == (3, 1, 2)
    torch.testing.assert_close(batched[1], t_w)


def test_correlation_window_matches_direct_rule():
    g = torch.Generator().manual_seed(1)
    n = 300
    u = torch.randn(1, n, dtype=torch.float64, generator=g)
    kernel = 0.9 ** torch.arange(40, dtype=torch.float64)
    z = torch.nn.functional.conv1d(
        torch.nn.functional.pad(u[None], (39, 0)), kernel.flip(0)[None, None]
    )[0]
    phi = eq_6_1_reference(u[0].numpy(), z[0].numpy(), n - 1)
    outside = np.nonzero(np.abs(phi) > 1.96 / math.sqrt(n))[0]
    expected = (outside[-1] + 1) / 50.0
    assert float(correlation_window_length(u, z, 50.0)[0, 0]) == pytest.approx(expected)


# --------------------------------------------------------------------------- report


@pytest.fixture(scope="module")
def quarter_car_test():
    from torchrr.signals import aprbs

    fs = 200.0
    u = aprbs(8.0, fs, seed=3)
    sensors = ("sprung_acc", "spring_defl")
    z = QuarterCar(QuarterCarParams().linear(), sensors=sensors, fs=fs)(u)
    return u, z, fs, sensors


def test_suggest_applies_the_rules_of_thumb(quarter_car_test, linear_default):
    u, z, fs, sensors = quarter_car_test
    report = suggest(u, z, fs, sensors=sensors, step=linear_default)
    assert isinstance(report, PriorReport)
    f_sq = autocorrelation_frequency(z, fs, squared=True)
    t_uz = correlation_window_length(u, z, fs)
    assert report.sampling_rate == pytest.approx(10 * float(f_sq.max()))
    assert report.window_length == pytest.approx(float(t_uz.max()) / 2)
    assert report.window_samples == round(report.window_length * report.sampling_rate)
    assert list(report.squared_autocorrelation) == list(sensors)
    assert report.step["sprung"]["settling_99"] == linear_default["sprung"].settling_99
    text = str(report)
    for needle in ("sampling rate", "window length", "spring_defl", "Section 6.1.3", "6.2.2"):
        assert needle in text
    back = json.loads(report.to_json())
    assert back == report.to_dict()
    assert set(back["rules"]) >= {"sampling_rate", "window_length", "settling", "time_constant"}


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("fs", [0.0, -1.0])
def test_correlation_tests_reject_nonpositive_fs(fs):
    z = sinusoids([5.0], 500, FS)
    with pytest.raises(ValueError, match=r"fs must be > 0"):
        autocorrelation_frequency(z, fs)
    with pytest.raises(ValueError, match=r"fs must be > 0"):
        correlation_window_length(z, z, fs)
    with pytest.raises(ValueError, match=r"fs must be > 0"):
        suggest(z, z, fs)


def test_constant_signal_is_rejected():
    z = torch.stack(
        [
            torch.sin(torch.arange(500.0, dtype=torch.float64) / 10),
            torch.full((500,), 2.0, dtype=torch.float64),
        ]
    )
    with pytest.raises(
        ValueError, match=r"z is constant along time in \(batch, channel\) \[\(0, 1\)\]"
    ):
        autocorrelation_frequency(z, FS)
    with pytest.raises(ValueError, match=r"z is constant along time"):
        correlation_window_length(z[:1], z, FS)
    with pytest.raises(ValueError, match=r"x is constant"):
        correlation(torch.zeros(10, dtype=torch.float64), torch.ones(10, dtype=torch.float64))


def test_signal_too_short_for_requested_lags():
    z = sinusoids([5.0], 500, FS)  # 0.5 s
    with pytest.raises(ValueError, match=r"too short for the requested lags"):
        autocorrelation_frequency(z, FS, max_lag=1.0)
    with pytest.raises(ValueError, match=r"too short for the requested lags"):
        correlation_window_length(z, z, FS, max_lag=0.6)
    with pytest.raises(ValueError, match=r"no minimum within max_lag"):
        autocorrelation_frequency(z, FS, max_lag=0.05)  # the minimum is at 0.1 s
    with pytest.raises(ValueError, match=r"still outside the 95% band"):
        correlation_window_length(z, z, FS, max_lag=0.04)  # phi = cos(0.4 pi) there
    with pytest.raises(ValueError, match=r"lags must be an integer"):
        correlation(z, z, 500)


def test_shape_errors():
    z = sinusoids([5.0], 500, FS)
    with pytest.raises(ValueError, match=r"must be \(C, m\) or batch-first"):
        autocorrelation_frequency(z[0], FS)
    with pytest.raises(ValueError, match=r"same batch and sample count"):
        correlation_window_length(z, z[:, :400], FS)
    with pytest.raises(ValueError, match=r"one recording"):
        suggest(z[None].repeat(2, 1, 1), z[None].repeat(2, 1, 1), FS)
    with pytest.raises(ValueError, match=r"sensors must name the 1 channel"):
        suggest(z, z, FS, sensors=("a", "b"))


# --------------------------------------------------------------------------- window: bands


def fir_response(u: torch.Tensor, taps: int) -> torch.Tensor:
    """z(k) = u(k) + ... + u(k - taps + 1), zero initial history; (C, N) -> (C, N)."""
    kernel = torch.ones(1, 1, taps, dtype=u.dtype)
    return torch.nn.functional.conv1d(torch.nn.functional.pad(u[:, None], (taps - 1, 0)), kernel)[
        :, 0
    ]


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("taps", [10, 40])
def test_bartlett_window_of_fir_driven_by_white_noise_is_its_length(seed, taps):
    g = torch.Generator().manual_seed(seed)
    u = torch.randn(1, 4000, dtype=torch.float64, generator=g)
    z = fir_response(u, taps)
    t_w = float(correlation_window_length(u, z, FS, method="bartlett")[0, 0])
    assert abs(t_w * FS - taps) <= 3


def test_white_band_over_every_lag_lands_far_beyond_the_fir_length():
    # The pointwise band is crossed by ~5% of the null lags: the literal rule reports a lag
    # set by the record, not by the 10-tap system.
    g = torch.Generator().manual_seed(0)
    u = torch.randn(1, 4000, dtype=torch.float64, generator=g)
    z = fir_response(u, 10)
    assert float(correlation_window_length(u, z, FS)[0, 0]) * FS > 1000


def ar1(m: int, a: float, seed: int) -> torch.Tensor:
    e = np.random.default_rng(seed).standard_normal(m)
    return torch.from_numpy(scipy.signal.lfilter([1.0], [1.0, -a], e))[None]


@pytest.mark.parametrize("seed", [0, 1])
def test_prewhitened_coloured_drive_recovers_the_fir_length(seed):
    u = ar1(6000, 0.95, seed)
    z = fir_response(u, 30)
    # Coloured input: phi(u, z) is the FIR smeared by u's long autocorrelation.
    raw = float(correlation_window_length(u, z, FS, method="bartlett")[0, 0]) * FS
    pw = float(correlation_window_length(u, z, FS, method="bartlett", prewhiten=2)[0, 0]) * FS
    assert abs(pw - 30) <= 3
    assert raw >= pw + 5


def test_prewhitening_matches_scipy_reference():
    u = ar1(2000, 0.8, 3)
    z = fir_response(u, 5)
    order = 3
    x = u[0].numpy() - u[0].numpy().mean()
    lagged = np.column_stack([x[order - i - 1 : len(x) - i - 1] for i in range(order)])
    a = np.linalg.lstsq(lagged, x[order:], rcond=None)[0]
    filt = np.concatenate([[1.0], -a])
    uw = scipy.signal.lfilter(filt, [1.0], x)[order:]
    zc = z[0].numpy() - z[0].numpy().mean()
    zw = scipy.signal.lfilter(filt, [1.0], zc)[order:]
    n = len(uw)
    phi = eq_6_1_reference(uw, zw, n - 1)
    expected = (np.nonzero(np.abs(phi) > 1.96 / math.sqrt(n))[0][-1] + 1) / FS
    got = float(correlation_window_length(u, z, FS, prewhiten=order)[0, 0])
    assert got == pytest.approx(expected)


def test_window_bands_are_deterministic_and_batch_consistent():
    u = torch.stack([ar1(1500, 0.9, 4), ar1(1500, 0.5, 5)])  # (2, 1, N)
    z = torch.cat([fir_response(u[:, 0], 20)[:, None], fir_response(u[:, 0], 7)[:, None]], 1)
    for kwargs in ({"method": "bartlett"}, {"method": "bartlett", "prewhiten": 2}, {}):
        first = correlation_window_length(u, z, FS, **kwargs)
        assert first.shape == (2, 1, 2)
        torch.testing.assert_close(correlation_window_length(u, z, FS, **kwargs), first)
        for b in range(2):
            torch.testing.assert_close(
                correlation_window_length(u[b], z[b], FS, **kwargs), first[b]
            )


def test_window_band_options_bad_input():
    u = ar1(200, 0.5, 6)
    z = fir_response(u, 5)
    with pytest.raises(
        ValueError, match=r"Unknown method 'sidak'; valid names are: white, bartlett"
    ):
        correlation_window_length(u, z, FS, method="sidak")
    with pytest.raises(ValueError, match=r"prewhiten"):
        correlation_window_length(u, z, FS, prewhiten=-1)
    with pytest.raises(TypeError, match=r"prewhiten must be an integer"):
        correlation_window_length(u, z, FS, prewhiten=2.0)
    with pytest.raises(ValueError, match=r"prewhiten=60 needs a record of at least 240 samples"):
        correlation_window_length(u, z, FS, prewhiten=60)
