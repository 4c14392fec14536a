"""ISO 8608 road (section 4.1.2): PSD against the formula, band, classes and bounds."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.signal
import torch

from torchrr.signals import ISO8608_CLASSES, N0, iso8608, iso8608_psd


def _spatial_psd(u: torch.Tensor, fs: float, speed: float, nperseg: int):
    """Welch estimate of the displacement PSD against spatial frequency, batch-averaged."""
    f, p = scipy.signal.welch(u[:, 0].numpy(), fs=fs, nperseg=nperseg, axis=-1)
    # A time PSD at f = speed * n is the spatial PSD divided by speed.
    return f / speed, speed * p.mean(axis=0)


def test_class_table():
    assert list(ISO8608_CLASSES) == list("ABCDEFGH")
    assert ISO8608_CLASSES["A"] == pytest.approx(16e-6)
    values = list(ISO8608_CLASSES.values())
    # Each class doubles the amplitude, so quadruples G_d(n0).
    assert all(b / a == pytest.approx(4.0) for a, b in zip(values, values[1:], strict=False))
    assert ISO8608_CLASSES["H"] == pytest.approx(262144e-6)
    assert N0 == 0.1


def test_shape_dtype_determinism():
    u = iso8608(10.0, 350.0, seed=1, batch=3)
    assert u.shape == (3, 1, 3500) and u.dtype == torch.float64
    assert torch.equal(u, iso8608(10.0, 350.0, seed=1, batch=3))
    assert torch.equal(u, iso8608(10.0, 350.0, generator=torch.Generator().manual_seed(1), batch=3))
    assert not torch.equal(u, iso8608(10.0, 350.0, seed=2, batch=3))
    assert not torch.equal(u[0], u[1])
    assert iso8608(26.3, 350.0, seed=0).shape[-1] == 9205
    assert torch.equal(
        iso8608(5.0, 200.0, seed=3, dtype=torch.float32), iso8608(5.0, 200.0, seed=3).float()
    )


@pytest.mark.parametrize("duration", [10.0, 60.0])
def test_default_road_stays_in_aprbs_range(duration):
    for seed in range(10):
        u = iso8608(duration, 200.0, seed=seed, batch=10)
        assert u.abs().max() < 0.1


def test_ends_at_rest_and_zero_mean_without_taper():
    u = iso8608(10.0, 200.0, seed=0, batch=4)
    assert torch.all(u[..., 0] == 0) and u[..., -1].abs().max() < 1e-12
    v = iso8608(10.0, 200.0, seed=0, batch=4, taper=0.0)
    assert v.mean(dim=-1).abs().max() < 1e-12
    assert v[..., 0].abs().min() > 0  # no taper: the profile does not start at 0


@pytest.mark.parametrize("waviness", [1.5, 2.0, 3.0])
def test_psd_matches_iso8608_formula(waviness):
    fs, speed = 100.0, 5.0  # band up to 10 cycles/m is 50 Hz, the Nyquist rate
    u = iso8608(400.0, fs, speed=speed, waviness=waviness, taper=0.0, seed=0, batch=8)
    n, g = _spatial_psd(u, fs, speed, nperseg=4096)
    sel = (n >= 0.05) & (n <= 5.0)
    slope, _ = np.polyfit(np.log(n[sel]), np.log(g[sel]), 1)
    assert slope == pytest.approx(-waviness, abs=0.1)
    ref = iso8608_psd(torch.from_numpy(n[sel]), ISO8608_CLASSES["C"], waviness).numpy()
    ratio = np.exp(np.mean(np.log(g[sel] / ref)))  # geometric mean over the band
    assert ratio == pytest.approx(1.0, rel=0.15)


def test_variance_is_band_integral():
    # sigma^2 = G_d(n0) n0^2 (1/n_lo - 1/n_hi) for w = 2, independent of the record length.
    band = (0.05, 5.0)
    expected = ISO8608_CLASSES["B"] * N0**2 * (1 / band[0] - 1 / band[1])
    for duration in (20.0, 200.0):
        u = iso8608(duration, 100.0, road_class="B", band=band, taper=0.0, seed=1, batch=200)
        assert u.var(dim=-1, correction=0).mean().item() == pytest.approx(expected, rel=0.1)


def test_band_limits():
    fs, speed, band = 100.0, 5.0, (0.2, 2.0)
    u = iso8608(400.0, fs, speed=speed, band=band, taper=0.0, seed=2, batch=4)
    n, g = _spatial_psd(u, fs, speed, nperseg=2048)
    c = ISO8608_CLASSES["C"]
    g_lo, g_hi = (float(iso8608_psd(torch.tensor(b, dtype=torch.float64), c)) for b in band)
    inside = (n > 0.4) & (n < 1.5)
    ref = iso8608_psd(torch.from_numpy(n[inside]), c).numpy()
    assert np.all((g[inside] > 0.5 * ref) & (g[inside] < 2 * ref))
    # Outside the band only window leakage is left, far below the PSD at the band edges.
    assert g[(n > 3.0) & (n < 9.0)].max() < 1e-6 * g_hi
    assert g[(n > 0.0) & (n < 0.08)].max() < 1e-3 * g_lo


def test_class_scales_amplitude_and_roughness_equivalence():
    c = iso8608(10.0, 200.0, road_class="C", seed=4)
    d = iso8608(10.0, 200.0, road_class="d", seed=4)
    torch.testing.assert_close(d, 2 * c, rtol=1e-12, atol=0)
    r = iso8608(10.0, 200.0, roughness=ISO8608_CLASSES["D"], seed=4)
    torch.testing.assert_close(r, d, rtol=1e-12, atol=0)
    assert torch.equal(iso8608(10.0, 200.0, seed=4), c)  # "C" is the default


def test_profile_depends_on_distance_only():
    # Twice the speed at twice the rate over half the time reads the same road samples.
    a = iso8608(20.0, 100.0, speed=5.0, taper=0.0, seed=6)
    b = iso8608(10.0, 200.0, speed=10.0, taper=0.0, seed=6)
    torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-14)


def test_band_above_nyquist_warns_and_is_cut():
    with pytest.warns(UserWarning, match="Nyquist"):
        u = iso8608(100.0, 50.0, speed=10.0, taper=0.0, seed=0, batch=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        iso8608(10.0, 200.0, speed=10.0, seed=0)  # 100 Hz band edge fits under 100 Hz Nyquist
    assert torch.isfinite(u).all()


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"road_class": "Z"}, ValueError, "valid names are: A, B, C, D, E, F, G, H"),
        ({"road_class": 3}, TypeError, "road_class must be a str"),
        ({"road_class": "C", "roughness": 1e-4}, ValueError, "either road_class or roughness"),
        ({"roughness": -1.0}, ValueError, "roughness must be > 0"),
        ({"speed": 0.0}, ValueError, "speed must be > 0"),
        ({"waviness": 0.0}, ValueError, "waviness must be > 0"),
        ({"band": (1.0, 0.5)}, ValueError, "band"),
        ({"band": (0.1,)}, ValueError, "band must be"),
        ({"band": (0.0, 1.0)}, ValueError, "band\\[0\\] must be > 0"),
        ({"taper": 6.0}, ValueError, "taper"),
        ({"fs": -1.0}, ValueError, "fs must be > 0"),
        ({"duration": 0.001}, ValueError, "at least 2"),
        ({"duration": 0.5, "band": (0.01, 0.05), "taper": 0.0}, ValueError, "lengthen duration"),
    ],
)
def test_bad_input(kwargs, exc, match):
    args = {"duration": 10.0, "fs": 200.0, **kwargs}
    with pytest.raises(exc, match=match):
        iso8608(args.pop("duration"), args.pop("fs"), **args)


def test_psd_helper_at_reference_frequency():
    n = torch.tensor([N0, 2 * N0], dtype=torch.float64)
    g = iso8608_psd(n, 1e-4, waviness=2.0)
    assert g[0] == pytest.approx(1e-4) and g[1] == pytest.approx(1e-4 / 4)
    assert math.isclose(float(iso8608_psd(torch.tensor(1.0, dtype=torch.float64), 1.0, 3.0)), 1e-3)
