"""Model files: round trips of fitted models, weights_only, and only trusted classes built."""

from __future__ import annotations

import pytest
import torch

from torchrr import ResampledReconstructor, ResponseReconstructor
from torchrr.models import MLP
from torchrr.nn import PCR, FIRTriangular, Ridge
from torchrr.persist import build, describe, load_model, save_model

F64 = torch.float64


@pytest.fixture(scope="module")
def data():
    g = torch.Generator().manual_seed(0)
    u = torch.randn(2, 1, 300, dtype=F64, generator=g)
    return u, torch.cat([u, u.cumsum(-1) / 50], dim=1)


@pytest.mark.parametrize(
    "make",
    [
        lambda: ResponseReconstructor(16, Ridge(1e-3, decomposition="gram"), stride=2),
        lambda: ResponseReconstructor(12, PCR(5), merge="average", stride=3),
        lambda: ResponseReconstructor(12, PCR(5), merge="middle", stride=3, fill="edge"),
        lambda: ResponseReconstructor(15, FIRTriangular(0.1)),
        lambda: ResampledReconstructor(
            ResponseReconstructor(8, Ridge(0.1)), fs_rig=50.0, fs_model=25.0
        ),
    ],
)
def test_fitted_models_round_trip(tmp_path, data, make):
    u, z = data
    model = make().fit(u, z)
    path = save_model(tmp_path / "m.pt", model, metadata={"fs": 50.0, "drives": ["u"]})
    torch.load(path, weights_only=True)  # a plain payload: no pickled objects
    back, meta = load_model(path)
    assert meta == {"fs": 50.0, "drives": ["u"]}
    assert (
        type(back) is type(model)
        and back.get_params(deep=True).keys() == model.get_params(deep=True).keys()
    )
    assert torch.equal(back(z), model(z))


def test_trained_neural_map_round_trips(tmp_path, data):
    u, z = data
    rec = ResponseReconstructor(16, MLP(16, 2, 1, hidden=(8,)).double()).fit_scalers(u, z)
    back, _ = load_model(save_model(tmp_path / "mlp.pt", rec))
    assert torch.equal(back(z), rec(z))


def test_only_trusted_classes_are_built(tmp_path):
    with pytest.raises(ValueError, match="outside torchrr; pass trust=\\('subprocess',\\)"):
        build({"class_path": "subprocess.Popen", "init_args": {"args": ["true"]}})
    with pytest.raises(ValueError, match="not a torch.nn.Module or Params class"):
        build({"class_path": "torchrr.persist.save_model", "init_args": {}})
    assert isinstance(build(describe(Ridge(0.5))), Ridge)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        save_model(tmp_path / "r.pt", Ridge(0.5))
        save_model(tmp_path / "r.pt", Ridge(0.5))
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a readable torchrr model file"):
        load_model(tmp_path / "junk.pt")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a torchrr model file"):
        load_model(tmp_path / "other.pt")
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "missing.pt")
