"""The structured route: window moments from the signals, and paths fitted from the Gram."""

from __future__ import annotations

import warnings

import pytest
import torch
from conftest import smooth_noise
from hypothesis import given, settings
from hypothesis import strategies as st

from torchrr import ReconstructionPath, ResponseReconstructor
from torchrr.functional import WindowSpec, window_moments, window_pairs, zscore_stats
from torchrr.nn.regressors import PCR, SBTR, Ridge
from torchrr.nn.regressors.base import (
    GRAM_RESOLUTION,
    StructuredRouteWarning,
    gram_route,
)
from torchrr.selection import grid_search

F64 = torch.float64


def rel(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).abs().max() / b.abs().max().clamp_min(1e-300))


def reference_moments(z, u, size, stride):
    """unfold + zscore_stats + matmul, the definition."""
    X, Y = window_pairs(z, u, WindowSpec(size, stride))
    mx, sx = zscore_stats(X)
    my, sy = zscore_stats(Y)
    Xs, Ys = (X - mx) / sx, (Y - my) / sy
    return X.shape[0], mx, sx, Xs.mT @ Xs, my, sy, Xs.mT @ Ys, Ys.mT @ Ys


@settings(max_examples=40, deadline=None)
@given(
    size=st.integers(1, 12),
    stride=st.integers(1, 15),
    o=st.integers(1, 3),
    q=st.integers(1, 2),
    extra=st.lists(st.integers(0, 40), min_size=1, max_size=3),
    offset=st.floats(-1e3, 1e3),
    method=st.sampled_from(["correlation", "direct", "auto"]),
    seed=st.integers(0, 2**16),
)
def test_window_moments_equal_unfold(size, stride, o, q, extra, offset, method, seed):
    # Several recordings of different lengths (windows never straddle two), large offsets
    # (the products are centred after an exact shift): agreement to ~1e-13 in float64,
    # relative to the largest entry (to 1 where all vanish: a single window is constant).
    g = torch.Generator().manual_seed(seed)
    lengths = [size + e for e in extra]
    z = [torch.randn(o, m, generator=g, dtype=F64) * 3 + offset for m in lengths]
    u = [torch.randn(q, m, generator=g, dtype=F64) - offset / 7 for m in lengths]
    try:
        ref = reference_moments(z, u, size, stride)
    except ValueError as err:  # a stride past the end of a recording is refused alike
        with pytest.raises(ValueError, match=str(err)[:20]):
            window_moments(z, u, size, stride, method=method)
        return
    mom = window_moments(z, u, size, stride, method=method, target_gram=True)
    assert mom.n == ref[0]
    # The products are centred by the channel means, then by the column means: rounding
    # grows as (channel spread / column std)^2, about 1 for long recordings, large for a
    # few windows whose columns happen to be nearly constant.
    X, Y = window_pairs(z, u, WindowSpec(size, stride))
    spread = [
        float(((W - W.mean()).pow(2).mean(0).sqrt() / sd).amax())
        for W, sd in ((X, ref[2]), (Y, ref[5]))
    ]
    tol = 1e-13 * max(1.0, spread[0] ** 2, spread[0] * spread[1], spread[1] ** 2)
    assert len(mom) == len(ref)
    for got, want in zip(mom[1:], ref[1:]):
        assert float((got - want).abs().max()) <= tol * max(1.0, float(want.abs().max()))


def test_window_moments_without_drives_and_constant_columns():
    z = [torch.randn(2, 80, dtype=F64), torch.randn(2, 50, dtype=F64)]
    z[0][1] = 5.0  # a constant channel: std 1, as zscore_stats sets it
    z[1][1] = 5.0
    X, _ = window_pairs(z, None, WindowSpec(9, 2))
    mx, sx = zscore_stats(X)
    ref = (X.shape[0], mx, sx, ((X - mx) / sx).mT @ ((X - mx) / sx))
    mom = window_moments(z, None, 9, 2)
    assert mom.cross is None and mom.y_mean is None
    assert bool((mom.x_std[9:] == 1).all())
    assert mom.n == ref[0]
    for got, want in zip(mom[1:4], ref[1:4]):
        assert rel(got, want) <= 1e-12


def test_window_moments_errors():
    z = [torch.randn(2, 30, dtype=F64)]
    with pytest.raises(ValueError, match="fewer than the window size"):
        window_moments(z, None, 40)
    with pytest.raises(ValueError, match="same number of recordings"):
        window_moments(z, [torch.randn(1, 31, dtype=F64)], 5)
    with pytest.raises(ValueError, match="method"):
        window_moments(z, None, 5, method="qr")
    with pytest.raises(ValueError, match="target_gram needs the drives"):
        window_moments(z, None, 5, target_gram=True)


def band_limited(m: int, seed: int, noise: float = 0.0):
    """A smooth drive and two filtered responses: windows of rank well below p."""
    g = torch.Generator().manual_seed(seed)
    spec = torch.zeros(1, 1, m // 2 + 1, dtype=torch.complex128)
    spec[..., 1 : m // 12] = torch.randn(1, 1, m // 12 - 1, generator=g, dtype=torch.complex128)
    u = torch.fft.irfft(spec, n=m) * m**0.5
    kernel = torch.exp(-torch.arange(30, dtype=F64) / 6.0)
    z1 = torch.nn.functional.conv1d(u, kernel.flip(0).reshape(1, 1, -1), padding=29)[..., :m]
    z = torch.cat([z1, u.cumsum(-1) / 40], 1)
    return u, z + noise * torch.randn(z.shape, generator=g, dtype=F64)


@pytest.mark.parametrize("stride", [1, 4])
@pytest.mark.parametrize("noise", [1e-3, 0.0])
def test_structured_path_matches_svd(stride, noise):
    # noise 1e-3: full rank, every component resolved: within 1e-8 over the whole path
    # (measured 4e-15 ... 6e-10). noise 0: exact band-limited windows of numerical rank well
    # below p (s_min / s_max = 4e-13 by the SVD), where the Gram drops what lies under
    # s_max * 1.3e-7 and the components it keeps near there carry eps (s_max / s_i)^2
    # errors. Measured: ridge 5e-3 for alpha < 1e-7 s_max, 1e-4 at 2e-7 s_max, below 1e-8 for
    # alpha >= 1e-4 s_max; PCR 1e-7 at the largest L (28 and 44 latent variables kept of the
    # SVD's 37 and 51).
    u, z = band_limited(700, seed=0, noise=noise)
    uv, zv = band_limited(400, seed=1, noise=noise)
    for reg in ("ridge", "pcr"):
        svd = ReconstructionPath(40, reg, stride=stride).fit(u, z)
        structured = ReconstructionPath(
            40, {"class_path": reg, "init_args": {"decomposition": "structured"}}, stride=stride
        )
        with warnings.catch_warnings():
            warnings.simplefilter("error", StructuredRouteWarning)
            structured.fit(u, z)
        cutoff = float(structured.path.gram_cutoff_)
        assert svd.path.gram_cutoff_ is None
        assert (cutoff == 0.0) == (structured.max_components == min(len(z[0, 0]), 80))
        fresh = ReconstructionPath(
            40,
            Ridge(decomposition="structured")
            if reg == "ridge"
            else PCR(decomposition="structured"),
            stride=stride,
        )
        fresh.load_state_dict(structured.state_dict())
        assert float(fresh.path.gram_cutoff_) == cutoff
        for scaler in ("x_scaler", "y_scaler"):
            for key in ("mean_", "std_"):
                a = getattr(getattr(structured, scaler), key)
                assert rel(a, getattr(getattr(svd, scaler), key)) <= 1e-12
        if reg == "ridge":
            grid = svd.default_grid()
            s_max = float(svd.path.singular_values_[0])
            tight = [bool(noise) or a >= 1e-4 * s_max for a in grid]
            loose = 1e-2
        else:
            grid = [g for g in svd.default_grid() if g <= structured.max_components]
            tight = [bool(noise)] * len(grid)
            loose = 1e-6
            assert structured.max_components <= svd.max_components
            if noise:
                assert structured.max_components == svd.max_components
        ref = svd.reconstruct_path(zv, grid)
        got = structured.reconstruct_path(zv, grid)
        for r, g_, t in zip(ref, got, tight):
            assert rel(g_, r) <= (1e-8 if t else loose)


def test_structured_regressors_and_reconstructor_match_the_path():
    u, z = band_limited(500, seed=2, noise=1e-3)
    for est, ref in ((Ridge(1e-2, "structured"), Ridge(1e-2)), (PCR(12, "structured"), PCR(12))):
        a = ResponseReconstructor(30, est, stride=2).fit(u, z)
        b = ResponseReconstructor(30, ref, stride=2).fit(u, z)
        assert rel(a(z), b(z)) <= 1e-9
        X, Y = b.training_windows(u, z)
        Xs, Ys = b.x_scaler(X), b.y_scaler(Y)
        direct = type(est)(**est.get_params()).fit(Xs, Ys)
        assert rel(direct.coef_, a.map.coef_) <= 1e-7  # measured 1.3e-9
    with pytest.raises(ValueError, match="n_components"):
        PCR(10**4, "structured").fit(Xs, Ys)
    with pytest.raises(ValueError, match="gram must be"):
        Ridge(decomposition="structured").path().fit_gram(Xs, Xs.mT @ Ys, Xs.shape[0])


def test_gram_route_test_and_fallback():
    assert gram_route(10, (100, 10), F64) == "eigh"  # every component resolved
    assert gram_route(5, (100, 10), F64) == "eigh"  # resolution 4.7e-8 <= 1e-5
    assert gram_route(5, (100, 10), torch.float32) == "svd"  # resolution 1.1e-3
    assert (10 * torch.finfo(torch.float32).eps) ** 0.5 > GRAM_RESOLUTION
    # float32 windows of rank-deficient data: warned, then decomposed by the SVD of X.
    u, z = band_limited(400, seed=3)
    u, z = u.float(), z.float()
    path = ReconstructionPath(30, Ridge(decomposition="structured"))
    with pytest.warns(StructuredRouteWarning, match="SVD"):
        path.fit(u, z)
    assert path.path.gram_cutoff_ is None
    ref = ReconstructionPath(30, "ridge").fit(u, z)
    grid = ref.default_grid()[-10:]
    assert rel(path.reconstruct_path(z, grid), ref.reconstruct_path(z, grid)) <= 1e-4
    gram = torch.eye(3, dtype=torch.float32)
    gram[2, 2] = 1e-12
    with pytest.raises(ValueError, match="windows="):
        Ridge(decomposition="structured").path().fit_gram(gram, gram[:, :1], 50)


def test_structured_grid_search_picks_the_svd_cell(mimo_rig):
    u_tr, u_val = smooth_noise(1, 2, 700, seed=3, cutoff=30), smooth_noise(1, 2, 300, seed=4)
    kw = dict(
        train=(u_tr, mimo_rig(u_tr)),
        val=(u_val, mimo_rig(u_val)),
        window_sizes=[8, 12],
        strides=[1, 2],
        regressors=("ridge", "pcr", "sbtr"),
        alpha_grid=[1e-3, 0.1, 0.3, 1.0, 3.0],
        latent_grid=[2, 6, 10],
        verbose=False,
    )
    svd = grid_search(mimo_rig, **kw)
    structured = grid_search(mimo_rig, decomposition="structured", **kw)
    cell = ("window_size", "stride", "regressor", "value")
    assert {k: svd.best[k] for k in cell} == {k: structured.best[k] for k in cell}
    for a, b in zip(svd.table, structured.table, strict=True):
        assert (a["regressor"], a["value"]) == (b["regressor"], b["value"])
        assert a["cost"] == pytest.approx(b["cost"], rel=1e-6)
    assert structured.model.map.decomposition == "structured"  # the refit takes it too


@pytest.mark.parametrize("decomposition", ["svd", "gram", "structured"])
def test_fit_like_takes_the_decomposition_of_the_other_path(mimo_rig, decomposition):
    u = smooth_noise(1, 2, 400, seed=5, cutoff=30)
    z, zv = mimo_rig(u), mimo_rig(smooth_noise(1, 2, 150, seed=6))
    ridge = ReconstructionPath(10, Ridge(decomposition=decomposition), stride=2).fit(u, z)
    pcr = ReconstructionPath(10, PCR(decomposition=decomposition), stride=2)
    assert pcr.decomposition_key == ridge.decomposition_key
    taken = pcr.fit_like(ridge)
    fitted = ReconstructionPath(10, PCR(decomposition=decomposition), stride=2).fit(u, z)
    grid = fitted.default_grid()
    assert rel(taken.reconstruct_path(zv, grid), fitted.reconstruct_path(zv, grid)) <= 1e-12
    back = ReconstructionPath(10, Ridge(decomposition=decomposition), stride=2).fit_like(taken)
    alphas = ridge.default_grid()
    # V comes back from PCR's V / s: one rounding, amplified near alpha = 0 (the pseudo-inverse)
    assert rel(back.reconstruct_path(zv, alphas), ridge.reconstruct_path(zv, alphas)) <= 1e-10
    back.path.singular_values_.mul_(2)  # copies: the source is untouched
    assert torch.equal(ridge.path.singular_values_, fitted.path.singular_values_)


def test_fit_like_refuses_other_windows_and_paths(mimo_rig):
    u = smooth_noise(1, 2, 300, seed=5)
    ridge = ReconstructionPath(10, "ridge").fit(u, mimo_rig(u))
    for other in (ReconstructionPath(12, "pcr"), ReconstructionPath(10, "pcr", stride=2)):
        with pytest.raises(ValueError, match="same window and decomposition"):
            other.fit_like(ridge)
    assert ReconstructionPath(10, "sbtr").decomposition_key != ridge.decomposition_key
    with pytest.raises(ValueError, match="same window"):
        ReconstructionPath(10, "sbtr").fit_like(ridge)
    with pytest.raises(TypeError, match="fitted PCR or Ridge path"):
        PCR().path().adopt(ReconstructionPath(10, "sbtr").fit(u, mimo_rig(u)).path)


def counted_eighs(monkeypatch, module, rig) -> tuple[list[int], dict]:
    """Record the size of every Gram ``module`` eigendecomposes; and the search recordings
    and settings that the sharing tests below use."""
    calls = []
    real = module.gram_eigh_flipped

    def counted(gram, n, rtol=None):
        calls.append(gram.shape[0])
        return real(gram, n, rtol)

    monkeypatch.setattr(module, "gram_eigh_flipped", counted)
    u_tr, u_val = smooth_noise(1, 2, 500, seed=3, cutoff=30), smooth_noise(1, 2, 250, seed=4)
    kw = dict(train=(u_tr, rig(u_tr)), val=(u_val, rig(u_val)), window_sizes=[8, 12])
    return calls, kw


def test_search_decomposes_each_window_once(mimo_rig, monkeypatch):
    """PCR and Ridge on one window, with any merge, share one decomposition."""
    import torchrr.nn.regressors.paths as paths_module

    calls, kw = counted_eighs(monkeypatch, paths_module, mimo_rig)
    kw.update(
        merges=["ada", "average"],
        latent_grid=[2, 6],
        decomposition="structured",
        verbose=False,
    )
    both = grid_search(mimo_rig, regressors=("ridge", "pcr"), refit=False, **kw)
    o = len(mimo_rig.sensors)
    assert sorted(calls) == [o * 8, o * 12]  # 8 candidates, 2 decompositions
    alone = [grid_search(mimo_rig, regressors=(r,), refit=False, **kw) for r in ("ridge", "pcr")]
    rows = {(r["window_size"], r["merge"], r["regressor"], r["value"]): r for r in both.table}
    for r in alone[0].table + alone[1].table:
        key = (r["window_size"], r["merge"], r["regressor"], r["value"])
        assert rows[key]["cost"] == pytest.approx(r["cost"], rel=1e-9, abs=1e-12)


def test_search_shares_an_sbtr_decomposition_across_merges(mimo_rig, monkeypatch):
    """SBTR on one window decomposes once for every merge: the other merges' paths take its
    whole fitted state (same class, same parameters), and score as if fitted on their own."""
    import torchrr.nn.regressors.sbtr as sbtr_module

    calls, kw = counted_eighs(monkeypatch, sbtr_module, mimo_rig)
    kw.update(
        strides=[2],
        regressors=("sbtr",),
        latent_grid=[2, 6],
        decomposition="structured",
        fill="edge",
        verbose=False,
    )
    merges = ["middle", "ada", "last"]
    shared = grid_search(mimo_rig, merges=merges, refit=False, **kw)
    o, q = len(mimo_rig.sensors), 2
    assert sorted(calls) == sorted([q * 8, o * 8, q * 12, o * 12])  # X'X and Y'Y per window
    rows = {(r["window_size"], r["merge"], r["value"]): r["cost"] for r in shared.table}
    assert len(rows) == 2 * 3 * 2
    for merge in merges:
        for r in grid_search(mimo_rig, merges=[merge], refit=False, **kw).table:
            assert rows[(r["window_size"], merge, r["value"])] == r["cost"]
    fitted = ReconstructionPath(8, SBTR(decomposition="structured"), merge="ada").fit(*kw["train"])
    custom = ReconstructionPath(8, SBTR(rtol=1e-3), merge="ada")
    assert custom.decomposition_key != fitted.decomposition_key  # other parameters: no sharing
    with pytest.raises(ValueError, match="same window and decomposition"):
        custom.fit_like(fitted)


@pytest.mark.parametrize("length", [150, 700])  # the low-rank ADA, the FIR route
@pytest.mark.parametrize("merge", ["ada", "average"])
def test_reconstruct_shared_equals_each_path(mimo_rig, length, merge):
    from torchrr.reconstruct import reconstruct_shared

    u = smooth_noise(1, 2, 400, seed=5, cutoff=30)
    z, zv = mimo_rig(u), mimo_rig(smooth_noise(2, 2, length, seed=6))
    ridge = ReconstructionPath(10, Ridge(decomposition="structured"), merge=merge).fit(u, z)
    pcr = ReconstructionPath(10, PCR(decomposition="structured"), merge=merge).fit_like(ridge)
    grids = [[1, 4, 9], [1e-3, 0.5, 30.0]]
    for paths, gs in (([pcr, ridge], grids), ([ridge, pcr], grids[::-1])):
        joint = reconstruct_shared(paths, zv, gs)
        for p, g, d in zip(paths, gs, joint, strict=True):
            assert d.shape == (len(g), 2, 2, length)
            assert rel(d, p.reconstruct_path(zv, g)) <= 1e-12
    other = ReconstructionPath(12, "ridge", merge=merge).fit(u, z)  # another window: one by one
    joint = reconstruct_shared([ridge, other], zv, [[0.5], [0.5]])
    assert rel(joint[1], other.reconstruct_path(zv, [0.5])) == 0.0
    with pytest.raises(ValueError, match="one grid per path"):
        reconstruct_shared([ridge, pcr], zv, [[0.5]])


@pytest.mark.parametrize("stride", [1, 3])
@pytest.mark.parametrize("noise", [1e-3, 0.0])
def test_structured_sbtr_matches_the_svd(stride, noise):
    # SBTR decomposes X and Y: from X'X, Y'Y and X'Y, C = U_x'U_y S_y = S_x^-1 V_x'(X'Y)V_y.
    # L_max = min(rank X, rank Y) is set by the band-limited drive windows here (the noise is
    # on the responses only): 23-24 by the SVD, 17 by the Gram, which drops what lies under
    # its resolution. On the counts both keep the paths agree (measured 1e-12 to 8e-11).
    u, z = band_limited(700, seed=0, noise=noise)
    _, zv = band_limited(400, seed=1, noise=noise)
    svd = ReconstructionPath(40, "sbtr", stride=stride).fit(u, z)
    structured = ReconstructionPath(40, SBTR(decomposition="structured"), stride=stride)
    with warnings.catch_warnings():
        warnings.simplefilter("error", StructuredRouteWarning)
        structured.fit(u, z)
    assert structured.max_components <= svd.max_components
    grid = [g for g in svd.default_grid() if g <= structured.max_components]
    ref, got = svd.reconstruct_path(zv, grid), structured.reconstruct_path(zv, grid)
    for L, r, g_ in zip(grid, ref, got, strict=True):
        assert rel(g_, r) <= 1e-9, L
    # the estimator, the explicit-window route and the reference formula (eq. 3.35) agree
    X, Y = svd.training_windows(u, z)
    Xs, Ys = svd.x_scaler(X), svd.y_scaler(Y)
    L = grid[len(grid) // 2]
    ux, sx, vx = torch.linalg.svd(Xs, full_matrices=False)
    uy, sy, vy = torch.linalg.svd(Ys, full_matrices=False)
    eq = (vx[:L].mT / sx[:L]) @ (ux[:, :L].mT @ uy[:, :L] * sy[:L]) @ vy[:L]
    for est in (SBTR(L, "structured"), SBTR(L, "gram"), SBTR(L)):
        assert rel(est.fit(Xs, Ys).coef_, eq) <= 1e-12  # measured 2e-14
    direct = ResponseReconstructor(40, SBTR(L, "structured"), stride=stride).fit(u, z)
    assert rel(direct.map.coef_, structured.path.regressor(L).coef_) <= 1e-12


def test_structured_sbtr_errors_and_fallback():
    u, z = band_limited(300, seed=3)
    path = SBTR(decomposition="structured").path()
    g = torch.eye(4, dtype=F64)
    with pytest.raises(ValueError, match="target_gram"):
        path.fit_gram(g, g[:, :2], 10, target_gram=g)
    with pytest.raises(TypeError, match="target_gram"):
        path.fit_gram(g, g[:, :2], 10)
    rp = ReconstructionPath(20, SBTR(decomposition="structured"))
    with pytest.warns(StructuredRouteWarning, match=r"X'X \(40 columns\).*QR factor of each"):
        rp.fit(u.float(), z.float())  # float32, rank-deficient: the SVDs of the windows
    ref = ReconstructionPath(20, "sbtr").fit(u.float(), z.float())
    assert rp.max_components == ref.max_components
    grid = ref.default_grid()
    assert rel(rp.reconstruct_path(z.float(), grid), ref.reconstruct_path(z.float(), grid)) <= 1e-5
    # only Y'Y short of the cutoff asked for: X'X is resolved whole (a noisy response)
    _, zn = band_limited(300, seed=3, noise=1e-2)
    only_y = ReconstructionPath(20, SBTR(decomposition="structured", rtol=1e-9))
    with pytest.warns(
        StructuredRouteWarning, match=r"^Of the Gram matrices of the \d+ windows, Y'Y"
    ):
        only_y.fit(u, zn)
    exact = ReconstructionPath(20, SBTR(rtol=1e-9)).fit(u, zn)
    assert only_y.max_components == exact.max_components
    grid = exact.default_grid()
    assert rel(only_y.reconstruct_path(zn, grid), exact.reconstruct_path(zn, grid)) <= 1e-12
    bad = torch.eye(3, dtype=torch.float32)
    bad[2, 2] = 1e-12
    with pytest.raises(ValueError, match="windows="):
        path.fit_gram(bad, bad[:, :1], 50, target_gram=bad[:1, :1])


@pytest.mark.parametrize("regressor", ["fir_ridge", "fir_triangular", "fir_difference_triangular"])
@pytest.mark.parametrize("stride", [1, 3])
def test_structured_fir_matches_the_svd(regressor, stride):
    # Full-rank windows (noise 1e-3): the standard form's Gram resolves every component,
    # so the centre-target path is the SVD's up to rounding (measured 1e-14 ... 3e-11).
    u, z = band_limited(600, seed=4, noise=1e-3)
    _, zv = band_limited(300, seed=5, noise=1e-3)
    svd = ReconstructionPath(21, regressor, stride=stride).fit(u, z)
    structured = ReconstructionPath(
        21, {"class_path": regressor, "init_args": {"decomposition": "structured"}}, stride=stride
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", StructuredRouteWarning)
        structured.fit(u, z)
    for scaler in ("x_scaler", "y_scaler"):
        for key in ("mean_", "std_"):
            a = getattr(getattr(structured, scaler), key)
            assert a.shape == getattr(getattr(svd, scaler), key).shape
            assert rel(a, getattr(getattr(svd, scaler), key)) <= 1e-12
    assert structured.max_components == svd.max_components
    grid = svd.default_grid()
    for r, g_ in zip(svd.reconstruct_path(zv, grid), structured.reconstruct_path(zv, grid)):
        assert rel(g_, r) <= 1e-8
    one = ResponseReconstructor(21, structured.regressor.set_params(alpha=grid[5]), stride=stride)
    ref = ResponseReconstructor(21, svd.regressor.set_params(alpha=grid[5]), stride=stride)
    assert rel(one.fit(u, z)(zv), ref.fit(u, z)(zv)) <= 1e-8


def test_structured_fir_errors_and_fallback():
    from torchrr.nn.regressors import FIRTriangular

    path = FIRTriangular(decomposition="structured").path()
    g = torch.eye(6, dtype=F64)
    with pytest.raises(ValueError, match="multiple of channels=4"):
        path.fit_gram(g, g[:, :1], 10, channels=4)
    with pytest.raises(ValueError, match="decomposition"):
        FIRTriangular(decomposition="qr")
    # float32 windows of rank-deficient data: warned, then the SVD of the standard form.
    u, z = band_limited(400, seed=3)
    u, z = u.float(), z.float()
    rp = ReconstructionPath(15, FIRTriangular(decomposition="structured"))
    with pytest.warns(StructuredRouteWarning, match="standard-form"):
        rp.fit(u, z)
    ref = ReconstructionPath(15, "fir_triangular").fit(u, z)
    grid = ref.default_grid()[-10:]
    assert rel(rp.reconstruct_path(z, grid), ref.reconstruct_path(z, grid)) <= 1e-4
    bad = torch.eye(3, dtype=torch.float32)
    bad[2, 2] = 1e-12
    with pytest.raises(ValueError, match="windows="):
        path.fit_gram(bad, bad[:, :1], 50)
