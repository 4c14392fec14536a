"""Tests of torchrr.functional windowing and merging against numpy references."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numpy.lib.stride_tricks import sliding_window_view

from torchrr.functional import (
    MERGE_METHODS,
    WindowSpec,
    block_columns,
    coverage,
    fill_edges,
    merge,
    merge_block_columns,
    n_windows,
    unfold,
    unfold_centre,
)

SETTINGS = settings(max_examples=40, deadline=None)
TOL = {torch.float32: {"rtol": 1e-5, "atol": 1e-6}, torch.float64: {"rtol": 1e-12, "atol": 1e-12}}


# --- numpy references, written from eqs. 5.6-5.15 with 0-based window i ----------------------


def np_unfold(x: np.ndarray, size: int, stride: int) -> np.ndarray:
    win = sliding_window_view(x, size, axis=-1)[:, :, ::stride]  # (B, C, n, size)
    return win.transpose(0, 2, 1, 3).reshape(x.shape[0], win.shape[2], -1)


def np_merge(Y: np.ndarray, method: str, size: int, stride: int, q: int, m: int) -> np.ndarray:
    """Loop reference; uncovered samples are NaN."""
    b, n, _ = Y.shape
    s, t, g = size, stride, size - stride
    U = np.full((b, q, m), np.nan)
    if method == "ada":
        total, count = np.zeros((b, q, m)), np.zeros(m)
        for i in range(n):
            for j in range(q):
                total[:, j, i * t : i * t + s] += Y[:, i, j * s : (j + 1) * s]
            count[i * t : i * t + s] += 1
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)
    if method == "centre":
        for i in range(n):
            U[:, :, i * t + s // 2] = Y[:, i, :]
        return U
    Y = Y.copy()
    if method in ("average", "sigmoid") and g > 0:  # eqs. 5.10-5.13
        k = np.arange(1, g + 1)
        w = np.full(g, 0.5) if method == "average" else 1.0 / (1.0 + np.exp(-6 + k * 12 / g))
        Ystar = Y.copy()
        for i in range(n - 1):
            for j in range(q):
                Ystar[:, i, j * s + t : (j + 1) * s] = (
                    w * Y[:, i, j * s + t : (j + 1) * s] + (1 - w) * Y[:, i + 1, j * s : j * s + g]
                )
        Y = Ystar
    for i in range(n):
        for j in range(q):
            if method in ("none", "first"):  # eq. 5.6
                U[:, j, i * t : (i + 1) * t] = Y[:, i, j * s : j * s + t]
            elif method == "last":  # eq. 5.7
                U[:, j, g + i * t : g + (i + 1) * t] = Y[:, i, (j + 1) * s - t : (j + 1) * s]
            else:  # eq. 5.9 with the centred offset
                a = g // 2
                U[:, j, i * t + a : i * t + a + t] = Y[:, i, j * s + a : j * s + a + t]
    return U


def np_antidiagonal_mean(Y: np.ndarray) -> np.ndarray:
    """Eq. 5.15 on one (n, s) matrix: u(k) = mean of Y[i, j] over i + j = k (0-based)."""
    n, s = Y.shape
    return np.array(
        [np.mean([Y[i, k - i] for i in range(n) if 0 <= k - i < s]) for k in range(n + s - 1)]
    )


# --- strategies ------------------------------------------------------------------------------


@st.composite
def configs(draw, methods=MERGE_METHODS):
    method = draw(st.sampled_from(methods))
    size = draw(st.integers(1, 8))
    if method == "none":
        stride = size
    elif method in ("ada", "centre"):
        stride = draw(st.integers(1, 10))
    else:
        stride = draw(st.integers(1, size))
    # A stride longer than the signal is refused unless the window is the whole signal.
    length = draw(st.integers(size, size + 25).filter(lambda n: stride <= n or n == size))
    batch = draw(st.integers(1, 2))
    channels = draw(st.integers(1, 3))
    seed = draw(st.integers(0, 2**16))
    return method, size, stride, length, batch, channels, seed


def _signal(batch, channels, length, seed, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(batch, channels, length, generator=g, dtype=dtype)


def _random_windows(cfg):
    """Random window predictions ``(batch, n, width)`` of a :func:`configs` draw."""
    method, size, stride, length, batch, channels, seed = cfg
    width = channels if method == "centre" else channels * size
    g = torch.Generator().manual_seed(seed)
    shape = (batch, n_windows(length, size, stride), width)
    return torch.randn(*shape, generator=g, dtype=torch.float64)


def _windows_of(x, method, size, stride):
    return unfold_centre(x, size, stride) if method == "centre" else unfold(x, size, stride)


# --- unfold ----------------------------------------------------------------------------------


@SETTINGS
@given(configs(methods=("ada",)))
def test_unfold_matches_numpy_and_torch_fold_layout(cfg):
    _, size, stride, length, batch, channels, seed = cfg
    x = _signal(batch, channels, length, seed)
    Y = unfold(x, size, stride)
    n = (length - size) // stride + 1
    assert Y.shape == (batch, n, channels * size) and n == n_windows(length, size, stride)
    np.testing.assert_array_equal(Y.numpy(), np_unfold(x.numpy(), size, stride))
    ref = F.unfold(x[..., None], kernel_size=(size, 1), stride=(stride, 1)).transpose(1, 2)
    torch.testing.assert_close(Y, ref, rtol=0, atol=0)


def test_unfold_non_overlapping_is_eq_1_9():
    x = torch.arange(12.0).reshape(1, 1, 12)  # figure 1.4: 12 samples in windows of 3
    Y = unfold(x, 3, 3)
    assert Y[0].tolist() == [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11]]


def test_unfold_is_channel_major():
    x = torch.stack([torch.arange(5.0), 10 + torch.arange(5.0)])[None]  # (1, 2, 5)
    assert unfold(x, 2, 3)[0].tolist() == [[0, 1, 10, 11], [3, 4, 13, 14]]


def test_unfold_centre_pairs_windows_with_their_centre_sample():
    x = _signal(2, 3, 30, 0)
    Y = unfold(x, 5, 2)
    c = unfold_centre(x, 5, 2)
    torch.testing.assert_close(c, Y.reshape(2, -1, 3, 5)[..., 5 // 2], rtol=0, atol=0)


# --- merge -----------------------------------------------------------------------------------


@SETTINGS
@given(configs())
def test_merge_of_unfold_returns_signal_on_covered_samples(cfg):
    method, size, stride, length, batch, channels, seed = cfg
    x = _signal(batch, channels, length, seed)
    Y = _windows_of(x, method, size, stride)
    kw = {"size": size, "stride": stride, "channels": channels, "length": length}
    u = merge(Y, method, **kw, fill=-7.0)
    mask = coverage(method, size=size, stride=stride, length=length)
    assert u.shape == x.shape and mask.shape == (length,) and mask.dtype == torch.bool
    torch.testing.assert_close(u[..., mask], x[..., mask], **TOL[torch.float64])
    assert bool((u[..., ~mask] == -7.0).all())


def _windowed(method, size, stride, length):
    """Samples that some window holds (not only those its merge rule keeps)."""
    if method in ("ada", "centre"):
        return coverage(method, size=size, stride=stride, length=length)
    return torch.arange(length) < (n_windows(length, size, stride) - 1) * stride + size


@SETTINGS
@given(configs())
def test_edge_fill_of_unfold_returns_signal_and_holds_past_the_windows(cfg):
    method, size, stride, length, batch, channels, seed = cfg
    x = _signal(batch, channels, length, seed)
    Y = _windows_of(x, method, size, stride)
    kw = {"size": size, "stride": stride, "channels": channels, "length": length}
    u = merge(Y, method, **kw, fill="edge")
    windowed = _windowed(method, size, stride, length)
    # Every windowed sample comes back; the others repeat the last windowed one before them
    # (before the first: the first).
    idx = np.flatnonzero(windowed.numpy())
    held = idx[np.clip(np.searchsorted(idx, np.arange(length), side="right") - 1, 0, None)]
    torch.testing.assert_close(u, x[..., held], **TOL[torch.float64])


@SETTINGS
@given(configs())
@example(("middle", 5, 1, 6, 1, 1, 0))  # two windows: sample 1 is window 0's, not the last's
def test_edge_fill_takes_the_ends_from_the_outermost_windows(cfg):
    method, size, stride, length, batch, channels, _ = cfg
    Y = _random_windows(cfg)
    n = Y.shape[1]
    kw = {"size": size, "stride": stride, "channels": channels, "length": length}
    ref = np_merge(Y.numpy(), method, size, stride, channels, length)  # NaN where not merged
    if method not in ("ada", "centre"):
        first = Y[:, 0].reshape(batch, channels, size).numpy()
        last = Y[:, -1].reshape(batch, channels, size).numpy()
        start = (n - 1) * stride
        merged = np.flatnonzero(~np.isnan(ref[0, 0]))
        for k in range(merged[0]):  # before the first block: window 0's own prediction
            ref[..., k] = first[..., k]
        for k in range(merged[-1] + 1, start + size):  # after the last: the last window's
            ref[..., k] = last[..., k - start]
    for k in range(1, length):  # then hold the last value
        if np.isnan(ref[0, 0, k]):
            ref[..., k] = ref[..., k - 1]
    first_merged = int(np.flatnonzero(~np.isnan(ref[0, 0]))[0])
    ref[..., :first_merged] = ref[..., first_merged : first_merged + 1]
    u = merge(Y, method, **kw, fill="edge")
    np.testing.assert_allclose(u.numpy(), ref, rtol=1e-12, atol=1e-12)
    target = "centre" if method == "centre" else "window"
    spec = WindowSpec(size, stride, "ada" if target == "centre" else method, "edge", target)
    assert torch.equal(merge(Y, spec, channels=channels, length=length), u)


@SETTINGS
@given(configs())
def test_merge_matches_loop_reference_on_random_windows(cfg):
    method, size, stride, length, batch, channels, _ = cfg
    Y = _random_windows(cfg)
    u = merge(Y, method, size=size, stride=stride, channels=channels, length=length, fill=0.0)
    ref = np_merge(Y.numpy(), method, size, stride, channels, length)
    valid = ~np.isnan(ref[0, 0])
    np.testing.assert_array_equal(coverage(method, size=size, stride=stride, length=length), valid)
    np.testing.assert_allclose(u.numpy()[..., valid], ref[..., valid], rtol=1e-12, atol=1e-12)
    assert bool((u[..., torch.from_numpy(~valid)] == 0).all())


@SETTINGS
@given(st.integers(1, 9), st.integers(1, 9), st.integers(0, 2**16))
def test_ada_equals_explicit_antidiagonal_mean(n, size, seed):
    g = torch.Generator().manual_seed(seed)
    Y = torch.randn(1, n, size, generator=g, dtype=torch.float64)
    u = merge(Y, "ada", size=size, stride=1, channels=1, length=n + size - 1)
    np.testing.assert_allclose(u[0, 0].numpy(), np_antidiagonal_mean(Y[0].numpy()), rtol=1e-12)


@SETTINGS
@given(st.integers(2, 40), st.integers(1, 10), st.integers(0, 2**16))
def test_ada_of_exact_hankel_matrix_returns_signal(length, size, seed):
    size = min(size, length)
    x = np.random.default_rng(seed).standard_normal(length)
    hankel = torch.from_numpy(sliding_window_view(x, size).copy())[None]  # trajectory matrix
    u = merge(hankel, "ada", size=size, stride=1, channels=1, length=length)
    np.testing.assert_allclose(u[0, 0].numpy(), x, rtol=1e-12, atol=1e-12)


def test_sigmoid_weights_follow_eq_5_13():
    # Two windows of size 4 at stride 2 (overlap 2): the blended samples 2, 3 of window 0.
    Y = torch.tensor([[[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 5.0, 5.0]]], dtype=torch.float64)
    u = merge(Y, "sigmoid", size=4, stride=2, channels=1, length=6)
    w = 1 / (1 + np.exp(-6 + np.arange(1, 3) * 12 / 2))
    # middle offset (4 - 2) // 2 = 1: window 0 gives samples 1, 2; window 1 gives 3, 4.
    np.testing.assert_allclose(u[0, 0, 1:3].numpy(), [0.0, w[0] * 1.0 + (1 - w[0]) * 0.0])
    np.testing.assert_allclose(u[0, 0, 3:5].numpy(), [0.0, 5.0])


def test_none_average_sigmoid_middle_agree_without_overlap():
    x = _signal(2, 2, 21, 3)
    Y = unfold(x, 5, 5)
    kw = {"size": 5, "stride": 5, "channels": 2, "length": 21}
    ref = merge(Y, "none", **kw)
    for method in ("first", "middle", "last", "average", "sigmoid", "ada"):
        torch.testing.assert_close(merge(Y, method, **kw), ref, rtol=0, atol=0)


@pytest.mark.parametrize("method", MERGE_METHODS)
def test_merge_batch_consistency(method):
    size, stride, length = 6, (6 if method == "none" else 2), 31
    x = _signal(3, 2, length, 11)
    Y = _windows_of(x, method, size, stride) * 1.5 + 0.1
    kw = {"size": size, "stride": stride, "channels": 2, "length": length}
    batched = merge(Y, method, **kw)
    stacked = torch.cat([merge(Y[i : i + 1], method, **kw) for i in range(3)])
    torch.testing.assert_close(batched, stacked, rtol=0, atol=0)
    torch.testing.assert_close(
        unfold(x, size, stride), torch.cat([unfold(x[i : i + 1], size, stride) for i in range(3)])
    )


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("method", MERGE_METHODS)
def test_merge_dtypes_against_reference(method, dtype):
    size, stride, length = 6, (6 if method == "none" else 2), 29
    n = n_windows(length, size, stride)
    width = 2 if method == "centre" else 2 * size
    Y64 = torch.randn(2, n, width, generator=torch.Generator().manual_seed(5), dtype=torch.float64)
    u = merge(Y64.to(dtype), method, size=size, stride=stride, channels=2, length=length)
    assert u.dtype == dtype
    ref = merge(Y64, method, size=size, stride=stride, channels=2, length=length)
    torch.testing.assert_close(u, ref.to(dtype), **TOL[dtype])


@pytest.mark.parametrize("fill", [0.0, "edge"])
@pytest.mark.parametrize("method", MERGE_METHODS)
def test_merge_gradcheck(method, fill):
    size, stride, length = 4, (4 if method == "none" else 2), 11
    n = n_windows(length, size, stride)
    width = 2 if method == "centre" else 2 * size
    Y = torch.randn(2, n, width, dtype=torch.float64, requires_grad=True)
    kw = {"size": size, "stride": stride, "channels": 2, "length": length, "fill": fill}
    fn = lambda Y: merge(Y, method, **kw)  # noqa: E731
    assert torch.autograd.gradcheck(fn, (Y,))


def test_unfold_gradcheck():
    x = torch.randn(2, 2, 12, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda x: unfold(x, 4, 3), (x,))


# --- bad input -------------------------------------------------------------------------------


def test_unfold_bad_input():
    x = torch.randn(1, 2, 10)
    with pytest.raises(ValueError, match="size=11 is longer than the signal"):
        unfold(x, 11)
    with pytest.raises(ValueError, match="stride must be >= 1"):
        unfold(x, 3, 0)
    with pytest.raises(ValueError, match="size must be >= 1"):
        unfold(x, 0)
    with pytest.raises(ValueError, match="must be 3-D"):
        unfold(x[0], 3)
    with pytest.raises(TypeError, match="size must be an integer"):
        unfold(x, 2.5)
    for bad in (float("nan"), float("inf")):
        y = x.clone()
        y[0, 1, 4] = bad
        with pytest.raises(ValueError, match="NaN or Inf"):
            unfold(y, 3)


def test_merge_bad_input():
    Y = unfold(torch.randn(1, 2, 20), 4, 2)  # n = 9, width 8
    kw = {"size": 4, "stride": 2, "channels": 2, "length": 20}
    with pytest.raises(ValueError, match="valid names are: none, first, middle"):
        merge(Y, "hann", **kw)
    with pytest.raises(ValueError, match="'none' needs non-overlapping windows"):
        merge(Y, "none", **kw)
    with pytest.raises(ValueError, match="needs stride <= size, got stride=5 > size=4"):
        merge(Y, "middle", size=4, stride=5, channels=2, length=20)
    with pytest.raises(ValueError, match="stride must be >= 1"):
        merge(Y, "ada", size=4, stride=0, channels=2, length=20)
    with pytest.raises(ValueError, match="Y has 8 columns but channels \\* size = 12"):
        merge(Y, "ada", size=4, stride=2, channels=3, length=20)
    with pytest.raises(ValueError, match="Y has 8 columns but channels = 2"):
        merge(Y, "centre", **kw)
    with pytest.raises(ValueError, match="Y has n=9 windows, but length=30"):
        merge(Y, "ada", size=4, stride=2, channels=2, length=30)
    with pytest.raises(ValueError, match="size=4 is longer than the signal"):
        merge(Y, "ada", size=4, stride=2, channels=2, length=3)
    Y[0, 3, 1] = float("nan")
    with pytest.raises(ValueError, match="NaN or Inf"):
        merge(Y, "ada", **kw)
    Y[0, 3, 1] = float("inf")
    with pytest.raises(ValueError, match="NaN or Inf"):
        merge(Y, "ada", **kw)
    with pytest.raises(ValueError, match="valid names are"):
        coverage("hann", size=4, stride=2, length=20)
    with pytest.raises(ValueError, match="fill must be a real number or 'edge', got 'nearest'"):
        merge(Y, "ada", **kw, fill="nearest")
    with pytest.raises(TypeError, match="fill must be a real number or 'edge', got NoneType"):
        merge(Y, "ada", **kw, fill=None)
    with pytest.raises(ValueError, match="fill must be finite"):
        WindowSpec(4, 2, "middle", fill=float("nan"))
    u = torch.zeros(1, 2, 20)
    with pytest.raises(ValueError, match="needs the first and last windows' predictions"):
        fill_edges(u, "middle", size=4, stride=2)
    with pytest.raises(ValueError, match=r"ends of shape \(1, 2, 8\), got \(1, 2, 4\)"):
        fill_edges(u, "middle", size=4, stride=2, ends=torch.zeros(1, 2, 4))
    held = fill_edges(u, "first", size=4, stride=4)  # first at stride = size needs no ends
    assert torch.equal(held, u)


@SETTINGS
@given(configs(methods=("none", "first", "middle", "last", "average", "sigmoid")))
def test_block_merge_from_kept_columns_equals_merge(cfg):
    method, size, stride, length, batch, channels, seed = cfg
    n = n_windows(length, size, stride)
    g = torch.Generator().manual_seed(seed)
    Y = torch.randn(batch, n, channels * size, generator=g, dtype=torch.float64)
    lo, hi = block_columns(method, size, stride)
    assert 0 <= lo < hi <= size and hi - lo <= 2 * stride
    kept = Y.reshape(batch, n, channels, size)[..., lo:hi].reshape(batch, n, -1)
    kw = {"size": size, "stride": stride, "channels": channels, "length": length, "fill": -3.0}
    # Columns outside [lo, hi) must not matter: overwrite them.
    poisoned = Y.reshape(batch, n, channels, size).clone()
    poisoned[..., :lo] = float("nan")
    poisoned[..., hi:] = float("nan")
    full = merge(Y, method, **kw)
    assert torch.equal(merge_block_columns(kept, method, **kw), full)
    assert torch.equal(
        merge_block_columns(poisoned[..., lo:hi].reshape(batch, n, -1), method, **kw), full
    )
    # fill="edge" reads the outermost windows whole, and only them.
    kw["fill"] = "edge"
    ends = Y[:, [0, -1]]
    edge = merge_block_columns(kept, method, **kw, ends=ends)
    assert torch.equal(edge, merge(Y, method, **kw))


def test_block_columns_and_merge_block_columns_checks():
    assert block_columns("middle", 6000, 1) == (2999, 3000)
    assert block_columns("average", 9, 1) == (3, 5)
    assert block_columns("first", 9, 3) == (0, 3)
    with pytest.raises(ValueError, match="block merges"):
        block_columns("ada", 9, 1)
    Y = torch.randn(1, n_windows(20, 6, 2), 3, dtype=torch.float64)
    with pytest.raises(ValueError, match="reads 2 per channel"):
        merge_block_columns(Y, "first", size=6, stride=2, channels=1, length=20)
    with pytest.raises(ValueError, match="n=8 windows"):
        merge_block_columns(Y[..., :2], "first", size=6, stride=2, channels=1, length=30)
