"""The streamed QR factor of the window matrix, and the structured route's low-memory fallback."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from test_structured import band_limited, rel

from torchrr import ReconstructionPath
from torchrr.functional import (
    WindowSpec,
    stacked_triangular_factor,
    window_pairs,
    window_triangular_factor,
    zscore_stats,
)
from torchrr.nn.regressors import SBTR, Ridge
from torchrr.nn.regressors.base import StructuredRouteWarning, factor_svd_flipped
from torchrr.nn.regressors.ridge import RidgePath

F64 = torch.float64


@settings(max_examples=30, deadline=None)
@given(
    size=st.integers(1, 10),
    stride=st.integers(1, 6),
    o=st.integers(1, 3),
    q=st.integers(1, 2),
    extra=st.lists(st.integers(6, 60), min_size=1, max_size=3),
    rows=st.integers(1, 40),
    centre=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_factor_is_that_of_the_z_scored_windows(size, stride, o, q, extra, rows, centre, seed):
    # Against numpy on the windows window_pairs stacks: R'R = X'X, R'(Q'Y) = X'Y and the
    # singular values, for blocks that split recordings anywhere (rows) and any stride.
    g = torch.Generator().manual_seed(seed)
    z = [torch.randn(o, size + e, generator=g, dtype=F64) + 3 for e in extra]
    u = [torch.randn(q, zi.shape[-1], generator=g, dtype=F64) for zi in z]
    spec = WindowSpec(size, stride, target="centre" if centre else "window")
    X, Y = window_pairs(z, u, spec)
    (mx, sx), (my, sy) = zscore_stats(X), zscore_stats(Y)
    Xs, Ys = ((X - mx) / sx).numpy(), ((Y - my) / sy).numpy()
    qr = window_triangular_factor(
        z, size, stride, mx, sx, u=u, u_mean=my, u_std=sy, centre=centre, rows=rows
    )
    r, qty = qr.r.numpy(), qr.qty.numpy()
    assert r.shape == (min(Xs.shape), Xs.shape[1]) and qty.shape == (r.shape[0], Ys.shape[1])
    assert np.array_equal(np.triu(r), r)
    scale = np.abs(Xs).max() ** 2 * Xs.shape[0]
    np.testing.assert_allclose(r.T @ r, Xs.T @ Xs, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(r.T @ qty, Xs.T @ Ys, rtol=0, atol=1e-13 * scale)
    s_ref = np.linalg.svd(Xs, compute_uv=False)
    np.testing.assert_allclose(np.linalg.svd(r, compute_uv=False), s_ref, atol=1e-12 * s_ref[0])
    alone = window_triangular_factor(z, size, stride, mx, sx, rows=rows)
    assert alone.qty is None and torch.equal(alone.r.abs(), qr.r.abs())


def test_blocks_and_factor_errors():
    z = [torch.randn(2, 50, dtype=F64)]
    # blocks of any lengths, the later ones longer than the first (taken in pieces)
    X, Y = torch.randn(30, 6, dtype=F64), torch.randn(30, 2, dtype=F64)
    cuts = [2, 9, 1, 18]
    qr = stacked_triangular_factor(X.split(cuts), Y.split(cuts))
    ref = np.linalg.qr(np.hstack([X.numpy(), Y.numpy()]), mode="r")
    np.testing.assert_allclose(np.abs(qr.r.numpy()), np.abs(ref[:6, :6]), atol=1e-13)
    np.testing.assert_allclose(np.abs(qr.qty.numpy()), np.abs(ref[:6, 6:]), atol=1e-13)
    few = stacked_triangular_factor([X[:2], X[2:4]])  # fewer rows than columns
    assert few.r.shape == (4, 6) and rel(few.r.mT @ few.r, X[:4].mT @ X[:4]) <= 1e-14
    with pytest.raises(ValueError, match="at least one block"):
        stacked_triangular_factor([])
    with pytest.raises(ValueError, match="block 1 has 3 columns"):
        stacked_triangular_factor([torch.randn(5, 4, dtype=F64), torch.randn(5, 3, dtype=F64)])
    with pytest.raises(TypeError, match="dtype"):
        stacked_triangular_factor([torch.randn(5, 4, dtype=F64), torch.randn(5, 4)])
    x, y = torch.randn(5, 4, dtype=F64), torch.randn(5, 2, dtype=F64)
    with pytest.raises(ValueError, match="target block 0 has 4 rows, block 0 has 5"):
        stacked_triangular_factor([x], [y[:4]])
    with pytest.raises(ValueError, match="target block 1 has 3 columns"):
        stacked_triangular_factor([x, x], [y, torch.randn(5, 3, dtype=F64)])
    with pytest.raises(TypeError, match="dtype"):
        stacked_triangular_factor([x], [y.float()])
    with pytest.raises(ValueError, match="fewer blocks"):
        stacked_triangular_factor([x, x], [y])
    with pytest.raises(ValueError, match="more blocks"):
        stacked_triangular_factor([x], [y, y])
    with pytest.raises(ValueError, match="NaN"):
        stacked_triangular_factor([torch.full((3, 2), float("nan"), dtype=F64)])
    with pytest.raises(ValueError, match="NaN"):
        window_triangular_factor(
            [torch.full((2, 50), float("inf"), dtype=F64)],
            8,
            1,
            *[torch.zeros(16, dtype=F64), torch.ones(16, dtype=F64)],
        )
    mean, std = torch.zeros(16, dtype=F64), torch.ones(16, dtype=F64)
    with pytest.raises(ValueError, match="16 entries, got 15"):
        window_triangular_factor(z, 8, 1, mean[:15], std[:15])
    with pytest.raises(ValueError, match="u_mean and u_std"):
        window_triangular_factor(z, 8, 1, mean, std, u=[torch.randn(1, 50, dtype=F64)])
    with pytest.raises(ValueError, match="same number of recordings"):
        window_triangular_factor(z, 8, 1, mean, std, u=[torch.randn(1, 49, dtype=F64)])


def test_factor_svd_is_the_svd_of_x():
    # Noise-free band-limited windows: s_min / s_max far below sqrt(eps), which the Gram
    # cannot see; the factor's SVD resolves the SVD of X's rank, with its singular values.
    u, z = band_limited(700, seed=0)
    X, Y = window_pairs([z[0]], [u[0]], WindowSpec(40, 1))
    qr = stacked_triangular_factor(X.split(50), Y.split(50))
    uu, s, v, k = factor_svd_flipped(qr.r, X.shape[0])
    s_ref = np.linalg.svd(X.numpy(), compute_uv=False)
    assert k == int((s_ref > s_ref[0] * max(X.shape) * np.finfo(float).eps).sum())
    assert k > 40  # well past the 28 components the Gram resolves here
    np.testing.assert_allclose(s.numpy(), s_ref[:k], rtol=0, atol=1e-12 * s_ref[0])
    # Ridge fits (eq. 3.22) along the path against numpy's SVD of X: the same predictions
    # with U'Y = U_R'(Q'Y) (measured 8e-15 ... 9e-14).
    uu_ref, _, vh_ref = np.linalg.svd(X.numpy(), full_matrices=False)
    loadings_ref = uu_ref[:, :k].T @ Y.numpy()
    for alpha in (1e-2, 1e-4, 1e-6):
        a = alpha * float(s[0])
        f, f_ref = s / (s**2 + a**2), s_ref[:k] / (s_ref[:k] ** 2 + a**2)
        pred = X @ ((v * f) @ (uu.mT @ qr.qty))
        ref = X.numpy() @ ((vh_ref[:k].T * f_ref) @ loadings_ref)
        assert rel(pred, torch.from_numpy(ref)) <= 1e-9
    assert bool((v.gather(0, v.abs().argmax(0)[None]) > 0).all())  # V-based signs
    _, _, _, cut = factor_svd_flipped(qr.r, X.shape[0], rtol=1e-5)
    assert cut == int((s_ref > 1e-5 * s_ref[0]).sum())


@pytest.mark.parametrize(
    "regressor", ["ridge", "pcr", "sbtr", "fir_ridge", "fir_difference_triangular"]
)
@pytest.mark.parametrize("stride", [1, 3])
def test_structured_fallback_never_forms_the_windows(regressor, stride, monkeypatch):
    # rtol = 0 asks for every component the SVD of X resolves; noise-free band-limited
    # windows have more than the Gram can see, so the structured fit falls back. It must do
    # so without a window matrix (the pipeline's windowing is disabled) and give the path of
    # the SVD route, which forms and decomposes X (measured 2e-14 ... 1.2e-8; the Gram route
    # without the cutoff is 1e-4 ... 5e-4 off on ridge).
    u, z = band_limited(900, seed=1)
    _, zv = band_limited(400, seed=2)
    spec = {"class_path": regressor, "init_args": {"rtol": 0.0}}
    svd = ReconstructionPath(30, spec, stride=stride).fit(u, z)
    spec["init_args"]["decomposition"] = "structured"
    structured = ReconstructionPath(30, spec, stride=stride)

    def no_windows(*args, **kwargs):
        raise AssertionError("the fallback formed the window matrix")

    monkeypatch.setattr(structured, "_scaled_training_windows", no_windows)
    with pytest.warns(StructuredRouteWarning, match="QR factor"):
        structured.fit(u, z)
    assert structured.max_components == svd.max_components
    assert getattr(structured.path, "gram_cutoff_", None) is None
    grid = svd.default_grid()
    assert rel(structured.reconstruct_path(zv, grid), svd.reconstruct_path(zv, grid)) <= 1e-6


def test_sbtr_fallback_on_y_alone_keeps_the_gram_of_x():
    # A noisy response resolves X'X whole; the smooth drive's Y'Y is short of rtol: only
    # Y's factor is taken (X's stream would need the windows of both).
    u, z = band_limited(500, seed=3)
    _, zn = band_limited(500, seed=3, noise=1e-2)
    calls = []
    path = ReconstructionPath(20, SBTR(decomposition="structured", rtol=1e-9))
    real = window_triangular_factor

    def spy(*args, **kwargs):
        calls.append("x" if "u" in kwargs else "y")
        return real(*args, **kwargs)

    import torchrr.reconstruct as reconstruct

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(reconstruct, "window_triangular_factor", spy)
        with pytest.warns(StructuredRouteWarning, match=r"Y'Y .*QR factor of each"):
            path.fit(u, zn)
    assert calls == ["y"]
    exact = ReconstructionPath(20, SBTR(rtol=1e-9)).fit(u, zn)
    assert path.max_components == exact.max_components
    grid = exact.default_grid()
    assert rel(path.reconstruct_path(zn, grid), exact.reconstruct_path(zn, grid)) <= 1e-10


class WindowsOnlyPath(RidgePath):
    """A user's path whose ``fit_gram`` predates ``factor=`` (the documented protocol)."""

    def fit_gram(self, gram, cross, n, *, windows=None):
        return super().fit_gram(gram, cross, n, windows=windows)


class WindowsOnlyRidge(Ridge):
    @classmethod
    def _path_class(cls):
        return WindowsOnlyPath


def test_a_fit_gram_without_factor_still_gets_the_windows():
    u, z = band_limited(600, seed=4)
    path = ReconstructionPath(20, WindowsOnlyRidge(decomposition="structured", rtol=0.0))
    with pytest.warns(StructuredRouteWarning, match="SVD of X instead"):
        path.fit(u, z)
    ref = ReconstructionPath(20, Ridge(rtol=0.0)).fit(u, z)
    grid = ref.default_grid()
    assert rel(path.reconstruct_path(z, grid), ref.reconstruct_path(z, grid)) <= 1e-6
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        noisy = band_limited(600, seed=4, noise=1e-3)
        ReconstructionPath(20, WindowsOnlyRidge(decomposition="structured")).fit(*noisy)
