"""Tests of mffe and the z-score helpers against numpy formulas."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchrr.functional import mffe, zscore, zscore_inverse, zscore_stats

SETTINGS = settings(max_examples=30, deadline=None)


def np_mffe(z: np.ndarray, z_hat: np.ndarray) -> np.ndarray:
    """Eqs. 4.2-4.5 on one 1-D channel."""
    z0, zh0 = z - z.mean(), z_hat - z_hat.mean()
    return 100 * np.abs(z0 - zh0).sum() / np.abs(z0).sum()


@SETTINGS
@given(st.integers(1, 3), st.integers(1, 3), st.integers(2, 50), st.integers(0, 2**16))
def test_mffe_matches_numpy(batch, channels, m, seed):
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((batch, channels, m))
    z_hat = z + 0.3 * rng.standard_normal(z.shape) + 2.0
    got = mffe(torch.from_numpy(z), torch.from_numpy(z_hat))
    assert got.shape == (batch, channels)
    ref = np.array([[np_mffe(z[b, c], z_hat[b, c]) for c in range(channels)] for b in range(batch)])
    np.testing.assert_allclose(got.numpy(), ref, rtol=1e-12)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_mffe_perfect_fit_up_to_offset_is_zero(dtype):
    z = torch.randn(2, 3, 40, dtype=dtype, generator=torch.Generator().manual_seed(0))
    out = mffe(z, z + 5.0)
    assert out.dtype == dtype
    # Adding 5 rounds each sample by up to eps * 5: about 1e-4 % of MFFE in float32.
    atol = 1e-3 if dtype == torch.float32 else 1e-10
    torch.testing.assert_close(out, torch.zeros(2, 3, dtype=dtype), atol=atol, rtol=0)
    torch.testing.assert_close(mffe(z, torch.zeros_like(z)), torch.full((2, 3), 100.0, dtype=dtype))


def test_mffe_mask_excludes_samples():
    g = torch.Generator().manual_seed(0)
    z = torch.randn(2, 3, 60, generator=g, dtype=torch.float64)
    z_hat = z + 0.2 * torch.randn(2, 3, 60, generator=g, dtype=torch.float64)
    mask = torch.zeros(60, dtype=torch.bool)
    mask[10:50] = True
    got = mffe(z, z_hat, mask=mask)
    # The means are taken over the masked samples too: equal to scoring the slice.
    torch.testing.assert_close(got, mffe(z[..., 10:50], z_hat[..., 10:50]), rtol=1e-12, atol=0)
    # Whatever lies outside the mask does not count.
    z_hat2 = z_hat.clone()
    z_hat2[..., :10] = 1e6
    torch.testing.assert_close(mffe(z, z_hat2, mask=mask), got, rtol=1e-12, atol=0)
    # A full (B, C, m) mask gives per-channel regions.
    full = mask.expand(2, 3, 60).clone()
    full[1, 2] = True
    out = mffe(z, z_hat, mask=full)
    torch.testing.assert_close(out[0], got[0], rtol=1e-12, atol=0)
    torch.testing.assert_close(out[1, 2], mffe(z, z_hat)[1, 2], rtol=1e-12, atol=0)


def test_mffe_bad_input():
    z = torch.randn(1, 2, 20, dtype=torch.float64)
    with pytest.raises(ValueError, match="constant over the scored samples"):
        mffe(torch.zeros_like(z), z)
    with pytest.raises(ValueError, match="same shape"):
        mffe(z, z[..., :10])
    with pytest.raises(TypeError, match="mask must be a bool tensor"):
        mffe(z, z, mask=torch.ones(20))
    with pytest.raises(ValueError, match="does not broadcast"):
        mffe(z, z, mask=torch.ones(19, dtype=torch.bool))
    with pytest.raises(ValueError, match="selects no sample"):
        mffe(z, z, mask=torch.zeros(20, dtype=torch.bool))
    with pytest.raises(TypeError, match="dtype"):
        mffe(z, z.float())
    bad = z.clone()
    bad[0, 0, 3] = float("nan")
    with pytest.raises(ValueError, match="NaN or Inf"):
        mffe(z, bad)


def test_mffe_gradcheck():
    z = torch.randn(2, 2, 15, dtype=torch.float64)
    z_hat = (z + 0.5 * torch.randn_like(z)).requires_grad_()
    assert torch.autograd.gradcheck(lambda zh: mffe(z, zh), (z_hat,))


# --- z-score (eqs. 3.50-3.52) -----------------------------------------------------------------


@SETTINGS
@given(st.integers(2, 40), st.integers(1, 6), st.integers(0, 2**16))
def test_zscore_stats_match_numpy(n, p, seed):
    X = np.random.default_rng(seed).standard_normal((n, p)) * 3 + 1
    mean, std = zscore_stats(torch.from_numpy(X))
    np.testing.assert_allclose(mean.numpy(), X.mean(0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(std.numpy(), X.std(0, ddof=0), rtol=1e-12)  # 1/N, eq. 3.52
    Z = zscore(torch.from_numpy(X), mean, std)
    np.testing.assert_allclose(Z.mean(0).numpy(), 0, atol=1e-12)
    np.testing.assert_allclose(Z.std(0, correction=0).numpy(), 1, rtol=1e-10)
    back = zscore_inverse(Z, mean, std)
    np.testing.assert_allclose(back.numpy(), X, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_zscore_stats_guard_constant_columns(dtype):
    X = torch.randn(30, 3, dtype=dtype)
    X[:, 1] = 0.1  # constant, but with rounding noise in its computed std
    mean, std = zscore_stats(X)
    assert std[1] == 1 and bool(torch.isfinite(zscore(X, mean, std)).all())
    torch.testing.assert_close(zscore(X, mean, std)[:, 1], torch.zeros(30, dtype=dtype))


def test_zscore_stats_dim_and_keepdim():
    X = torch.randn(4, 5, 6, dtype=torch.float64)
    mean, std = zscore_stats(X, dim=(0, 1), keepdim=True)
    assert mean.shape == (1, 1, 6) and std.shape == (1, 1, 6)
    m2, s2 = zscore_stats(X.reshape(-1, 6))
    torch.testing.assert_close(mean.flatten(), m2)
    torch.testing.assert_close(std.flatten(), s2)
    with pytest.raises(TypeError, match="dtype"):
        zscore(X.float(), mean, std)
