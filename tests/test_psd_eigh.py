"""``gram_eigh``: leading eigenpairs of a rank-deficient Gram matrix through its pivoted
Cholesky factor, against numpy's ``eigh`` and the SVD route."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg
import torch
from test_structured import rel

from torchrr import ReconstructionPath
from torchrr.functional import gram_eigh, psd_eigh
from torchrr.nn.regressors import PCR, Ridge
from torchrr.rig import QuarterCar
from torchrr.signals import aprbs

F64 = torch.float64
SIZE = 600  # two response channels: p = 1200, above MIN_PIVOTED_SIZE
RIG = QuarterCar(fs=1000.0)  # band-limited at 1 kHz: numerical rank about 0.7 p here


def record(duration: float, seed: int):
    u = aprbs(duration, 1000.0, seed=seed)
    return u, RIG(u)


@pytest.fixture(scope="module")
def windows():
    u, z = record(8.0, seed=0)
    path = ReconstructionPath(SIZE, Ridge())
    x, _ = path.training_windows(u, z)
    x = (x - x.mean(0)) / x.std(0)
    return u, z, x


def spy_factor(monkeypatch) -> list:
    """Record what every pivoted factorisation returned (``None``: refused)."""
    calls = []
    real = psd_eigh._pivoted_factor

    def spy(*args):
        out = real(*args)
        calls.append(out)
        return out

    monkeypatch.setattr(psd_eigh, "_pivoted_factor", spy)
    return calls


def test_pivoted_eigenpairs_match_numpy(windows, monkeypatch):
    calls = spy_factor(monkeypatch)
    x = windows[2]
    gram = x.mT @ x
    n, p = x.shape
    eps = torch.finfo(F64).eps
    noise_floor, vector_floor = min(n, p) * eps, 1e-10
    evals, vecs = gram_eigh(gram, noise_floor, vector_floor)
    assert calls and calls[0] is not None  # the pivoted route was taken
    assert evals.numel() < 0.8 * p and vecs.shape[1] <= evals.numel()

    ref = np.linalg.eigvalsh(gram.double().numpy())[::-1]
    lam = float(ref[0])
    resolution = noise_floor * lam
    rounding = 10 * p * eps * lam  # eigh's backward error on either side
    # Weyl: every eigenvalue moves by at most ||S||_2, checked to be <= the resolution.
    assert np.abs(evals.double().numpy() - ref[: evals.numel()]).max() <= resolution + rounding
    # The kept pairs rebuild G up to ||S||_2 and the dropped pairs (below half the floor).
    rebuilt = (vecs * evals[: vecs.shape[1]]) @ vecs.mT
    bound = resolution + 0.5 * vector_floor * lam + rounding
    assert float(torch.linalg.matrix_norm((rebuilt - gram).double(), 2)) <= bound
    # Orthonormal to eigh's accuracy: eps lambda_max / lambda_k for the k-th vector.
    k = int((evals > 1e-6 * lam).sum())
    gram_v = vecs[:, :k].mT @ vecs[:, :k]
    assert float((gram_v - torch.eye(k, dtype=F64)).abs().max()) <= rounding / float(evals[k - 1])


def test_a_coarse_factor_is_refused_and_eigh_taken(windows, monkeypatch):
    calls = spy_factor(monkeypatch)
    x = windows[2]
    gram = x.mT @ x
    noise_floor = min(x.shape) * torch.finfo(F64).eps
    # Pivots down to 50 resolutions: the Schur complement is far above the resolution.
    monkeypatch.setattr(psd_eigh, "PIVOT_TOLERANCE", 50.0)
    evals, vecs = gram_eigh(gram, noise_floor, 1e-10)
    assert calls == [None]
    ref_evals, ref_vecs = torch.linalg.eigh(gram)
    assert torch.equal(evals, ref_evals.flip(0)) and torch.equal(vecs, ref_vecs.flip(1))


def test_full_rank_small_and_float32_grams_take_eigh(windows, monkeypatch):
    calls = spy_factor(monkeypatch)
    g = torch.Generator().manual_seed(0)
    a = torch.randn(3000, 1100, generator=g, dtype=F64)
    full = a.mT @ a  # well conditioned: every pivot is large, rank p > 0.8 p
    evals, vecs = gram_eigh(full, 1100 * torch.finfo(F64).eps, 1e-10)
    assert calls == [None] and evals.numel() == vecs.shape[1] == 1100
    small = full[:100, :100]
    assert gram_eigh(small, 1e-13, 1e-10)[0].numel() == 100
    x = windows[2].float()
    assert gram_eigh(x.mT @ x, 1e-4, 1e-4)[0].numel() == x.shape[1]
    assert len(calls) == 1  # neither the small nor the float32 one was factorised


@pytest.mark.parametrize("regressor", [Ridge, PCR])
def test_structured_path_by_the_pivoted_route_matches_svd(windows, monkeypatch, regressor):
    # rtol = 1e-5: the components kept lie above 1e-10 lambda_max, where ||S||_2 (at most the
    # resolution, 1.2e-12 lambda_max here) moves them by under 1.2e-2 relative, as eigh's own
    # rounding may on the Gram route.
    u, z, _ = windows
    _, zv = record(4.0, seed=1)
    calls = spy_factor(monkeypatch)
    pivoted = ReconstructionPath(SIZE, regressor(decomposition="structured", rtol=1e-5)).fit(u, z)
    assert calls and calls[0] is not None
    svd = ReconstructionPath(SIZE, regressor(rtol=1e-5)).fit(u, z)
    assert pivoted.max_components == svd.max_components
    grid = svd.default_grid()
    if regressor is Ridge:
        assert np.allclose(pivoted.default_grid(), grid, rtol=1e-3, atol=0)
    assert rel(pivoted.reconstruct_path(zv, grid), svd.reconstruct_path(zv, grid)) <= 1e-3


def test_a_lanczos_failure_takes_eigh(windows, monkeypatch):
    x = windows[2]
    gram = x.mT @ x

    def no_convergence(*args, **kwargs):
        raise scipy.sparse.linalg.ArpackNoConvergence("no convergence", np.zeros(0), None)

    monkeypatch.setattr(scipy.sparse.linalg, "eigsh", no_convergence)
    evals, vecs = gram_eigh(gram, min(x.shape) * torch.finfo(F64).eps, 1e-10)
    ref_evals, ref_vecs = torch.linalg.eigh(gram)
    assert torch.equal(evals, ref_evals.flip(0)) and torch.equal(vecs, ref_vecs.flip(1))
