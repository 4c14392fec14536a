"""Regularisation paths: every grid entry equals the separately fitted model."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as tF

from torchrr.functional.lowrank import ada_lowrank
from torchrr.nn.regressors import (
    FIR,
    PCR,
    PLSSVD,
    REGRESSORS,
    SBTR,
    FIRPath,
    PCRPath,
    PLSSVDPath,
    Ridge,
    RidgePath,
    SBTRPath,
    alpha_grid,
    latent_grid,
)

F64 = torch.float64


def windows(x, size, stride):
    """Reference windowing with torch's unfold: (B, C, m) -> (B, n, C*size), channel-major."""
    return tF.unfold(x[..., None], (size, 1), stride=(stride, 1)).transpose(1, 2)


def ada(y, size, stride, length):
    """Reference ADA, fold(Y) / fold(ones): (B, n, C*size) -> (B, C, length).

    Uncovered samples (0 / 0) get 0, the default fill of ``predict_merged``.
    """

    def fold(t):
        return tF.fold(t.transpose(1, 2), (length, 1), (size, 1), stride=(stride, 1))[..., 0]

    return torch.nan_to_num(fold(y) / fold(torch.ones_like(y)), nan=0.0)


def signals(b=3, o=2, q=2, m=70, seed=0, dtype=F64):
    g = torch.Generator().manual_seed(seed)
    u = torch.randn(b, q, m, generator=g, dtype=F64)
    u = tF.avg_pool1d(u, 3, stride=1, padding=1)  # mildly smooth drives
    mix = torch.randn(o, q, 5, generator=g, dtype=F64)
    z = tF.conv1d(u, mix, padding=2) + 0.05 * torch.randn(b, o, m, generator=g, dtype=F64)
    return z.to(dtype), u.to(dtype)


def rel(a, b):
    return float((a - b).abs().max() / b.abs().max())


SIZE, O, Q = 7, 2, 2
GRIDS = {
    "pcr": [1, 4, 9, 14],
    "ridge": [0.0, 0.05, 1.0, 30.0],
    "plssvd": [1, 3, 8, 14],
    "sbtr": [1, 5, 14],
}


def setup(stride, dtype=F64):
    z, u = signals(dtype=dtype)
    x, y = windows(z, SIZE, stride), windows(u, SIZE, stride)
    zv, uv = signals(b=2, seed=1, dtype=dtype)
    xv = windows(zv, SIZE, stride)
    return x.reshape(-1, x.shape[-1]), y.reshape(-1, y.shape[-1]), xv, zv.shape[-1]


@pytest.mark.parametrize("name", list(GRIDS))
@pytest.mark.parametrize("stride", [1, 3])
def test_path_entries_equal_separate_fits(name, stride):
    x, y, xv, length = setup(stride)
    cls = REGRESSORS[name]
    path = cls.path().fit(x, y)
    grid = GRIDS[name]
    g = torch.Generator().manual_seed(5)
    scale = torch.rand(y.shape[1], generator=g, dtype=F64) + 0.5
    offset = torch.randn(y.shape[1], generator=g, dtype=F64)
    pred = path.predict(xv, grid)
    merged = path.predict_merged(
        xv,
        grid,
        size=SIZE,
        stride=stride,
        channels=Q,
        length=length,
        y_scale=scale,
        y_offset=offset,
    )
    assert pred.shape == (len(grid), *xv.shape[:-1], y.shape[1])
    assert merged.shape == (len(grid), xv.shape[0], Q, length)
    for i, value in enumerate(grid):
        est = cls(value).fit(x, y)
        ref = est(xv)
        assert rel(pred[i], ref) <= 1e-9
        assert rel(path.regressor(value).coef_, est.coef_) <= 1e-9
        assert rel(path.regressor(value)(xv), ref) <= 1e-9
        assert rel(merged[i], ada(ref * scale + offset, SIZE, stride, length)) <= 1e-9


def test_path_merged_without_scaling_and_batch_consistency():
    x, y, xv, length = setup(2)
    path = PCRPath().fit(x, y)
    kw = dict(size=SIZE, stride=2, channels=Q, length=length)
    grid = [2, 7]
    merged = path.predict_merged(xv, grid, **kw)
    per_item = torch.cat([path.predict_merged(xi[None], grid, **kw) for xi in xv], dim=1)
    torch.testing.assert_close(merged, per_item)
    for i, v in enumerate(grid):
        assert rel(merged[i], ada(PCR(v).fit(x, y)(xv), SIZE, 2, length)) <= 1e-9


@pytest.mark.parametrize("penalty", ["ridge", "triangular", "difference-triangular"])
def test_fir_path_entries(penalty):
    z, u = signals()
    s = SIZE
    x = windows(z, s, 1).reshape(-1, O * s)
    y = u[:, :, s // 2 : u.shape[-1] - s + 1 + s // 2].transpose(1, 2).reshape(-1, Q)
    path = FIR.path(penalty, channels=O).fit(x, y)
    assert isinstance(path, FIRPath)
    grid = path.default_grid()
    assert len(grid) == 30
    sub = grid[::7]
    pred = path.predict(x, sub)
    for i, a in enumerate(sub):
        est = FIR(a, penalty, channels=O).fit(x, y)
        assert rel(pred[i], est(x)) <= 1e-9
        reg = path.regressor(a)
        assert reg.penalty == penalty and rel(reg.coef_, est.coef_) <= 1e-9
    with pytest.raises(NotImplementedError, match="centre"):
        path.predict_merged(x[None], sub, size=s, stride=1, channels=Q, length=70)


def test_latent_grid_eq_5_1():
    for l_max in [1, 5, 10, 37, 100, 250, 3850]:
        d = min(40, max(10, int(np.ceil(l_max / 10))))
        ref = np.unique(np.round(np.linspace(1, l_max, d)).astype(int)).tolist()
        assert latent_grid(l_max) == ref
    assert len(latent_grid(3850)) == 40 and latent_grid(3850)[-1] == 3850
    assert latent_grid(5) == [1, 2, 3, 4, 5]


def test_default_grids_and_bounds():
    x, y, _, _ = setup(1)
    for cls in (PCR, PLSSVD, SBTR):
        path = cls.path().fit(x, y)
        assert path.default_grid() == latent_grid(path.max_components_)
    assert PCR.path().fit(x, y).max_components_ == 14  # rank X = o * s
    assert PLSSVD.path().fit(x, y).max_components_ == 14  # rank X'Y = min(p, r)
    ridge = Ridge.path().fit(x, y)
    grid = ridge.default_grid()
    s = torch.linalg.svdvals(x)
    assert len(grid) == 30
    np.testing.assert_allclose([grid[0], grid[-1]], [float(s.min()) * 1e-5, float(s.max())])
    np.testing.assert_allclose(np.diff(np.log(grid)), np.log(grid[1] / grid[0]), rtol=1e-10)
    assert alpha_grid(s, 5)[-1] == pytest.approx(float(s.max()))
    path = PCR.path().fit(x, y)
    with pytest.raises(ValueError, match=r"n_components=15 .* \[1, 14\]"):
        path.predict(x, [3, 15])
    with pytest.raises(ValueError, match="must not be empty"):
        path.predict(x, [])
    with pytest.raises(ValueError, match=">= 0"):
        ridge.predict(x, [-1.0])
    with pytest.raises(RuntimeError, match=r"call \.fit"):
        PCRPath().predict(x, [1])
    with pytest.raises(ValueError, match="3-D"):
        path.predict_merged(x, [1], size=SIZE, stride=1, channels=Q, length=70)
    with pytest.raises(ValueError, match="channels \\* size"):
        path.predict_merged(x[None], [1], size=SIZE, stride=1, channels=3, length=70)


@pytest.mark.parametrize("cls", [PCRPath, RidgePath, PLSSVDPath, SBTRPath])
def test_path_state_dict_round_trip(cls, tmp_path):
    x, y, xv, _ = setup(1)
    path = cls().fit(x, y)
    torch.save(path.state_dict(), tmp_path / "p.pt")
    fresh = cls()
    fresh.load_state_dict(torch.load(tmp_path / "p.pt", weights_only=True))
    grid = fresh.default_grid()[:3]
    torch.testing.assert_close(fresh.predict(xv, grid), path.predict(xv, grid), rtol=0, atol=0)


@pytest.mark.parametrize("name", list(GRIDS))
def test_path_float32(name):
    # float32: merged predictions within 1e-3 (relative to max) of float64 here.
    x, y, xv, length = setup(1)
    x32, y32, xv32, _ = setup(1, dtype=torch.float32)
    grid = GRIDS[name][1:3]
    kw = dict(size=SIZE, stride=1, channels=Q, length=length)
    m64 = REGRESSORS[name].path().fit(x, y).predict_merged(xv, grid, **kw)
    m32 = REGRESSORS[name].path().fit(x32, y32).predict_merged(xv32, grid, **kw)
    assert m32.dtype == torch.float32
    assert rel(m32.double(), m64) <= 1e-3


def test_ada_lowrank_fill_and_gaps():
    # stride > size leaves gaps that no window covers: they get the fill value.
    g = torch.Generator().manual_seed(0)
    t = torch.randn(1, 4, 2, generator=g, dtype=F64)
    b = torch.randn(2, 3, generator=g, dtype=F64)
    f = torch.ones(1, 2, dtype=F64)
    out = ada_lowrank(t, b, f, size=3, stride=5, channels=1, length=20, fill=-7.0)
    y = t[0] @ b
    for w in range(4):
        torch.testing.assert_close(out[0, 0, 0, 5 * w : 5 * w + 3], y[w])
        assert bool((out[0, 0, 0, 5 * w + 3 : 5 * w + 5] == -7.0).all())
    with pytest.raises(ValueError, match="more than length"):
        ada_lowrank(t, b, f, size=3, stride=5, channels=1, length=10)
