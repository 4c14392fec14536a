"""The worked example of docs/extending.md: a user's regressor goes, unchanged, through the
pipeline, the contract checks, the search, Lightning and the experiments runner.

The ``python`` blocks of the page are executed in order (one namespace), so the page and the
tests cannot drift apart; the tests then check the page's results against independent
references (the library's Ridge and PCR, a brute-force search loop, a direct fit).
"""

from __future__ import annotations

import json
import math
import re
import sys
import warnings
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
import yaml
from test_contracts import (
    PIPELINE_CHECKS,
    REGRESSOR_CHECKS,
    check_failed_set_params_keeps_fit,
    check_pipeline,
    check_regressor,
    regressor_data,
    signal_data,
)
from torch import Tensor, nn

import torchrr
from torchrr import ResponseReconstructor, evaluate, grid_search
from torchrr.nn.regressors import PCR, REGRESSORS, Ridge
from torchrr.params import Params
from torchrr.rig import check_cost

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"


def doc_blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", DOC.read_text(), re.S)


@pytest.fixture(scope="module")
def doc():
    """The namespace left by the page's Python blocks, executed in order.

    The page registers its regressor in ``REGRESSORS``; the registry is restored when this
    module's tests are done.
    """
    saved = dict(REGRESSORS)
    ns: dict = {"__name__": "extending_doc"}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Lightning's notes on a map without optimizer
            for i, block in enumerate(doc_blocks("python"), 1):
                exec(compile(block, f"{DOC.name}, python block {i}", "exec"), ns)
        yield SimpleNamespace(**ns)
    finally:
        REGRESSORS.clear()
        REGRESSORS.update(saved)


def test_the_page_runs_and_follows_the_protocol(doc):
    assert len(doc_blocks("python")) == 5 and len(doc_blocks("yaml")) == 1
    bases = doc.TSVDRidge.__mro__
    assert bases[1:] == (Params, nn.Module, object)  # no torchrr base class
    assert REGRESSORS["tsvd_ridge"] is doc.TSVDRidge  # registered by the page
    assert isinstance(doc.rec.map, doc.TSVDRidge) and doc.rec.map.coef_ is not None
    assert all(math.isfinite(v) for v in doc.scores["output"].values())


# ---------------------------------------------------------------------- contract checks
@pytest.mark.parametrize("check", REGRESSOR_CHECKS, ids=lambda f: f.__name__)
@pytest.mark.parametrize("params", [{}, {"alpha": 0.5, "n_components": 4}], ids=["default", "L4"])
def test_contract_checks(doc, check, params):
    est = doc.TSVDRidge(**params)
    check(est, *regressor_data(est))


def test_contract_check_lists(doc):
    # The one-call forms, as the page shows them.
    est = doc.TSVDRidge(alpha=0.2)
    check_regressor(est, *regressor_data(est))
    check_pipeline(ResponseReconstructor(6, doc.TSVDRidge(alpha=0.2)), *signal_data())


@pytest.mark.parametrize("check", PIPELINE_CHECKS, ids=lambda f: f.__name__)
def test_pipeline_checks(doc, check):
    check(ResponseReconstructor(6, doc.TSVDRidge(n_components=10)), *signal_data())


def test_failed_set_params_keeps_fit(doc):
    est = doc.TSVDRidge(alpha=0.5)
    check_failed_set_params_keeps_fit(est, *regressor_data(est))


def test_user_regressor_errors(doc):
    with pytest.raises(ValueError, match="alpha must be"):
        doc.TSVDRidge(alpha=-1.0)
    with pytest.raises(ValueError, match="n_components must be"):
        doc.TSVDRidge(n_components=0)
    X, Y = regressor_data(doc.TSVDRidge())
    with pytest.raises(ValueError, match="exceeds the numerical rank of X, 10"):
        doc.TSVDRidge(n_components=11).fit(X, Y)


# ------------------------------------------------------------- independent references
def test_matches_ridge_pcr_and_normal_equations(doc):
    X, Y = regressor_data(doc.TSVDRidge(), seed=3)
    tol = {"rtol": 1e-10, "atol": 1e-12}
    for alpha in (0.0, 0.1, 2.0):
        coef = doc.TSVDRidge(alpha=alpha).fit(X, Y).coef_
        torch.testing.assert_close(coef, Ridge(alpha=alpha).fit(X, Y).coef_, **tol)
        gram = X.mT @ X + alpha**2 * torch.eye(X.shape[1], dtype=X.dtype)
        torch.testing.assert_close(coef, torch.linalg.solve(gram, X.mT @ Y), **tol)
    for L in (1, 4, 10):
        coef = doc.TSVDRidge(alpha=0.0, n_components=L).fit(X, Y).coef_
        torch.testing.assert_close(coef, PCR(L).fit(X, Y).coef_, **tol)
    # In between: ridge on the span of the leading L right singular vectors.
    _, _, Vh = torch.linalg.svd(X, full_matrices=False)
    V = Vh[:4].mT
    T = X @ V
    beta = torch.linalg.solve(T.mT @ T + 0.25 * torch.eye(4, dtype=X.dtype), T.mT @ Y)
    coef = doc.TSVDRidge(alpha=0.5, n_components=4).fit(X, Y).coef_
    torch.testing.assert_close(coef, V @ beta, **tol)


def test_pipeline_and_evaluate(doc):
    # n_components = None is ridge: the same drives and scores as the library's Ridge.
    mine = ResponseReconstructor(60, doc.TSVDRidge(alpha=0.1)).fit(doc.u_tr, doc.z_tr)
    ref = ResponseReconstructor(60, Ridge(alpha=0.1)).fit(doc.u_tr, doc.z_tr)
    torch.testing.assert_close(mine(doc.z_val), ref(doc.z_val), rtol=1e-9, atol=1e-9)
    a = evaluate(doc.rig, mine, doc.u_val, doc.z_val, mask=doc.m_val)["output"]
    b = evaluate(doc.rig, ref, doc.u_val, doc.z_val, mask=doc.m_val)["output"]
    assert a == pytest.approx(b, rel=1e-6)
    # The page's own reconstructor reproduces the quarter car's response to a few percent.
    assert max(doc.scores["output"].values()) < 5.0


# -------------------------------------------------------------------------- the search
def brute_force(doc, window_sizes, alphas, n_components):
    """Every cell fitted and scored on its own: ``{(size, alpha): (val_mffe, cost)}``."""
    cost = check_cost(doc.rig, None)
    cells = {}
    for size in window_sizes:
        for alpha in alphas:
            reg = doc.TSVDRidge(alpha=alpha, n_components=n_components)
            rec = ResponseReconstructor(size, reg).fit(doc.u_tr, doc.z_tr)
            out = evaluate(doc.rig, rec, doc.u_val, doc.z_val, mask=doc.m_val)["output"]
            cells[(size, alpha)] = (out, sum(out[s] for s in cost) / len(cost))
    return cells


def test_grid_search_matches_brute_force(doc):
    found = doc.found
    cells = brute_force(doc, [40, 60], [0.01, 0.1, 1.0], 70)
    assert len(found.table) == len(cells)
    for row in found.table:
        assert row["regressor"] == "TSVDRidge" and row["regularisation"] == "alpha"
        assert row["max_components"] is None  # no path: fitted once per value
        out, cost = cells[(row["window_size"], row["value"])]
        assert row["val_mffe"] == pytest.approx(out, rel=1e-9)
        assert row["cost"] == pytest.approx(cost, rel=1e-9)
    best = min(cells, key=lambda k: cells[k][1])
    assert (found.best["window_size"], found.best["value"]) == best
    # The refit keeps the template's n_components and fits train + validation.
    assert found.model.map.get_params() == {"alpha": best[1], "n_components": 70}
    refit = ResponseReconstructor(best[0], doc.TSVDRidge(alpha=best[1], n_components=70))
    refit.fit([doc.u_tr, doc.u_val], [doc.z_tr, doc.z_val])
    torch.testing.assert_close(found.model(doc.z_val), refit(doc.z_val), rtol=1e-9, atol=1e-9)


class Shrinkage(Params, nn.Module):
    """A regressor whose swept hyper-parameter has its own name (ridge, by another name)."""

    regularisation = "shrinkage"

    def __init__(self, shrinkage: float = 1.0) -> None:
        super().__init__()
        self.shrinkage = shrinkage
        self.register_buffer("coef_", None)

    def fit(self, X: Tensor, Y: Tensor) -> Shrinkage:
        self.coef_ = Ridge(alpha=self.shrinkage).fit(X, Y).coef_
        return self

    def forward(self, X: Tensor) -> Tensor:
        if self.coef_ is None:
            raise RuntimeError("Shrinkage is not fitted yet: call .fit(X, Y) first.")
        return X @ self.coef_


def test_grid_search_sweeps_a_named_hyper_parameter(doc):
    found = grid_search(
        doc.rig,
        train=(doc.u_tr, doc.z_tr),
        val=(doc.u_val, doc.z_val),
        val_mask=doc.m_val,
        window_sizes=[40],
        regressors=[Shrinkage()],
        param_grid={"shrinkage": [0.01, 1.0]},
        refit=False,
        verbose=False,
    )
    assert [r["value"] for r in found.table] == [0.01, 1.0]
    # Shrinkage is ridge: its cells score as the library's Ridge with that alpha does.
    for row in found.table:
        rec = ResponseReconstructor(40, Ridge(alpha=row["value"])).fit(doc.u_tr, doc.z_tr)
        ref = evaluate(doc.rig, rec, doc.u_val, doc.z_val, mask=doc.m_val)["output"]
        assert row["val_mffe"] == pytest.approx(ref, rel=1e-9)
    with pytest.raises(ValueError, match=r"no grid gives its values; give them in param_grid"):
        grid_search(
            doc.rig,
            train=(doc.u_tr, doc.z_tr),
            val=(doc.u_val, doc.z_val),
            window_sizes=[40],
            regressors=[Shrinkage()],
            verbose=False,
        )


def test_search_without_grid_says_the_path_is_missing(doc):
    with pytest.raises(ValueError, match=r"no path\(\)"):
        grid_search(
            doc.rig,
            train=(doc.u_tr, doc.z_tr),
            val=(doc.u_val, doc.z_val),
            window_sizes=[40],
            regressors=[doc.TSVDRidge()],
            verbose=False,
        )


class MinimalPath(Params, nn.Module):
    """A path with exactly the parts that torchrr/maps.py documents (no max_components_)."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("gram_", None)
        self.register_buffer("cross_", None)

    def fit(self, X: Tensor, Y: Tensor) -> MinimalPath:
        self.gram_, self.cross_ = X.mT @ X, X.mT @ Y
        return self

    def regressor(self, value: float) -> Shrinkage:
        reg = Shrinkage(value)
        eye = torch.eye(self.gram_.shape[0], dtype=self.gram_.dtype)
        reg.coef_ = torch.linalg.solve(self.gram_ + value**2 * eye, self.cross_)
        return reg

    def predict(self, X: Tensor, grid) -> Tensor:
        return torch.stack([self.regressor(v)(X) for v in grid])

    def default_grid(self) -> list[float]:
        return [0.01, 1.0]


class ShrinkageWithPath(Shrinkage):
    def path(self) -> MinimalPath:
        return MinimalPath()


def test_search_with_a_path_of_the_documented_parts(doc):
    found = grid_search(
        doc.rig,
        train=(doc.u_tr, doc.z_tr),
        val=(doc.u_val, doc.z_val),
        window_sizes=[40],
        regressors=[ShrinkageWithPath()],
        param_grid={"shrinkage": [0.01, 1.0]},
        refit=False,
        verbose=False,
    )
    assert [r["value"] for r in found.table] == [0.01, 1.0]


# ---------------------------------------------------------------------------- Lightning
def test_lightning_matches_a_direct_fit(doc):
    direct = ResponseReconstructor(60, doc.TSVDRidge(alpha=0.1, n_components=70))
    direct.fit(doc.u_tr, doc.z_tr)
    ref = evaluate(doc.rig, direct, doc.u_val, doc.z_val, mask=doc.m_val)["output"]
    metrics = doc.trainer.callback_metrics
    for sensor, value in ref.items():
        assert float(metrics[f"val_mffe/{sensor}"]) == pytest.approx(value, rel=1e-12)
    cost = check_cost(doc.rig, None)
    assert cost == ("spring_defl",)  # as the page's comment says
    assert float(metrics["val_mffe"]) == pytest.approx(sum(ref[s] for s in cost) / len(cost))
    assert float(metrics["val_mffe"]) == pytest.approx(doc.scores["output"]["spring_defl"])
    assert doc.module.configure_optimizers() is None  # fitted in setup, never stepped
    torch.testing.assert_close(doc.module.map.coef_, direct.map.coef_, rtol=1e-12, atol=0)
    # The fitted module's reconstructor is a plain reconstructor: it loads into a fresh one.
    fresh = ResponseReconstructor(60, doc.TSVDRidge(alpha=0.1, n_components=70))
    fresh.load_state_dict(doc.module.reconstructor.state_dict())
    assert torch.equal(fresh(doc.z_val), doc.module.reconstructor(doc.z_val))


# ------------------------------------------------------------------- experiments runner
def doc_config(**grid) -> dict:
    """The page's study config, with ``grid`` entries replaced."""
    config = yaml.safe_load(doc_blocks("yaml")[0])
    config["grid"].update(grid)
    return config


def test_study_config_by_import_path(doc, tmp_path, monkeypatch):
    from torchrr.experiments import main

    # The page's first block is the user's module, tsvd_ridge.py, in the working folder.
    (tmp_path / "tsvd_ridge.py").write_text(doc_blocks("python")[0])
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    config = doc_config()
    config["figures"] = {"test": False, "map": False, "latent": False}
    (tmp_path / "tsvd.yaml").write_text(yaml.safe_dump(config))
    try:
        assert main(["tsvd.yaml", "--out", "out", "--quiet"]) == 0
    finally:
        sys.modules.pop("tsvd_ridge", None)
    result = json.loads((tmp_path / "out" / "results.json").read_text())
    (best,) = result["cases"]["TSVD ridge"]["best"]
    assert best["regressor"] == "TSVDRidge" and best["value"] in (0.03, 0.3, 3.0)
    test_mffe = result["cases"]["TSVD ridge"]["mffe"]["test"]
    assert all(math.isfinite(v) for v in test_mffe.values())


def test_study_config_by_registered_name(doc, monkeypatch):
    from torchrr.experiments import validate
    from torchrr.experiments.runner import run_case

    run = validate(doc_config(regressors=["tsvd_ridge"]))["runs"]["TSVD ridge"]
    res = run_case(run)  # the page registered the name
    assert res["best"]["regressor"] == "TSVDRidge"
    assert {(r["window_size"], r["value"]) for r in res["table"]} == {
        (s, a) for s in (8, 16) for a in (0.03, 0.3, 3.0)
    }
    assert all(math.isfinite(v) for v in res["mffe"]["test"].values())
    # Without the registration, the runner refuses the name and lists the valid ones.
    monkeypatch.delitem(REGRESSORS, "tsvd_ridge")
    with pytest.raises(ValueError, match="valid names are: pcr, ridge"):
        run_case(run)


def test_study_config_sweeps_a_named_hyper_parameter(doc, monkeypatch):
    from torchrr.experiments import validate
    from torchrr.experiments.runner import run_case

    monkeypatch.setitem(REGRESSORS, "shrinkage", Shrinkage)
    config = doc_config(regressors=["shrinkage"], param_grid={"shrinkage": [0.03, 3.0]})
    res = run_case(validate(config)["runs"]["TSVD ridge"])
    assert {r["value"] for r in res["table"]} == {0.03, 3.0}
    assert {r["regularisation"] for r in res["table"]} == {"shrinkage"}


def test_top_level_names_used_by_the_page():
    # The page imports these from the top level; keep them there.
    assert torchrr.ResponseReconstructor is ResponseReconstructor
    assert torchrr.evaluate is evaluate and torchrr.grid_search is grid_search
