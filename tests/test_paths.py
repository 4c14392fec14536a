"""Regularisation paths: every grid entry equals the separately fitted model."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as tF
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import torchrr.functional.lowrank as lowrank
from torchrr.functional import WindowSpec, unfold, zscore
from torchrr.functional.lowrank import ada_lowrank, ada_path, window_scores, window_scores_use_fft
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
from torchrr.nn.regressors.base import gram_svd_flipped, svd_flipped, thin_svd

F64 = torch.float64


def windows(x, size, stride):
    """Reference windowing with torch's unfold: (B, C, m) -> (B, n, C*size), channel-major."""
    return tF.unfold(x[..., None], (size, 1), stride=(stride, 1)).transpose(1, 2)


def ada(y, size, stride, length):
    """Reference ADA, fold(Y) / fold(ones): (B, n, C*size) -> (B, C, length).

    Uncovered samples (0 / 0) get 0, the default fill of a WindowSpec.
    """

    def fold(t):
        return tF.fold(t.transpose(1, 2), (length, 1), (size, 1), stride=(stride, 1))[..., 0]

    return torch.nan_to_num(fold(y) / fold(torch.ones_like(y)), nan=0.0)


def predict_merged(path, X, grid, *, size, stride, channels, length, **kw):
    """ADA-merged path predictions of windows X (B, n, p), through ``ada_path``."""
    scores = (path.weights_.mT @ X.mT).mT
    spec = WindowSpec(size, stride)
    return ada_path(
        scores, path.loadings_, path.filters(grid), spec, channels=channels, length=length, **kw
    )


def predict_merged_signal(
    path, z, grid, *, x_mean, x_std, size, stride, channels, method="auto", **kw
):
    """As predict_merged, with the scores computed from the raw signal by window_scores."""
    scores = window_scores(
        z, path.weights_, size=size, stride=stride, mean=x_mean, std=x_std, method=method
    )
    spec = WindowSpec(size, stride)
    return ada_path(
        scores,
        path.loadings_,
        path.filters(grid),
        spec,
        channels=channels,
        length=z.shape[-1],
        **kw,
    )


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
    path = cls().path().fit(x, y)
    grid = GRIDS[name]
    g = torch.Generator().manual_seed(5)
    scale = torch.rand(y.shape[1], generator=g, dtype=F64) + 0.5
    offset = torch.randn(y.shape[1], generator=g, dtype=F64)
    pred = path.predict(xv, grid)
    merged = predict_merged(
        path,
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
    merged = predict_merged(path, xv, grid, **kw)
    per_item = torch.cat([predict_merged(path, xi[None], grid, **kw) for xi in xv], dim=1)
    torch.testing.assert_close(merged, per_item)
    for i, v in enumerate(grid):
        assert rel(merged[i], ada(PCR(v).fit(x, y)(xv), SIZE, 2, length)) <= 1e-9


@pytest.mark.parametrize("penalty", ["ridge", "triangular", "difference-triangular"])
def test_fir_path_entries(penalty):
    z, u = signals()
    s = SIZE
    x = windows(z, s, 1).reshape(-1, O * s)
    y = u[:, :, s // 2 : u.shape[-1] - s + 1 + s // 2].transpose(1, 2).reshape(-1, Q)
    x = x.reshape(-1, O, s)  # the lag axis apart: the penalty acts per channel
    path = FIR(penalty=penalty).path().fit(x, y)
    assert isinstance(path, FIRPath)
    grid = path.default_grid()
    assert len(grid) == 30
    sub = grid[::7]
    flat = x.reshape(-1, O * s)
    pred = path.predict(flat, sub)
    # predict forms the p x q maps first here (few targets); the scores route agrees.
    scores = flat @ path.weights_
    by_scores = torch.stack([(scores * f) @ path.loadings_ for f in path.filters(sub)])
    assert rel(pred, by_scores) <= 1e-12
    for i, a in enumerate(sub):
        est = FIR(a, penalty).fit(x, y)
        assert rel(pred[i], est(flat)) <= 1e-9
        reg = path.regressor(a)
        assert reg.penalty == penalty and rel(reg.coef_, est.coef_) <= 1e-9
    # The centre target is placed, not ADA-merged: the low-rank ADA refuses its spec.
    with pytest.raises(ValueError, match="merges by ADA"):
        ada_path(
            flat[None] @ path.weights_,
            path.loadings_,
            path.filters(sub),
            WindowSpec(s, target="centre"),
            channels=Q,
            length=70,
        )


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
        path = cls().path().fit(x, y)
        assert path.default_grid() == latent_grid(path.max_components_)
    assert PCR().path().fit(x, y).max_components_ == 14  # rank X = o * s
    assert PLSSVD().path().fit(x, y).max_components_ == 14  # rank X'Y = min(p, r)
    ridge = Ridge().path().fit(x, y)
    grid = ridge.default_grid()
    s = torch.linalg.svdvals(x)
    assert len(grid) == 30
    np.testing.assert_allclose([grid[0], grid[-1]], [float(s.min()) * 1e-5, float(s.max())])
    np.testing.assert_allclose(np.diff(np.log(grid)), np.log(grid[1] / grid[0]), rtol=1e-10)
    assert alpha_grid(s, 5)[-1] == pytest.approx(float(s.max()))
    path = PCR().path().fit(x, y)
    with pytest.raises(ValueError, match=r"n_components=15 .* \[1, 14\]"):
        path.predict(x, [3, 15])
    with pytest.raises(ValueError, match="must not be empty"):
        path.predict(x, [])
    with pytest.raises(ValueError, match=">= 0"):
        ridge.predict(x, [-1.0])
    with pytest.raises(RuntimeError, match=r"call \.fit"):
        PCRPath().predict(x, [1])
    with pytest.raises(ValueError, match="3-D"):
        ada_path(
            x @ path.weights_,
            path.loadings_,
            path.filters([1]),
            WindowSpec(SIZE),
            channels=Q,
            length=70,
        )
    with pytest.raises(ValueError, match="channels \\* size"):
        predict_merged(path, x[None], [1], size=SIZE, stride=1, channels=3, length=70)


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
    m64 = predict_merged(REGRESSORS[name]().path().fit(x, y), xv, grid, **kw)
    m32 = predict_merged(REGRESSORS[name]().path().fit(x32, y32), xv32, grid, **kw)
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


# -- scores from the raw signal ------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    batch=st.integers(1, 3),
    channels=st.integers(1, 3),
    size=st.integers(1, 12),
    stride=st.integers(1, 5),
    extra=st.integers(0, 30),
    components=st.integers(1, 9),
    standardize=st.sampled_from(["none", "mean", "std", "both", "scalar"]),
    seed=st.integers(0, 2**16),
)
def test_window_scores_equal_unfold_matmul(
    batch, channels, size, stride, extra, components, standardize, seed
):
    m = size + extra
    assume(stride <= m or size == m)  # a longer stride is refused (tests/test_reliability_numerics)
    g = torch.Generator().manual_seed(seed)
    p = channels * size
    # A large offset checks that the per-channel shift keeps the FFT route accurate.
    z = 3.0 * torch.randn(batch, channels, m, generator=g, dtype=F64) + 50.0
    w = torch.randn(p, components, generator=g, dtype=F64)
    mean = torch.randn(p, generator=g, dtype=F64) + 50.0
    std = torch.rand(p, generator=g, dtype=F64) + 0.5
    if standardize == "scalar":
        mean, std = mean[:1], std[:1]
    mean = mean if standardize in ("mean", "both", "scalar") else None
    std = std if standardize in ("std", "both", "scalar") else None
    x = unfold(z, size, stride)
    x = x - mean if mean is not None else x
    x = x / std if std is not None else x
    ref = x @ w
    for method in ("fft", "matmul", "auto"):
        out = window_scores(z, w, size=size, stride=stride, mean=mean, std=std, method=method)
        assert out.shape == ref.shape
        assert rel(out, ref) <= 1e-12


def test_window_scores_chunks_and_choice(monkeypatch):
    g = torch.Generator().manual_seed(3)
    z = torch.randn(2, 2, 90, generator=g, dtype=F64)
    w = torch.randn(20, 13, generator=g, dtype=F64)
    mean, std = torch.randn(20, generator=g, dtype=F64), torch.rand(20, generator=g, dtype=F64) + 1
    ref = zscore(unfold(z, 10, 4), mean, std) @ w
    monkeypatch.setattr(lowrank, "_CHUNK_ELEMENTS", 500)  # several chunks of components
    out = window_scores(z, w, size=10, stride=4, mean=mean, std=std, method="fft")
    assert rel(out, ref) <= 1e-12
    # Component-major storage, as ada_lowrank reads it.
    assert out.transpose(1, 2).is_contiguous()
    # Small problems use the product; the dissertation's sizes use the FFT.
    assert not window_scores_use_fft(1, 2, 70, 7, 1, 14)
    assert window_scores_use_fft(1, 2, 8924, 1925, 1, 3850)
    with pytest.raises(ValueError, match="rows"):
        window_scores(z, w[:-1], size=10, stride=4)
    with pytest.raises(ValueError, match="method"):
        window_scores(z, w, size=10, stride=4, method="conv")
    with pytest.raises(ValueError, match="mean"):
        window_scores(z, w, size=10, stride=4, mean=mean[:3])


@pytest.mark.parametrize("name", list(GRIDS))
@pytest.mark.parametrize("stride", [1, 3])
def test_predict_merged_signal_equals_predict_merged(name, stride):
    z, u = signals()
    x, y = windows(z, SIZE, stride), windows(u, SIZE, stride)
    x = x.reshape(-1, x.shape[-1])
    mean, std = x.mean(0), x.std(0)
    ym, ys = y.reshape(-1, y.shape[-1]).mean(0), y.reshape(-1, y.shape[-1]).std(0)
    path = REGRESSORS[name]().path().fit((x - mean) / std, ((y - ym) / ys).reshape(-1, y.shape[-1]))
    zv, _ = signals(b=2, seed=1)
    grid = GRIDS[name]
    kw = dict(size=SIZE, stride=stride, channels=Q, length=zv.shape[-1], y_scale=ys, y_offset=ym)
    ref = predict_merged(path, zscore(unfold(zv, SIZE, stride), mean, std), grid, **kw)
    kw.pop("length")
    out = predict_merged_signal(path, zv, grid, x_mean=mean, x_std=std, **kw)
    assert rel(out, ref) <= 1e-10
    # These sizes would pick the product: force the FFT route too.
    out = predict_merged_signal(path, zv, grid, x_mean=mean, x_std=std, method="fft", **kw)
    assert out.shape == ref.shape
    assert rel(out, ref) <= 1e-10


def test_predict_merged_signal_checks():
    x, y, _, _ = setup(1)
    path = PCRPath().fit(x, y)
    zv, _ = signals(b=1, o=3)
    with pytest.raises(ValueError, match="rows"):
        window_scores(zv, path.weights_, size=SIZE)
    zv, _ = signals(b=1)
    kw = dict(x_mean=None, x_std=None, size=SIZE, stride=1)
    with pytest.raises(ValueError, match="channels \\* size"):
        predict_merged_signal(path, zv, [1], channels=3, **kw)
    with pytest.raises(RuntimeError, match=r"call \.fit"):
        PCRPath().filters([1])
    out = predict_merged_signal(path, zv, [2, 5], channels=Q, **kw)
    ref = predict_merged(
        path, windows(zv, SIZE, 1), [2, 5], size=SIZE, stride=1, channels=Q, length=zv.shape[-1]
    )
    assert rel(out, ref) <= 1e-12


# -- Gram-matrix decomposition -------------------------------------------------------------


def well_conditioned(n=300, p=20, cond=10.0, seed=0):
    g = torch.Generator().manual_seed(seed)
    q1, _ = torch.linalg.qr(torch.randn(n, p, generator=g, dtype=F64))
    q2, _ = torch.linalg.qr(torch.randn(p, p, generator=g, dtype=F64))
    s = torch.logspace(0, -torch.log10(torch.tensor(cond)).item(), p, dtype=F64)
    return (q1 * s) @ q2.mT


@pytest.mark.parametrize("transpose", [False, True])
def test_gram_svd_equals_svd_well_conditioned(transpose):
    # s_max / s_min = 10: factors agree to ~eps * cond^2; 1e-11 leaves a wide margin.
    a = well_conditioned()
    a = a.mT.contiguous() if transpose else a
    u, s, v, k = svd_flipped(a)
    u2, s2, v2, k2 = gram_svd_flipped(a)
    assert k == k2 == 20
    assert rel(s2, s) <= 1e-12
    assert float((u2 - u).abs().max()) <= 1e-11
    assert float((v2 - v).abs().max()) <= 1e-11
    assert thin_svd(a, "gram")[3] == k
    with pytest.raises(ValueError, match="decomposition"):
        thin_svd(a, "qr")


def test_gram_svd_ill_conditioned_drops_components():
    # s spans 1 .. 1e-12: the Gram route keeps only s_i > s_max * sqrt(min(n, p) * eps)
    # (about 6.7e-8 here), and those it keeps lose accuracy as eps * (s_max / s_i)^2.
    a = well_conditioned(cond=1e12)
    _, s, _, k = svd_flipped(a)
    _, s2, _, k2 = gram_svd_flipped(a)
    cutoff = float(s[0]) * (20 * torch.finfo(F64).eps) ** 0.5
    assert k == 20
    assert k2 == int((s > cutoff).sum()) == 12
    err = (s2 - s[:k2]).abs() / s[:k2]
    bound = 100 * torch.finfo(F64).eps * (s[0] / s[:k2]) ** 2
    assert bool((err <= bound.clamp_min(1e-15)).all())


@pytest.mark.parametrize("cls", [PCR, Ridge])
def test_gram_decomposition_regressors_and_paths(cls):
    a = well_conditioned(n=200, p=14, cond=30.0)
    g = torch.Generator().manual_seed(1)
    y = a @ torch.randn(14, 3, generator=g, dtype=F64) + 0.1 * torch.randn(
        200, 3, generator=g, dtype=F64
    )
    grid = [1, 5, 14] if cls is PCR else [0.0, 0.1, 1.0]
    path = cls(decomposition="gram").path().fit(a, y)
    ref_path = cls().path().fit(a, y)
    assert path.decomposition == "gram" and "gram" in repr(path)
    for key in ("singular_values_", "weights_", "loadings_"):
        assert rel(getattr(path, key), getattr(ref_path, key)) <= 1e-10
    pred = path.predict(a, grid)
    for i, v in enumerate(grid):
        est = cls(v, decomposition="gram").fit(a, y)
        ref = cls(v).fit(a, y)
        assert rel(est.coef_, ref.coef_) <= 1e-10
        assert rel(pred[i], ref(a)) <= 1e-10
        assert path.regressor(v).decomposition == "gram"
    with pytest.raises(ValueError, match="decomposition"):
        cls(grid[0], decomposition="eig")
    with pytest.raises(ValueError, match="decomposition"):
        type(cls().path())(decomposition="eig")


@pytest.mark.parametrize("name", list(GRIDS))
@pytest.mark.parametrize("dtype", [F64, torch.float32])
def test_ada_fir_path_equals_the_fold_reference(name, dtype):
    """Stride 1: FIR filtering inside, the exact merge at the ends, against fold(Y)/fold(1)
    of every grid value's explicit window predictions."""
    from torchrr.functional import ada_fir_taps, ada_path_fir

    z, u = signals()
    x, y = windows(z, SIZE, 1), windows(u, SIZE, 1)
    x, y = x.reshape(-1, x.shape[-1]), y.reshape(-1, y.shape[-1])
    mean, std, ym, ys = x.mean(0), x.std(0), y.mean(0), y.std(0)
    path = REGRESSORS[name]().path().fit((x - mean) / std, (y - ym) / ys)
    zv = signals(b=2, m=90, seed=1)[0]
    grid = GRIDS[name]
    xv = zscore(unfold(zv, SIZE, 1), mean, std)
    reference = torch.stack(
        [ada(path.regressor(v)(xv) * ys + ym, SIZE, 1, zv.shape[-1]) for v in grid]
    )
    cast = [t.to(dtype) for t in (path.weights_, path.loadings_, mean, std, ys, ym)]
    weights, loadings, mean, std, ys, ym = cast
    filters = path.filters(grid).to(dtype)
    taps, const, level = ada_fir_taps(
        weights,
        loadings,
        filters,
        size=SIZE,
        in_channels=O,
        out_channels=Q,
        x_mean=mean,
        x_std=std,
        y_scale=ys,
        y_offset=ym,
    )
    assert taps.shape == (len(grid), Q, O, 2 * SIZE - 1) and taps.dtype == dtype

    def exact(part):
        scores = window_scores(part, weights, size=SIZE, mean=mean, std=std)
        spec = WindowSpec(SIZE, 1)
        return ada_path(
            scores,
            loadings,
            filters,
            spec,
            channels=Q,
            length=part.shape[-1],
            y_scale=ys,
            y_offset=ym,
        )

    out = ada_path_fir(zv.to(dtype), taps, const, level, edges=exact)
    assert out.shape == reference.shape and out.dtype == dtype
    assert rel(out.double(), reference) <= (1e-10 if dtype == F64 else 1e-4)
    with pytest.raises(ValueError, match="needs m >= 4 s - 4"):
        ada_path_fir(zv[..., :20], taps, const, level, edges=exact)


def test_reconstruction_path_takes_the_fir_route_on_long_records():
    from torchrr import ReconstructionPath
    from torchrr.functional import ada_path_fir_is_cheaper

    z, u = signals(b=2, m=400)
    zt = signals(b=2, m=1000, seed=3)[0]
    assert ada_path_fir_is_cheaper(1000, SIZE)
    assert not ada_path_fir_is_cheaper(11 * SIZE, SIZE)
    for name in GRIDS:
        path = ReconstructionPath(SIZE, name).fit(u, z)
        grid = GRIDS[name]
        lowrank = path._ada_lowrank(zt, path.path.filters(grid))
        assert rel(path.reconstruct_path(zt, grid), lowrank) <= 1e-10
