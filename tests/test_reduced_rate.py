"""Modelling at a lower rate than the rig runs at (section 6.1.1)."""

from __future__ import annotations

import pytest
import torch
from conftest import smooth_noise

from torchrr.functional import mffe
from torchrr.nn import Ridge
from torchrr.reconstruct import ResampledReconstructor, ResponseReconstructor
from torchrr.selection import grid_search
from torchrr.signals import resample


@pytest.fixture
def sets(mimo_rig):
    u_tr = smooth_noise(1, 2, 800, seed=5, cutoff=20)
    u_val = smooth_noise(1, 2, 400, seed=6, cutoff=12)
    return (u_tr, mimo_rig(u_tr)), (u_val, mimo_rig(u_val))


def test_reduced_rate_scores_at_the_rig_rate(mimo_rig, sets):
    train, val = sets
    fs_model = mimo_rig.fs / 2
    mask = torch.zeros(val[0].shape[-1], dtype=torch.bool)
    mask[40:360] = True
    result = grid_search(
        mimo_rig,
        train=train,
        val=val,
        val_mask=mask,
        window_sizes=[10],
        regressors=("ridge",),
        alpha_grid=[0.01, 0.3],
        fs_model=fs_model,
        verbose=False,
    )
    assert isinstance(result.model, ResampledReconstructor)
    # Independent recomputation: fit at the model rate, upsample the drive, simulate and
    # score at the rig rate with the rig-rate mask.
    down = [resample(x, mimo_rig.fs, fs_model) for x in (*train, val[1])]
    for row in result.table:
        rec = ResponseReconstructor(10, Ridge(row["value"])).fit(down[0], down[1])
        u_hat = resample(rec(down[2]), fs_model, mimo_rig.fs)[..., : val[0].shape[-1]]
        assert u_hat.shape == val[0].shape
        expected = mffe(val[1], mimo_rig(u_hat), mask)[0]
        got = torch.tensor([row["val_mffe"][s] for s in mimo_rig.sensors], dtype=torch.float64)
        torch.testing.assert_close(got, expected, rtol=1e-6, atol=1e-8)


def test_resampled_reconstructor_round_trip(mimo_rig, sets):
    train, val = sets
    fs_model = mimo_rig.fs / 2
    down = [resample(x, mimo_rig.fs, fs_model) for x in train]
    inner = ResponseReconstructor(10, Ridge(0.01)).fit(down[0], down[1])
    model = ResampledReconstructor(inner, fs_rig=mimo_rig.fs, fs_model=fs_model)
    u_hat = model(val[1])
    assert u_hat.shape == val[0].shape
    # The drive reconstructed at half the rate still reproduces the responses at full rate.
    assert mffe(val[1], mimo_rig(u_hat))[0, 1:].max() < 5.0
    with pytest.raises(ValueError, match="fs_model"):
        ResampledReconstructor(inner, fs_rig=100.0, fs_model=0.0)
