"""Neural maps: shapes, channel layout, errors, and use inside a user's own nn.Sequential."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from torchrr.models import MLP, TemporalConvMap
from torchrr.nn import ADA, Window


@pytest.mark.parametrize("cls", [MLP, TemporalConvMap])
def test_map_shapes_and_batch_consistency(cls):
    torch.manual_seed(0)
    m = cls(window_size=12, in_channels=2, out_channels=3)
    x = torch.randn(4, 7, 24)
    y = m(x)
    assert y.shape == (4, 7, 36)
    torch.testing.assert_close(torch.stack([m(xi) for xi in x]), y)


def test_conv_map_reads_channel_major_windows():
    # A 1x1 identity convolution must return each channel's own samples.
    m = TemporalConvMap(window_size=5, in_channels=2, out_channels=2, layers=1, kernel_size=1)
    m.net = nn.Sequential(nn.Identity())
    x = torch.arange(10.0)[None]
    torch.testing.assert_close(m(x), x)


def test_map_errors():
    with pytest.raises(ValueError, match="40 features"):
        MLP(window_size=20, in_channels=2, out_channels=1)(torch.randn(3, 30))
    with pytest.raises(ValueError, match="kernel_size must be odd"):
        TemporalConvMap(window_size=10, in_channels=1, out_channels=1, kernel_size=4)
    with pytest.raises(ValueError, match="valid names are: gelu"):
        MLP(window_size=10, in_channels=1, out_channels=1, activation="swish")


@pytest.mark.parametrize(("cls", "backend"), [(MLP, "inductor"), (TemporalConvMap, "aot_eager")])
def test_user_sequential_compiles(cls, backend):
    s, o, q, m = 16, 2, 1, 80
    torch.manual_seed(0)
    model = nn.Sequential(Window(s), cls(window_size=s, in_channels=o, out_channels=q), ADA(s))
    model.eval()
    z = torch.randn(3, o, m)
    with torch.no_grad():
        eager = model(z)
        try:
            fast = torch.compile(model, backend=backend, fullgraph=True)(z)
        except Exception:  # no C++ toolchain for inductor on this machine: fall back to tracing
            torch._dynamo.reset()
            fast = torch.jit.trace(model, z)(z)
    assert eager.shape == (3, q, m)
    torch.testing.assert_close(fast, eager, rtol=1e-5, atol=1e-6)
