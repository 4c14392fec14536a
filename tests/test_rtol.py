"""``rtol``: one relative singular-value cutoff, so that every decomposition keeps the same
components, the same ``L_max`` and the same grids (eq. 5.1, section 7.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from conftest import smooth_noise
from test_structured import band_limited, rel

from torchrr import ReconstructionPath
from torchrr.nn.regressors import PCR, SBTR, Ridge
from torchrr.nn.regressors.base import (
    GRAM_RESOLUTION,
    StructuredRouteWarning,
    check_rtol,
    gram_route,
    retained_rank,
)
from torchrr.params import clone
from torchrr.selection import grid_search

F64 = torch.float64
ROUTES = ("svd", "gram", "structured")


def numpy_rank(path: ReconstructionPath, u, z, rtol: float, target: bool = False) -> int:
    """Singular values of the z-scored windows (of the drive for ``target``) above
    ``rtol * s_max``, by numpy's SVD."""
    X, Y = path.training_windows(u, z)
    W = path.y_scaler(Y) if target else path.x_scaler(X)
    s = np.linalg.svd(W.numpy(), compute_uv=False)
    return int((s > rtol * s[0]).sum())


@pytest.mark.parametrize("regressor", [PCR, Ridge, SBTR])
def test_rtol_gives_every_route_the_same_components(regressor):
    # Exact band-limited windows: the SVD resolves 51 components, the Gram 44 (its
    # resolution is s_max * 1.3e-7); with rtol = 1e-5 all three routes keep numpy's count.
    u, z = band_limited(700, seed=0)
    _, zv = band_limited(400, seed=1)
    plain = [ReconstructionPath(40, regressor(decomposition=d)).fit(u, z) for d in ROUTES]
    assert plain[0].max_components > plain[2].max_components  # the grids would differ
    paths = [
        ReconstructionPath(40, regressor(decomposition=d, rtol=1e-5)).fit(u, z) for d in ROUTES
    ]
    expected = numpy_rank(paths[0], u, z, 1e-5)
    if regressor is SBTR:  # min(rank X, rank Y)
        expected = min(expected, numpy_rank(paths[0], u, z, 1e-5, target=True))
    assert [p.max_components for p in paths] == [expected] * 3
    grids = [p.default_grid() for p in paths]
    if regressor is not Ridge:
        assert grids[0] == grids[1] == grids[2]
    else:  # the same s_min: constants equal to the Gram route's relative error there
        for g in grids[1:]:
            assert np.allclose(g, grids[0], rtol=1e-6, atol=0)
    ref = paths[0].reconstruct_path(zv, grids[0])
    for p in paths[1:]:
        # kept components are above 1e-5 s_max: the Gram's errors there are eps / rtol^2
        assert rel(p.reconstruct_path(zv, grids[0]), ref) <= 1e-6  # measured below 1e-8


def test_rtol_below_the_gram_resolution_decomposes_by_the_svd():
    u, z = band_limited(700, seed=0)
    path = ReconstructionPath(40, Ridge(decomposition="structured", rtol=1e-9))
    with pytest.warns(StructuredRouteWarning, match="rtol=1e-09"):
        path.fit(u, z)
    assert path.path.gram_cutoff_ is None  # the SVD of X's streamed triangular factor
    svd = ReconstructionPath(40, Ridge(rtol=1e-9)).fit(u, z)
    assert path.max_components == svd.max_components == numpy_rank(svd, u, z, 1e-9)
    grid = svd.default_grid()
    assert rel(path.reconstruct_path(z, grid), svd.reconstruct_path(z, grid)) <= 1e-10  # 1.2e-12


def test_gram_route_and_retained_rank_with_rtol():
    resolution = math.sqrt(100 * torch.finfo(F64).eps)
    assert gram_route(100, (500, 100), F64, rtol=1e-12) == "eigh"  # nothing dropped
    assert gram_route(60, (500, 100), F64, rtol=2 * resolution) == "eigh"
    assert gram_route(60, (500, 100), F64, rtol=resolution / 2) == "svd"
    assert gram_route(60, (500, 100), F64) == "eigh"  # resolution below GRAM_RESOLUTION
    assert gram_route(60, (500, 100), torch.float32, rtol=GRAM_RESOLUTION) == "svd"
    assert gram_route(99, (500, 100), F64, rtol=0.0) == "svd"  # all the SVD resolves
    assert gram_route(100, (500, 100), F64, rtol=0.0) == "eigh"
    s = torch.tensor([4.0, 2.0, 1e-3, 1e-7], dtype=F64)
    assert [retained_rank(s, r) for r in (None, 0.0, 1e-4, 0.4, 0.5)] == [4, 4, 3, 2, 1]
    assert retained_rank(s[:0], 0.1) == 0


def test_rtol_is_checked_and_is_a_parameter():
    for bad, err in ((-1e-3, ValueError), (1.0, ValueError), (float("nan"), ValueError)):
        with pytest.raises(err, match="rtol"):
            check_rtol(bad)
    for bad in ("1e-5", True):
        with pytest.raises(TypeError, match="rtol"):
            Ridge(rtol=bad)
    assert check_rtol(np.float64(1e-5)) == 1e-5 and check_rtol(None) is None
    est = PCR(3, "structured", rtol=1e-5)
    assert est.get_params()["rtol"] == 1e-5
    assert clone(est).rtol == 1e-5 and est.path().rtol == 1e-5
    assert SBTR(2, rtol=1e-4).path().rtol == 1e-4
    assert repr(est) == "PCR(n_components=3, decomposition='structured', rtol=1e-05)"
    assert repr(Ridge(0.5, rtol=1e-6)) == "Ridge(alpha=0.5, rtol=1e-06)"
    assert est.set_params(rtol=1e-3).rtol == 1e-3
    with pytest.raises(ValueError, match="rtol"):
        est.set_params(rtol=2.0)
    assert est.rtol == 1e-3  # refused before anything changed
    a = ReconstructionPath(10, Ridge(rtol=1e-5))
    assert a.decomposition_key != ReconstructionPath(10, Ridge()).decomposition_key
    assert a.decomposition_key == ReconstructionPath(10, PCR(rtol=1e-5)).decomposition_key


def test_gram_decomposition_with_rtol_below_its_resolution_takes_the_svd():
    u, z = band_limited(700, seed=0)
    path = ReconstructionPath(40, Ridge(decomposition="gram", rtol=1e-9))
    with pytest.warns(StructuredRouteWarning, match="rtol=1e-09"):
        path.fit(u, z)
    svd = ReconstructionPath(40, Ridge(rtol=1e-9)).fit(u, z)
    assert path.max_components == svd.max_components == numpy_rank(svd, u, z, 1e-9)


def test_adopt_and_regressors_keep_the_cutoff():
    u, z = band_limited(500, seed=2)
    ridge = ReconstructionPath(30, Ridge(rtol=1e-4)).fit(u, z)
    with pytest.raises(ValueError, match="same decomposition and rtol"):
        PCR().path().adopt(ridge.path)
    pcr = ReconstructionPath(30, PCR(rtol=1e-4)).fit_like(ridge)
    assert pcr.max_components == ridge.max_components
    fitted = pcr.path.regressor(3)
    assert (fitted.n_components, fitted.rtol) == (3, 1e-4)
    for est in (Ridge(0.1, rtol=1e-4), SBTR(3, rtol=1e-4)):
        state = ReconstructionPath(30, est).fit(u, z).state_dict()
        fresh = ReconstructionPath(30, clone(est))
        fresh.load_state_dict(state)
        assert fresh.max_components == ReconstructionPath(30, est).fit(u, z).max_components


def test_estimator_truncates_like_its_path():
    u, z = band_limited(600, seed=4)
    path = ReconstructionPath(30, PCR(rtol=1e-5)).fit(u, z)
    X, Y = path.training_windows(u, z)
    Xs, Ys = path.x_scaler(X), path.y_scaler(Y)
    L = path.max_components
    for dec in ROUTES:
        coef = PCR(L, dec, rtol=1e-5).fit(Xs, Ys).coef_
        assert rel(coef, path.path.regressor(L).coef_) <= 1e-6
        with pytest.raises(ValueError, match="n_components"):
            PCR(L + 1, dec, rtol=1e-5).fit(Xs, Ys)
    # the reference: numpy's SVD truncated at the same cutoff
    U, s, Vt = np.linalg.svd(Xs.numpy(), full_matrices=False)
    ref = (Vt[:L].T / s[:L]) @ (U[:, :L].T @ Ys.numpy())
    assert rel(PCR(L, rtol=1e-5).fit(Xs, Ys).coef_, torch.from_numpy(ref)) <= 1e-9


def test_search_with_rtol_has_one_grid_for_every_route(mimo_rig):
    # Noise-free, band-limited drives: without rtol the routes' L_max (and so their eq. 5.1
    # grids and section 7.1 constants) differ; with it the tables match cell for cell.
    u_tr, u_val = smooth_noise(1, 2, 600, seed=5, cutoff=25), smooth_noise(1, 2, 300, seed=6)
    kw = dict(
        train=(u_tr, mimo_rig(u_tr)),
        val=(u_val, mimo_rig(u_val)),
        window_sizes=[12, 20],
        verbose=False,
        refit=False,
    )
    plain = [
        grid_search(mimo_rig, regressors=("pcr", "ridge"), decomposition=d, **kw)
        for d in ("svd", "structured")
    ]
    assert [r["max_components"] for r in plain[0].table] != [
        r["max_components"] for r in plain[1].table
    ]
    regs = (PCR(rtol=GRAM_RESOLUTION), Ridge(rtol=GRAM_RESOLUTION))
    svd, structured = (
        grid_search(mimo_rig, regressors=regs, decomposition=d, **kw) for d in ("svd", "structured")
    )
    assert len(svd.table) == len(structured.table)
    for a, b in zip(svd.table, structured.table, strict=True):
        assert (a["window_size"], a["regressor"], a["max_components"]) == (
            b["window_size"],
            b["regressor"],
            b["max_components"],
        )
        assert a["value"] == pytest.approx(b["value"], rel=1e-6)
        assert a["cost"] == pytest.approx(b["cost"], rel=1e-6)
    cell = ("window_size", "regressor")
    assert {k: svd.best[k] for k in cell} == {k: structured.best[k] for k in cell}
    assert svd.best["cost"] == pytest.approx(structured.best["cost"], rel=1e-6)
