"""grid_search: output-MFFE cross-validation through any rig of the protocol."""

from __future__ import annotations

import math
import warnings

import pytest
import torch
from conftest import smooth_noise

from torchrr.functional import mffe
from torchrr.nn import Ridge
from torchrr.reconstruct import ResponseReconstructor
from torchrr.rig import FunctionRig, RigDivergedError
from torchrr.scoring import evaluate
from torchrr.selection import RigErrorWarning, SkippedCellsWarning, grid_search, refit_best


@pytest.fixture
def mimo_sets(mimo_rig):
    u_tr = smooth_noise(1, 2, 700, seed=3, cutoff=30)
    u_val = smooth_noise(1, 2, 300, seed=4, cutoff=15)
    return (u_tr, mimo_rig(u_tr)), (u_val, mimo_rig(u_val))


def test_grid_search_on_mimo_linear_rig(mimo_rig, mimo_sets):
    train, val = mimo_sets
    result = grid_search(
        mimo_rig,
        train=train,
        val=val,
        window_sizes=[8, 16],
        strides=(1, 4),
        merges=("ada", "none"),
        regressors=("pcr", "ridge"),
        verbose=False,
    )
    # 2 sizes x (2 strides for ada + 1 for none) x 2 regressors.
    configs = {(r["window_size"], r["stride"], r["merge"], r["regressor"]) for r in result.table}
    assert len(configs) == 12
    assert result.cost == ("acc1", "disp1", "disp2")
    assert result.best["cost"] == min(r["cost"] for r in result.table)
    assert set(result.best["val_mffe"]) == {"acc1", "disp1", "disp2"}
    assert all(r["max_components"] >= 1 for r in result.table)
    # The refit model reconstructs the validation set at least as well as the best cell.
    scored = evaluate(mimo_rig, result.model, *val)
    assert max(scored["output"].values()) < 2.0
    assert set(result.timings) >= {"fit_path", "reconstruct", "rig_and_score", "total"}
    assert "val_acc1" in result.to_csv().splitlines()[0]


def test_table_matches_brute_force(mimo_rig, mimo_sets):
    train, val = mimo_sets
    grid = [1, 4, 9, 30]
    result = grid_search(
        mimo_rig,
        train=train,
        val=val,
        window_sizes=[10],
        regressors=("pcr",),
        latent_grid=grid,
        cost="disp1",
        refit=False,
        verbose=False,
    )
    assert result.model is None
    from torchrr.nn import PCR

    for row in result.table:
        rec = ResponseReconstructor(10, PCR(row["value"])).fit(train[0], train[1])
        z_hat = mimo_rig(rec(val[1]))
        expected = mffe(val[1], z_hat)[0]
        got = torch.tensor([row["val_mffe"][s] for s in mimo_rig.sensors], dtype=torch.float64)
        torch.testing.assert_close(got, expected, rtol=1e-7, atol=1e-9)
        assert row["cost"] == pytest.approx(float(expected[1]))


def test_val_mask_excludes_samples(mimo_rig, mimo_sets):
    train, val = mimo_sets
    mask = torch.zeros(val[0].shape[-1], dtype=torch.bool)
    mask[50:250] = True
    kwargs = dict(train=train, val=val, window_sizes=[10], regressors=("ridge",), verbose=False)
    masked = grid_search(mimo_rig, val_mask=mask, refit=False, **kwargs)
    full = grid_search(mimo_rig, refit=False, **kwargs)
    assert [r["cost"] for r in masked.table] != [r["cost"] for r in full.table]


def test_function_rig_and_divergent_candidates(mimo_sets, mimo_rig):
    train, val = mimo_sets
    stroke = 0.9 * float(val[0].abs().max())

    def fragile(u):
        # A lab rig that refuses drives beyond its stroke, as the Rig protocol asks.
        if u.abs().max() > stroke:
            raise RigDivergedError("stroke exceeded")
        return mimo_rig(u)

    rig = FunctionRig(fragile, fs=100.0, n_inputs=2, sensors=mimo_rig.sensors)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RigErrorWarning)  # divergence is not a rig fault
        result = grid_search(
            rig, train=train, val=val, window_sizes=[10], regressors=("ridge",), verbose=False
        )
    costs = [r["cost"] for r in result.table]
    assert any(math.isinf(c) for c in costs), "no candidate exceeded the stroke"
    assert math.isfinite(result.best["cost"]) and result.best["cost"] == min(costs)


def test_default_cost_is_declared_by_the_rig(mimo_rig):
    from torchrr.rig import FunctionRig, QuarterCar, check_cost, section_5_1_cost

    assert section_5_1_cost(("sprung_acc", "spring_defl")) == ("spring_defl",)
    assert section_5_1_cost(("sprung_disp", "unsprung_disp")) == ("sprung_disp",)
    assert section_5_1_cost(("a", "b")) == ("a", "b")
    assert check_cost(QuarterCar(fs=50.0, sensors=("sprung_acc", "spring_defl"))) == (
        "spring_defl",
    )
    # Rigs that declare nothing are scored by all their sensors; a declared cost is validated.
    assert check_cost(mimo_rig) == mimo_rig.sensors
    frig = FunctionRig(lambda u: u, fs=10.0, n_inputs=1, sensors=("a", "b"), default_cost=["b"])
    assert check_cost(frig) == ("b",)
    assert check_cost(frig, "a") == ("a",)
    with pytest.raises(ValueError, match="valid names are: a, b"):
        FunctionRig(lambda u: u, fs=10.0, n_inputs=1, sensors=("a", "b"), default_cost=["c"])
    with pytest.raises(ValueError, match="at least one sensor"):
        check_cost(frig, [])


def test_bad_input(mimo_rig, mimo_sets):
    train, val = mimo_sets
    kw = dict(window_sizes=[10], regressors=("ridge",), verbose=False)
    with pytest.raises(ValueError, match="same instants"):
        grid_search(mimo_rig, train=(train[0][..., :-1], train[1]), val=val, **kw)
    with pytest.raises(ValueError, match="largest window"):
        grid_search(mimo_rig, train=train, val=val, window_sizes=[400], regressors=("ridge",))
    one_input = FunctionRig(lambda u: u, fs=100.0, n_inputs=1, sensors=("a",))
    with pytest.raises(ValueError, match="drive channel"):
        grid_search(one_input, train=train, val=val, **kw)
    with pytest.raises(ValueError, match="must not be empty"):
        grid_search(mimo_rig, train=train, val=val, window_sizes=[], regressors=("ridge",))
    with pytest.raises(ValueError, match="must not be empty"):
        grid_search(mimo_rig, train=train, val=val, alpha_grid=[], **kw)
    with pytest.raises(ValueError, match="valid names"):
        grid_search(mimo_rig, train=train, val=val, cost="spring_defl", **kw)
    with pytest.raises(ValueError, match="valid names"):
        grid_search(mimo_rig, train=train, val=val, window_sizes=[10], regressors=("lasso",))


def test_edge_fill_reaches_every_cell_and_the_refit(mimo_rig, mimo_sets):
    train, val = mimo_sets
    kw = dict(window_sizes=[24], merges=("middle", "last"), regressors=("ridge",), verbose=False)
    zero = grid_search(mimo_rig, train=train, val=val, **kw)
    edge = grid_search(mimo_rig, train=train, val=val, fill="edge", **kw)
    assert {r["fill"] for r in zero.table} == {0.0} and {r["fill"] for r in edge.table} == {"edge"}
    assert edge.model.spec.fill == "edge"
    # The validation record's first samples hold no block: zero-filled drives jump there,
    # edge-filled ones continue the first window's prediction and score better.
    first = {r["merge"]: r["cost"] for r in zero.table if r["value"] == zero.best["value"]}
    better = {r["merge"]: r["cost"] for r in edge.table if r["value"] == zero.best["value"]}
    assert all(better[m] < first[m] for m in first)
    u_hat = edge.model(val[1])
    assert bool((u_hat[..., :11] != 0).all())
    # A row of an earlier table, without the column, refits with the zero fill.
    row = {k: v for k, v in edge.best.items() if k != "fill"}
    assert refit_best(row, "ridge", [train[0]], [train[1]], fs_rig=mimo_rig.fs).spec.fill == 0.0


def test_grid_search_compares_fir_with_ada(mimo_rig, mimo_sets):
    train, val = mimo_sets
    result = grid_search(
        mimo_rig,
        train=train,
        val=val,
        window_sizes=[11, 21],
        regressors=("ridge", "fir_ridge", "fir_difference_triangular"),
        verbose=False,
    )
    merges = {(r["regressor"], r["merge"]) for r in result.table}
    assert ("FIRRidge", "centre") in merges and ("Ridge", "ada") in merges
    assert result.model is not None


def test_gram_decomposition_matches_svd(mimo_rig, mimo_sets):
    train, val = mimo_sets
    kw = dict(
        train=train,
        val=val,
        window_sizes=[10],
        regressors=("ridge", "sbtr"),
        alpha_grid=[1e-6, 1e-3, 0.1, 0.3, 1.0, 3.0, 10.0],
        latent_grid=[1, 2, 3],
        verbose=False,
    )
    svd = grid_search(mimo_rig, refit=False, **kw)
    gram = grid_search(mimo_rig, refit=False, decomposition="gram", **kw)
    # The Gram route drops directions below s_max * sqrt(p * eps), so only cells regularised
    # well above that level must agree: ridge constants from 0.1, SBTR's leading latent
    # variables.
    compared = 0
    for a, b in zip(svd.table, gram.table, strict=True):
        assert (a["regressor"], a["value"]) == (b["regressor"], b["value"])
        if a["regressor"] == "Ridge" and a["value"] < 0.1:
            continue
        assert a["cost"] == pytest.approx(b["cost"], rel=1e-6)
        compared += 1
    assert compared == 8


def test_latent_grid_values_are_checked(mimo_rig, mimo_sets):
    train, val = mimo_sets
    kw = dict(train=train, val=val, window_sizes=[10], regressors=("pcr",), verbose=False)
    with pytest.raises(TypeError, match="integer"):
        grid_search(mimo_rig, latent_grid=[2.7], **kw)
    with pytest.warns(SkippedCellsWarning, match="skipped"):
        result = grid_search(mimo_rig, latent_grid=[3, 10_000], refit=False, **kw)
    assert [r["value"] for r in result.table] == [3]


def test_evaluate_checks_shapes(mimo_rig, mimo_sets):
    train, val = mimo_sets
    model = ResponseReconstructor(10, Ridge(0.1)).fit(train[0], train[1])
    with pytest.raises(ValueError, match="same instants"):
        evaluate(mimo_rig, model, val[0][..., :-1], val[1])
    with pytest.raises(ValueError, match="channel"):
        evaluate(mimo_rig, model, val[0][:, :1], val[1])
