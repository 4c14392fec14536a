"""Decompositions, paths and merges on an accelerator: its tensors in, its tensors out, the
CPU's numbers.

The devices come from ``TORCHRR_TEST_DEVICES`` (comma-separated, default ``cuda``); each one
that torch does not offer here is skipped, so without a GPU these tests skip. Every check
computes the reference on the CPU in float64 from the same inputs.
"""

from __future__ import annotations

import os

import pytest
import torch
from conftest import smooth_noise
from test_structured import band_limited

from torchrr import ReconstructionPath, ResponseReconstructor
from torchrr.functional import WindowSpec, merge, unfold, window_moments, window_triangular_factor
from torchrr.nn import ADA, PCR, PLSSVD, SBTR, FIRRidge, Merge, Ridge, Window
from torchrr.nn.regressors.base import StructuredRouteWarning
from torchrr.reconstruct import reconstruct_shared


def _available(name: str) -> bool:
    kind = torch.device(name).type
    if kind == "cpu":
        return True
    module = getattr(torch, kind, None)
    return bool(module is not None and getattr(module, "is_available", lambda: False)())


DEVICES = [
    pytest.param(d, marks=pytest.mark.skipif(not _available(d), reason=f"no {d} device here"))
    for d in os.environ.get("TORCHRR_TEST_DEVICES", "cuda").split(",")
    if d.strip()
]
MERGES = ("none", "first", "middle", "last", "average", "sigmoid", "ada")


def _close(got: torch.Tensor, want: torch.Tensor, device: str, rtol: float = 1e-9) -> None:
    assert got.device.type == torch.device(device).type
    assert got.dtype == want.dtype
    scale = want.abs().max().clamp_min(1e-300)
    assert float((got.cpu() - want).abs().max() / scale) <= rtol


@pytest.fixture
def records(mimo_rig):
    u = smooth_noise(1, 2, 500, seed=5, cutoff=30)
    zv = mimo_rig(smooth_noise(2, 2, 160, seed=6, cutoff=20))
    zl = mimo_rig(smooth_noise(1, 2, 400, seed=7, cutoff=20))  # >= 12 windows: the FIR route
    return u, mimo_rig(u), zv, zl


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("method", MERGES)
def test_merges_and_layers(device, method):
    x = smooth_noise(2, 3, 60, seed=1)
    stride = 6 if method == "none" else 2
    windows = unfold(x, 6, stride)
    want = merge(windows, WindowSpec(6, stride, method), channels=3, length=60)
    got = merge(windows.to(device), WindowSpec(6, stride, method), channels=3, length=60)
    _close(got, want, device, 1e-12)
    layer = ADA(6, stride) if method == "ada" else Merge(method, 6, stride)
    _close(layer(Window(6, stride)(x.to(device))), layer(windows), device, 1e-12)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("stride", [1, 3])
def test_window_moments(device, records, stride):
    u, z = records[:2]
    want = window_moments(list(z), list(u), 12, stride)
    got = window_moments([r.to(device) for r in z], [r.to(device) for r in u], 12, stride)
    for name in ("x_mean", "x_std", "gram", "y_mean", "y_std", "cross"):
        _close(getattr(got, name), getattr(want, name), device, 1e-10)
    assert got.n == want.n


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("regressor", [PCR(4), Ridge(0.3), PLSSVD(4), SBTR(4), FIRRidge(0.3)])
def test_reconstructors(device, records, regressor):
    u, z, zv, _ = records
    merge_method = "centre" if isinstance(regressor, FIRRidge) else "ada"
    kw = {} if merge_method == "centre" else dict(stride=2, merge=merge_method)
    want = ResponseReconstructor(12, regressor, **kw).fit(u, z)(zv)
    got = ResponseReconstructor(12, regressor, **kw).fit(u.to(device), z.to(device))
    _close(got(zv.to(device)), want, device, 1e-8)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("decomposition", ["svd", "gram", "structured"])
@pytest.mark.parametrize("long", [False, True])
def test_paths_and_shared_reconstruction(device, records, decomposition, long):
    u, z, zv, zl = records
    zt = zl if long else zv
    grids = [[1, 4, 9], [1e-3, 0.5, 30.0]]

    def paths(u, z):
        ridge = ReconstructionPath(12, Ridge(decomposition=decomposition)).fit(u, z)
        return ReconstructionPath(12, PCR(decomposition=decomposition)).fit_like(ridge), ridge

    want = [p.reconstruct_path(zt, g) for p, g in zip(paths(u, z), grids)]
    on_device = paths(u.to(device), z.to(device))
    for p, g, w in zip(on_device, grids, want):
        _close(p.reconstruct_path(zt.to(device), g), w, device, 1e-7)
    for got, w in zip(reconstruct_shared(on_device, zt.to(device), grids), want):
        _close(got, w, device, 1e-7)
    sbtr = ReconstructionPath(12, SBTR(decomposition=decomposition))
    want = sbtr.fit(u, z).reconstruct_path(zt, grids[0])
    got = sbtr.fit(u.to(device), z.to(device)).reconstruct_path(zt.to(device), grids[0])
    _close(got, want, device, 1e-7)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("regressor", ["ridge", "sbtr", "fir_ridge"])
def test_structured_fallback_by_the_streamed_factor(device, regressor):
    # Noise-free band-limited windows with rtol = 0: the Gram cannot resolve them, and the
    # structured route takes the SVD of the triangular factor streamed on the device.
    u, z = band_limited(600, seed=1)
    _, zv = band_limited(300, seed=2)
    spec = {"class_path": regressor, "init_args": {"decomposition": "structured", "rtol": 0.0}}
    with pytest.warns(StructuredRouteWarning, match="QR factor"):
        want = ReconstructionPath(20, spec, stride=2).fit(u, z)
    grid = want.default_grid()[-8:]
    factor = window_triangular_factor(
        [z[0].to(device)], 20, 2, want.x_scaler.mean_.to(device), want.x_scaler.std_.to(device)
    )
    assert factor.r.device.type == torch.device(device).type
    with pytest.warns(StructuredRouteWarning, match="QR factor"):
        got = ReconstructionPath(20, spec, stride=2).fit(u.to(device), z.to(device))
    _close(got.reconstruct_path(zv.to(device), grid), want.reconstruct_path(zv, grid), device, 1e-7)
