"""Durability measures against independent computations (numpy, scipy, rainflow)."""

import math

import numpy as np
import pytest
import rainflow
import scipy.signal
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import torchrr.functional.durability as D
from torchrr.metrics import compare

#: The example sequence of ASTM E1049-85 (section 5.4.4, Fig. 6).
ASTM = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]
#: Its rainflow counts worked by hand from the standard: range -> cycles.
ASTM_COUNTS = {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def signals(seed=0, B=2, C=3, m=400):
    g = torch.Generator().manual_seed(seed)
    z = torch.randn(B, C, m, dtype=torch.float64, generator=g).cumsum(-1)
    z_hat = z + 0.1 * torch.randn(B, C, m, dtype=torch.float64, generator=g)
    return z, z_hat


def test_rms_peak_range_against_numpy():
    z, z_hat = signals()
    a, b = z.numpy(), z_hat.numpy()
    np.testing.assert_allclose(D.rms_error(z, z_hat), 100 * (b - a).std(-1) / a.std(-1))
    np.testing.assert_allclose(D.rms_ratio(z, z_hat), b.std(-1) / a.std(-1))
    np.testing.assert_allclose(D.peak_ratio(z, z_hat), np.abs(b).max(-1) / np.abs(a).max(-1))
    np.testing.assert_allclose(D.range_ratio(z, z_hat), np.ptp(b, -1) / np.ptp(a, -1))


def test_mask_selects_the_samples():
    z, z_hat = signals()
    mask = torch.zeros(400, dtype=torch.bool)
    mask[50:300] = True
    np.testing.assert_allclose(
        D.rms_error(z, z_hat, mask), D.rms_error(z[..., 50:300], z_hat[..., 50:300])
    )
    np.testing.assert_allclose(
        D.damage_ratio(z, z_hat, 5, mask), D.damage_ratio(z[..., 50:300], z_hat[..., 50:300], 5)
    )


def test_trac_against_formula_and_scale_invariance():
    z, z_hat = signals()
    a, b = z.numpy(), z_hat.numpy()
    expected = (a * b).sum(-1) ** 2 / ((a * a).sum(-1) * (b * b).sum(-1))
    np.testing.assert_allclose(D.trac(z, z_hat), expected)
    np.testing.assert_allclose(D.trac(z, -3.0 * z), np.ones((2, 3)))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_trac_is_in_unit_interval(seed):
    z, _ = signals(seed, B=1, C=2, m=64)
    other, _ = signals(seed + 1, B=1, C=2, m=64)
    t = D.trac(z, other)
    assert bool(((t >= 0) & (t <= 1 + 1e-12)).all())


def test_psd_error_against_scipy_welch():
    z, z_hat = signals(m=1024)
    fs, band = 100.0, (2.0, 20.0)
    f, p = scipy.signal.welch(z.numpy(), fs=fs, nperseg=256, axis=-1)
    _, p_hat = scipy.signal.welch(z_hat.numpy(), fs=fs, nperseg=256, axis=-1)
    keep = (f >= band[0]) & (f <= band[1])
    expected = np.abs(10 * np.log10(p_hat[..., keep] / p[..., keep])).mean(-1)
    np.testing.assert_allclose(D.psd_error_db(z, z_hat, fs, band=band), expected)


def test_psd_error_of_a_doubled_signal_is_6_db():
    z, _ = signals(m=512)
    np.testing.assert_allclose(D.psd_error_db(z, 2 * z, 50.0), 20 * math.log10(2.0))


def test_rainflow_counts_of_the_astm_example():
    assert dict(rainflow.count_cycles(ASTM)) == ASTM_COUNTS


def test_pseudo_damage_worked_by_hand():
    x = torch.tensor(ASTM, dtype=torch.float64)[None, None]
    # b = 1: 0.5*3 + 1.5*4 + 0.5*6 + 1*8 + 0.5*9 = 23
    assert float(D.pseudo_damage(x, 1.0)) == pytest.approx(23.0)
    # b = 2: 0.5*9 + 1.5*16 + 0.5*36 + 1*64 + 0.5*81 = 151
    assert float(D.pseudo_damage(x, 2.0)) == pytest.approx(151.0)
    # b = 3 from the package's own cycle extraction, summed independently.
    cycles = rainflow.extract_cycles(ASTM)
    assert float(D.pseudo_damage(x, 3.0)) == pytest.approx(sum(c * r**3 for r, _, c, *_ in cycles))


@settings(max_examples=20, deadline=None)
@given(st.floats(0.2, 3.0), st.sampled_from([3.0, 5.0, 8.0]))
def test_damage_ratio_of_a_scaled_signal(a, b):
    z, _ = signals(B=1, C=2, m=200)
    np.testing.assert_allclose(D.damage_ratio(z, a * z, b), np.full((1, 2), a**b), rtol=1e-9)


def test_compare_rows_match_the_functions(tmp_path):
    z, z_hat = signals(m=600)
    table = compare(z, z_hat, 100.0, sensors=("a", "b", "c"), band=(1.0, 30.0))
    row = table.rows[1]
    assert row["channel"] == "b"
    assert row["rms_error"] == pytest.approx(float(D.rms_error(z, z_hat)[:, 1].mean()))
    assert row["damage_b5"] == pytest.approx(float(D.damage_ratio(z, z_hat, 5)[:, 1].mean()))
    assert set(table.column("trac")) == {"a", "b", "c"}
    assert "| b |" in table.to_markdown()
    pytest.importorskip("matplotlib")
    assert table.plot(tmp_path / "cmp.png").stat().st_size > 0


def test_bad_inputs():
    z, z_hat = signals()
    with pytest.raises(ValueError, match="same shape"):
        D.rms_error(z, z_hat[..., :10])
    with pytest.raises(ValueError, match="mask must be a bool tensor"):
        D.peak_ratio(z, z_hat, torch.ones(3, dtype=torch.bool))
    with pytest.raises(ValueError, match="zero"):
        D.rms_ratio(torch.zeros_like(z), z_hat)
    with pytest.raises(ValueError, match="holds no Welch frequency"):
        D.psd_error_db(z, z_hat, 100.0, band=(0.0, 0.1))
    with pytest.raises(ValueError, match="band must be"):
        D.psd_error_db(z, z_hat, 100.0, band=(5.0, 1.0))
    with pytest.raises(ValueError, match="b must be > 0"):
        D.pseudo_damage(z, 0.0)
    with pytest.raises(ValueError, match="sensor names"):
        compare(z, z_hat, 100.0, sensors=("a",))
    with pytest.raises(ValueError, match="3-D"):
        D.trac(z[0], z_hat[0])


@pytest.mark.parametrize("module", ["torchrr.metrics", "torchrr.limits"])
def test_docstring_examples(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module), extraglobs={"torch": torch})
    assert result.attempted > 0 and result.failed == 0
