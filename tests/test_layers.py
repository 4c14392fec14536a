"""Tests of the torchrr.nn layers: Window, Merge, ADA and Standardize."""

from __future__ import annotations

import doctest
import importlib
import warnings

import pytest
import torch
from torch import nn

from torchrr.functional import MERGE_METHODS, merge, unfold
from torchrr.nn import ADA, Merge, Standardize, Window

TOL = {torch.float32: {"rtol": 1e-5, "atol": 1e-5}, torch.float64: {"rtol": 1e-12, "atol": 1e-12}}


def _stride(method: str, size: int) -> int:
    return size if method == "none" else 2


# --- Window / Merge / ADA ---------------------------------------------------------------------


def test_reprs():
    assert repr(Window(10, stride=2)) == "Window(size=10, stride=2)"
    assert repr(Merge("middle", 8, 2, channels=3)) == (
        "Merge(method='middle', size=8, stride=2, channels=3)"
    )
    assert repr(ADA(8, length=100)) == "ADA(size=8, stride=1, length=100)"
    assert repr(Merge("last", 8, 2, fill="edge")) == (
        "Merge(method='last', size=8, stride=2, fill='edge')"
    )


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_sequential_pipeline_infers_channels_and_length(dtype):
    size, o, q = 8, 3, 2
    model = nn.Sequential(Window(size), nn.Linear(o * size, q * size), ADA(size)).to(dtype)
    x = torch.randn(4, o, 50, dtype=dtype)
    u = model(x)
    assert u.shape == (4, q, 50) and u.dtype == dtype
    Y = model[1](unfold(x, size))
    ref = merge(Y, "ada", size=size, stride=1, channels=q, length=50)
    torch.testing.assert_close(u, ref, **TOL[dtype])


def test_merge_length_from_forward_init_and_inference():
    x = torch.randn(2, 3, 51, dtype=torch.float64)
    Y = Window(8, 2)(x)  # n = 22 windows cover 50 samples; the last one is dropped
    assert Merge("ada", 8, 2)(Y).shape == (2, 3, 50)
    assert Merge("ada", 8, 2, length=51)(Y).shape == (2, 3, 51)
    out = Merge("ada", 8, 2, channels=3, length=50)(Y, length=51)
    torch.testing.assert_close(out[..., :50], x[..., :50])
    assert bool((out[..., 50] == 0).all())


@pytest.mark.parametrize("method", MERGE_METHODS)
def test_merge_module_matches_functional_and_roundtrips(method):
    size = 6
    stride = _stride(method, size)
    x = torch.randn(2, 2, 40, dtype=torch.float64)
    Y = Window(size, stride)(x)
    if method == "centre":
        Y = Y.reshape(2, -1, 2, size)[..., size // 2]
    kw = {"size": size, "stride": stride, "channels": 2, "length": 40}
    out = Merge(method, size, stride, length=40)(Y)
    torch.testing.assert_close(out, merge(Y, method, **kw), rtol=0, atol=0)


@pytest.mark.parametrize("method", MERGE_METHODS)
def test_gradcheck_window_merge(method):
    size = 4
    stride = _stride(method, size)
    width = 2 if method == "centre" else 2 * size
    model = nn.Sequential(
        Window(size, stride), nn.Linear(2 * size, width), Merge(method, size, stride)
    )
    model = model.double()
    x = torch.randn(2, 2, 13, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(model, (x,))


def test_gradcheck_ada_module():
    Y = torch.randn(2, 7, 8, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(ADA(4, 2), (Y,))
    x = torch.randn(1, 2, 12, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(Window(5, 2), (x,))


def test_batch_consistency_of_pipeline():
    torch.manual_seed(0)
    model = nn.Sequential(Window(5, 2), nn.Linear(10, 5), Merge("sigmoid", 5, 2)).double()
    x = torch.randn(3, 2, 31, dtype=torch.float64)
    stacked = torch.cat([model(x[i : i + 1]) for i in range(3)])
    torch.testing.assert_close(model(x), stacked, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "method,fill", [("ada", 0.0), ("sigmoid", 0.0), ("centre", 0.0), ("centre", "edge")]
)
def test_jit_trace_and_compile(method, fill):
    torch.manual_seed(0)
    size = 7
    width = 2 if method == "centre" else 2 * size
    merge = Merge(method, size, fill=fill)
    model = nn.Sequential(Window(size), nn.Linear(3 * size, width), merge).double()
    x = torch.randn(2, 3, 40, dtype=torch.float64)
    with warnings.catch_warnings():
        # Shape checks turn sizes into constants: the trace is specialised to x's shape.
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        warnings.simplefilter("ignore", DeprecationWarning)
        traced = torch.jit.trace(model, (x,))
    torch.testing.assert_close(traced(x), model(x), rtol=0, atol=0)
    compiled = torch.compile(model, backend="aot_eager", fullgraph=True)
    torch.testing.assert_close(compiled(x), model(x), rtol=1e-12, atol=1e-12)


def test_layer_bad_input():
    with pytest.raises(ValueError, match="stride must be >= 1"):
        Window(4, 0)
    with pytest.raises(ValueError, match="size must be >= 1"):
        ADA(0)
    with pytest.raises(ValueError, match="valid names are"):
        Merge("hann", 4)
    with pytest.raises(ValueError, match="'none' needs non-overlapping windows"):
        Merge("none", 4, 2)
    with pytest.raises(ValueError, match="needs stride <= size"):
        Merge("last", 4, 6)
    with pytest.raises(ValueError, match="size=20 is longer than the signal"):
        Window(20)(torch.randn(1, 2, 10))
    with pytest.raises(ValueError, match="not a multiple of size=4"):
        ADA(4)(torch.randn(1, 5, 10))
    with pytest.raises(ValueError, match="channels \\* size = 12"):
        ADA(4, channels=3)(torch.randn(1, 5, 8))
    with pytest.raises(ValueError, match="must be 3-D"):
        ADA(4)(torch.randn(5, 8))
    x = torch.randn(1, 2, 10)
    x[0, 0, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN or Inf"):
        Window(3)(x)


# --- Standardize ------------------------------------------------------------------------------


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_standardize_fit_forward_inverse(dtype):
    X = torch.randn(200, 5, dtype=dtype) * torch.arange(1, 6, dtype=dtype) + 3.0
    scale = Standardize()
    assert scale.fit(X) is scale
    Z = scale(X)
    torch.testing.assert_close(Z.mean(0), torch.zeros(5, dtype=dtype), **TOL[dtype])
    torch.testing.assert_close(Z.std(0, correction=0), torch.ones(5, dtype=dtype), **TOL[dtype])
    torch.testing.assert_close(scale.inverse(Z), X, **TOL[dtype])
    assert scale.mean_.dtype == dtype and set(scale.state_dict()) == {"mean_", "std_"}


def test_standardize_flattens_leading_dims_and_guards_zero_std():
    X = torch.randn(4, 30, 6, dtype=torch.float64)
    X[..., 2] = 7.0
    a = Standardize().fit(X)
    b = Standardize().fit(X.reshape(-1, 6))
    torch.testing.assert_close(a.mean_, b.mean_)
    assert a.std_[2] == 1 and bool(torch.isfinite(a(X)).all())
    assert a(X).shape == X.shape


def test_standardize_state_dict_loads_into_fresh_instance():
    fitted = Standardize().fit(torch.randn(50, 4, dtype=torch.float64) * 2 + 1)
    fresh = Standardize()
    fresh.load_state_dict(fitted.state_dict())
    X = torch.randn(3, 4, dtype=torch.float64)
    torch.testing.assert_close(fresh(X), fitted(X), rtol=0, atol=0)
    # Also inside a larger model, and after .to().
    model = nn.Sequential(Standardize(), nn.Identity())
    model.load_state_dict(nn.Sequential(fitted, nn.Identity()).state_dict())
    assert model.to(torch.float32)[0].mean_.dtype == torch.float32
    with pytest.raises(RuntimeError, match="Missing key"):
        fitted.load_state_dict(Standardize().state_dict())


def test_standardize_errors():
    scale = Standardize()
    with pytest.raises(RuntimeError, match="call .fit"):
        scale(torch.randn(3, 4))
    with pytest.raises(RuntimeError, match="call .fit"):
        scale.inverse(torch.randn(3, 4))
    with pytest.raises(ValueError, match="X must be \\(N, p\\)"):
        scale.fit(torch.randn(10))
    scale.fit(torch.randn(10, 4, dtype=torch.float64))
    with pytest.raises(ValueError, match="4 features"):
        scale(torch.randn(3, 5, dtype=torch.float64))
    with pytest.raises(TypeError, match="dtype"):
        scale(torch.randn(3, 4, dtype=torch.float32))
    with pytest.raises(ValueError, match="NaN or Inf"):
        Standardize().fit(torch.tensor([[1.0, float("inf")]]))


def test_standardize_gradcheck():
    scale = Standardize().fit(torch.randn(20, 3, dtype=torch.float64))
    X = torch.randn(4, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(scale, (X,))
    assert torch.autograd.gradcheck(scale.inverse, (X,))


@pytest.mark.parametrize(
    "module",
    [
        "torchrr.functional.windows",
        "torchrr.functional.metrics",
        "torchrr.functional.scaling",
        "torchrr.functional.gram",
        "torchrr.functional.window_qr",
        "torchrr.nn.layers",
        "torchrr.nn.scaling",
        "torchrr.reconstruct",
    ],
)
def test_docstring_examples(module):
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, extraglobs={"torch": torch, "nn": nn}, verbose=False)
    assert result.attempted > 0 and result.failed == 0
