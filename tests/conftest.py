"""Shared fixtures: small MIMO rigs and signals for pipeline tests."""

from __future__ import annotations

import pytest
import torch


def two_mass_state_space() -> tuple[torch.Tensor, ...]:
    """Two masses coupled by springs and dampers, each driven by a force.

    Sensors: the first acceleration (direct feed-through of the first force) and both
    displacements, so that both forces are recoverable from a short window of responses.
    State ``[x1, x2, v1, v2]``.
    """
    m1, m2, k1, k2, kc, c1, c2 = 1.0, 2.0, 400.0, 900.0, 200.0, 30.0, 60.0
    M_inv = torch.diag(torch.tensor([1 / m1, 1 / m2], dtype=torch.float64))
    K = torch.tensor([[k1 + kc, -kc], [-kc, k2 + kc]], dtype=torch.float64)
    Cd = torch.tensor([[c1, 0.0], [0.0, c2]], dtype=torch.float64)
    Z, I = torch.zeros(2, 2, dtype=torch.float64), torch.eye(2, dtype=torch.float64)
    A = torch.cat([torch.cat([Z, I], 1), torch.cat([-M_inv @ K, -M_inv @ Cd], 1)], 0)
    B = torch.cat([Z, M_inv], 0)
    C = torch.cat([A[2:3], torch.eye(4, dtype=torch.float64)[:2]], 0)
    D = torch.cat([B[2:3], torch.zeros(2, 2, dtype=torch.float64)], 0)
    return A, B, C, D


@pytest.fixture(autouse=True)
def _seed_global_rng():
    """Every test sees the same global random state, whatever ran before it."""
    torch.manual_seed(0)


@pytest.fixture
def mimo_rig():
    from torchrr.rig import LinearRig

    A, B, C, D = two_mass_state_space()
    return LinearRig(A, B, C, D, fs=100.0, sensors=("acc1", "disp1", "disp2"))


def smooth_noise(batch: int, channels: int, m: int, seed: int, cutoff: int = 8) -> torch.Tensor:
    """Low-pass random signal (a few slow Fourier modes), batch-first ``(B, C, m)``."""
    g = torch.Generator().manual_seed(seed)
    spec = torch.zeros(batch, channels, m // 2 + 1, dtype=torch.complex128)
    spec[..., 1 : cutoff + 1] = torch.randn(
        batch, channels, cutoff, dtype=torch.complex128, generator=g
    )
    x = torch.fft.irfft(spec, n=m)
    return x / x.std(dim=-1, keepdim=True)
