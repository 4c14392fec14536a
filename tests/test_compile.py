"""torch.compile(fullgraph=True) of fitted reconstructors matches eager mode."""

from __future__ import annotations

import pytest
import torch

from torchrr import ResponseReconstructor
from torchrr.models import MLP
from torchrr.nn import Ridge


@pytest.fixture(scope="module")
def data():
    g = torch.Generator().manual_seed(0)
    u = torch.randn(2, 1, 300, dtype=torch.float64, generator=g)
    z = torch.cat([u, u.cumsum(-1) / 50], dim=1)
    return u, z


@pytest.mark.parametrize("kind", ["ridge", "mlp", "mlp, middle, edge fill"])
def test_compiled_reconstructor_matches_eager(data, kind):
    u, z = data
    if kind == "ridge":
        rec = ResponseReconstructor(16, Ridge(1e-3), stride=2).fit(u, z)
    else:
        mlp = MLP(16, 2, 1, hidden=(8,)).double()
        kw = {"merge": "middle", "fill": "edge"} if "edge" in kind else {}
        rec = ResponseReconstructor(16, mlp, stride=2, **kw).fit_scalers(u, z)
    torch._dynamo.reset()
    compiled = torch.compile(rec, fullgraph=True)
    torch.testing.assert_close(compiled(z), rec(z), rtol=1e-12, atol=1e-12)
    # The value checks that compilation skips still guard the eager path.
    bad = z.clone()
    bad[0, 0, 5] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        rec(bad)
