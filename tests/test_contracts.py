"""Estimator contracts: one list of checks that every map of the library passes.

Like scikit-learn's ``check_estimator``, the checks are plain functions, so that a user's
regressor is run through exactly the same list (``tests/test_extending.py`` does that):

- :func:`check_regressor` runs :data:`REGRESSOR_CHECKS` on a closed-form regressor,
- :func:`check_path` runs :data:`PATH_CHECKS` on a regressor's ``path()``,
- :func:`check_pipeline` runs :data:`PIPELINE_CHECKS` on a regressor inside the pipeline,
- :func:`check_trainable_map` runs :data:`TRAINABLE_CHECKS` on a trainable map.

A regressor check takes ``(est, X, Y)``: an unfitted template (never modified; each check
works on clones), training windows ``X`` in the layout the regressor is fitted on (``(n, p)``,
or ``(n, o, s)`` for centre-target maps) and targets ``Y`` ``(n, r)``. Predictions are made on
the flat ``(n, p)`` windows, as the pipeline does.

Tolerances:

- float64: separately fitted models and path entries agree to ``rtol = 1e-9`` (the algebra
  differs only in the order of rounding errors, ~1e-15 on this data); a batched call equals
  the stacked per-item calls to ``1e-12``.
- float32 against float64: ``F32_RTOL = 1e-4`` of the largest prediction. On the well-
  conditioned test data (``cond(X) ~ 2``) an SVD solution in float32 carries errors of about
  ``eps32 * cond(X) ~ 1e-6`` relative (measured: below 3e-6 for every map, in the pipeline
  too); the bound leaves a margin of about 30x.
"""

from __future__ import annotations

import inspect
import io
from collections.abc import Callable
from typing import Any

import pytest
import torch
from torch import Tensor, nn

from torchrr import ReconstructionPath, ResponseReconstructor
from torchrr.models import MLP, TemporalConvMap
from torchrr.nn.regressors import REGRESSORS
from torchrr.params import clone

F64, F32 = torch.float64, torch.float32
#: Tolerance of separately fitted float64 models against path entries.
PATH_RTOL = 1e-9
#: Tolerance of a batched call against the stacked per-item calls (float64).
BATCH_TOL = {"rtol": 1e-12, "atol": 1e-12}
#: float32 predictions against float64, relative to the largest float64 prediction.
F32_RTOL = 1e-4

NAMES = list(REGRESSORS)


# --------------------------------------------------------------------------------- data
def regressor_data(est: Any, dtype: torch.dtype = F64, seed: int = 0) -> tuple[Tensor, Tensor]:
    """Well-conditioned training windows for ``est``: ``X (48, 10)`` (or ``(48, 2, 5)`` for
    centre-target maps) and ``Y (48, 6)`` (``(48, 2)`` for centre targets)."""
    g = torch.Generator().manual_seed(seed)
    n, o, s = 48, 2, 5
    centre = getattr(est, "target", "window") == "centre"
    shape = (n, o, s) if centre else (n, o * s)
    X = torch.randn(*shape, dtype=F64, generator=g)
    Y = torch.randn(n, 2 if centre else 6, dtype=F64, generator=g)
    return X.to(dtype), Y.to(dtype)


def signal_data(seed: int = 0) -> tuple[Tensor, Tensor, Tensor]:
    """Drives ``u (2, 2, 96)``, responses ``z (2, 3, 96)`` (drive first) and validation
    responses ``(2, 3, 80)``; the responses mix the drives with noise, so every window
    matrix has full column rank."""
    g = torch.Generator().manual_seed(seed)
    mix = torch.randn(3, 2, dtype=F64, generator=g)

    def record(m: int) -> tuple[Tensor, Tensor]:
        u = torch.randn(2, 2, m, dtype=F64, generator=g)
        z = mix @ u + 0.3 * torch.randn(2, 3, m, dtype=F64, generator=g)
        return u, z

    (u, z), (_, zv) = record(96), record(80)
    return u, z, zv


def flat(X: Tensor) -> Tensor:
    """The windows as the pipeline predicts them: ``(n, p)``."""
    return X.reshape(X.shape[0], -1)


def relative_error(a: Tensor, b: Tensor) -> float:
    """``max |a - b| / max |b|``, in float64."""
    return float((a.double() - b.double()).abs().max() / b.double().abs().max())


def assert_same_params(a: dict[str, Any], b: dict[str, Any]) -> None:
    """Equal parameter dicts; nested estimators compare by type and their own parameters."""
    assert a.keys() == b.keys()
    for key, va in a.items():
        vb = b[key]
        if isinstance(va, nn.Module):
            assert type(va) is type(vb), key
            if hasattr(va, "get_params"):
                assert_same_params(va.get_params(deep=False), vb.get_params(deep=False))
        elif isinstance(va, Tensor):
            assert torch.equal(va, vb), key
        else:
            assert va == vb, key


def changed_value(value: Any) -> Any:
    """A different valid value of a regularisation hyper-parameter (numbers only)."""
    return value * 2 if value else 1


def invalid_value(name: str) -> Any:
    """A value of the hyper-parameter ``name`` that construction must refuse."""
    return 0 if name == "n_components" else -1.0


def round_trip(state: dict[str, Tensor]) -> dict[str, Tensor]:
    """``state`` through ``torch.save`` and ``torch.load(weights_only=True)``."""
    buf = io.BytesIO()
    torch.save(state, buf)
    buf.seek(0)
    return torch.load(buf, weights_only=True)


def centre_of(est: Any) -> bool:
    return getattr(est, "target", "window") == "centre"


# ------------------------------------------------------------------- regressor checks
def check_fit_returns_self(est: Any, X: Tensor, Y: Tensor) -> None:
    """``fit(X, Y)`` returns the estimator itself."""
    e = clone(est)
    assert e.fit(X, Y) is e


def check_unfitted_forward_raises(est: Any, X: Tensor, Y: Tensor) -> None:
    """``forward`` before ``fit`` raises ``RuntimeError`` saying to call ``fit``."""
    with pytest.raises(RuntimeError, match="fit"):
        clone(est)(flat(X))


def check_fitted_buffers(est: Any, X: Tensor, Y: Tensor) -> None:
    """The fit lives in a registered buffer ``coef_``: in ``state_dict()``, moved by ``.to()``."""
    e = clone(est).fit(X, Y)
    assert isinstance(e.coef_, Tensor) and "coef_" in dict(e.named_buffers())
    assert "coef_" in e.state_dict()
    assert e.to(F32).coef_.dtype == F32


def check_state_dict_round_trip(est: Any, X: Tensor, Y: Tensor) -> None:
    """A fresh instance loads a fitted ``state_dict`` (also through ``torch.save`` and
    ``torch.load(weights_only=True)``) and predicts identically."""
    fitted = clone(est).fit(X, Y)
    expected = fitted(flat(X))
    for state in (fitted.state_dict(), round_trip(fitted.state_dict())):
        fresh = clone(est)
        fresh.load_state_dict(state)
        assert torch.equal(fresh(flat(X)), expected)


def check_batch_consistency(est: Any, X: Tensor, Y: Tensor) -> None:
    """Predicting a stacked batch ``(B, n, p)`` equals stacking per-item predictions."""
    fitted = clone(est).fit(X, Y)
    batch = flat(X).reshape(4, -1, flat(X).shape[-1])
    stacked = torch.stack([fitted(x) for x in batch])
    torch.testing.assert_close(fitted(batch), stacked, **BATCH_TOL)
    # One row on its own (1-D input) is the row of the matrix call.
    torch.testing.assert_close(fitted(flat(X)[0]), fitted(flat(X))[0], **BATCH_TOL)


def check_dtypes(est: Any, X: Tensor, Y: Tensor) -> None:
    """float32 and float64 both fit and predict, in their own dtype; float32 agrees with
    float64 to ``F32_RTOL``; a prediction in the other dtype fails with ``TypeError``."""
    fits = {dt: clone(est).fit(X.to(dt), Y.to(dt)) for dt in (F64, F32)}
    preds = {dt: fits[dt](flat(X).to(dt)) for dt in (F64, F32)}
    for dt in (F64, F32):
        assert fits[dt].coef_.dtype == dt and preds[dt].dtype == dt
    assert relative_error(preds[F32], preds[F64]) < F32_RTOL
    with pytest.raises(TypeError, match="dtype"):
        fits[F64](flat(X).to(F32))


def check_bad_input(est: Any, X: Tensor, Y: Tensor) -> None:
    """Clear errors: wrong column count at predict (naming the fitted p), NaN in X at fit,
    non-tensor input, mismatched rows of X and Y."""
    fitted = clone(est).fit(X, Y)
    p = flat(X).shape[1]
    with pytest.raises(ValueError, match=rf"\b{p}\b"):
        fitted(torch.ones(3, p + 1, dtype=X.dtype))
    nan = X.clone()
    nan.view(-1)[5] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        clone(est).fit(nan, Y)
    with pytest.raises(TypeError, match="Tensor"):
        clone(est).fit(X.numpy(), Y.numpy())
    with pytest.raises(TypeError, match="Tensor"):
        fitted(flat(X).numpy())
    with pytest.raises(ValueError, match="rows"):
        clone(est).fit(X[:-1], Y)


def check_params(est: Any, X: Tensor | None = None, Y: Tensor | None = None) -> None:
    """``get_params`` names the ``__init__`` arguments; ``set_params`` round-trips and sets;
    ``clone`` copies the parameters; an unknown name raises ``ValueError`` listing the valid
    ones."""
    params = est.get_params(deep=False)
    names = [n for n in inspect.signature(type(est).__init__).parameters if n != "self"]
    assert list(params) == names
    e = clone(est)
    assert e is not est
    assert_same_params(e.get_params(deep=False), params)
    assert e.set_params(**e.get_params(deep=False)) is e
    assert_same_params(e.get_params(deep=False), params)
    name = getattr(est, "regularisation", None)
    if name is not None and name in params:
        new = changed_value(params[name])
        assert e.set_params(**{name: new}).get_params()[name] == new
        assert est.get_params()[name] == params[name]  # the template is untouched
    with pytest.raises(ValueError, match="bogus") as info:
        clone(est).set_params(bogus=1)
    for n in names:
        assert n in str(info.value)


def check_clone_is_unfitted(est: Any, X: Tensor, Y: Tensor) -> None:
    """``clone`` of a fitted estimator is unfitted, with equal parameters; the original
    keeps its fit."""
    fitted = clone(est).fit(X, Y)
    before = fitted(flat(X))
    c = clone(fitted)
    assert_same_params(c.get_params(deep=False), fitted.get_params(deep=False))
    with pytest.raises(RuntimeError, match="fit"):
        c(flat(X))
    assert torch.equal(fitted(flat(X)), before)


def check_failed_set_params_keeps_fit(est: Any, X: Tensor, Y: Tensor) -> None:
    """An invalid ``set_params`` raises and leaves the estimator as it was (fit included)."""
    fitted = clone(est).fit(X, Y)
    before = fitted(flat(X))
    name = est.regularisation
    with pytest.raises(ValueError):
        fitted.set_params(**{name: invalid_value(name)})
    assert fitted.get_params()[name] == est.get_params()[name]
    assert torch.equal(fitted(flat(X)), before)


#: Every check a closed-form regressor passes (see :func:`check_regressor`).
REGRESSOR_CHECKS: list[Callable[[Any, Tensor, Tensor], None]] = [
    check_fit_returns_self,
    check_unfitted_forward_raises,
    check_fitted_buffers,
    check_state_dict_round_trip,
    check_batch_consistency,
    check_dtypes,
    check_bad_input,
    check_params,
    check_clone_is_unfitted,
]


def check_regressor(est: Any, X: Tensor, Y: Tensor) -> None:
    """Run every regressor check on ``est`` (an unfitted template)."""
    for check in REGRESSOR_CHECKS:
        check(est, X, Y)


# ------------------------------------------------------------------------ path checks
def path_grid(path: Any, size: int | None = None) -> list[Any]:
    """The path's default grid, thinned to about ``size`` values (ends kept)."""
    grid = list(path.default_grid())
    if size is None or len(grid) <= size:
        return grid
    step = (len(grid) - 1) / (size - 1)
    return [grid[round(i * step)] for i in range(size)]


def separate_fit(est: Any, value: Any, X: Tensor, Y: Tensor) -> Any:
    """``est`` with its regularisation set to ``value``, fitted on its own."""
    return clone(est).set_params(**{est.regularisation: value}).fit(X, Y)


def check_path_fit_returns_self(est: Any, X: Tensor, Y: Tensor) -> None:
    """The path's ``fit(X, Y)`` returns the path; it exposes ``max_components_``."""
    path = est.path()
    assert path.fit(X, Y) is path
    assert isinstance(path.max_components_, int) and path.max_components_ >= 1


def check_path_unfitted_raises(est: Any, X: Tensor, Y: Tensor) -> None:
    """``predict``, ``regressor`` and ``default_grid`` before ``fit`` raise ``RuntimeError``."""
    path = est.path()
    value = est.get_params()[est.regularisation]
    for call in (
        lambda: path.predict(flat(X), [value]),
        lambda: path.regressor(value),
        path.default_grid,
    ):
        with pytest.raises(RuntimeError, match="fit"):
            call()


def check_path_matches_separate_fits(est: Any, X: Tensor, Y: Tensor) -> None:
    """Every grid value of ``predict(X, grid)`` equals a separately fitted regressor with
    that value, and so do ``regressor(value).coef_`` and its predictions."""
    path = est.path().fit(X, Y)
    grid = path_grid(path, 8)
    P = path.predict(flat(X), grid)
    assert P.shape == (len(grid), *Y.shape)
    for g, value in enumerate(grid):
        ref = separate_fit(est, value, X, Y)
        expected = ref(flat(X))
        torch.testing.assert_close(P[g], expected, rtol=PATH_RTOL, atol=PATH_RTOL)
        reg = path.regressor(value)
        torch.testing.assert_close(reg.coef_, ref.coef_, rtol=PATH_RTOL, atol=PATH_RTOL)
        assert reg.get_params()[est.regularisation] == value
        torch.testing.assert_close(reg(flat(X)), expected, rtol=PATH_RTOL, atol=PATH_RTOL)


def check_path_state_dict_round_trip(est: Any, X: Tensor, Y: Tensor) -> None:
    """A fresh path loads a fitted ``state_dict`` (also saved and loaded weights-only)."""
    path = est.path().fit(X, Y)
    grid = path_grid(path, 4)
    expected = path.predict(flat(X), grid)
    for state in (path.state_dict(), round_trip(path.state_dict())):
        fresh = est.path()
        fresh.load_state_dict(state)
        assert torch.equal(fresh.predict(flat(X), grid), expected)
        assert fresh.max_components_ == path.max_components_


def check_path_batch_consistency(est: Any, X: Tensor, Y: Tensor) -> None:
    """``predict`` of a stacked batch ``(B, n, p)`` gives ``(G, B, n, r)``, equal to the
    per-item predictions stacked along dim 1."""
    path = est.path().fit(X, Y)
    grid = path_grid(path, 3)
    batch = flat(X).reshape(4, -1, flat(X).shape[-1])
    stacked = torch.stack([path.predict(x, grid) for x in batch], dim=1)
    torch.testing.assert_close(path.predict(batch, grid), stacked, **BATCH_TOL)


def check_path_dtypes(est: Any, X: Tensor, Y: Tensor) -> None:
    """float32 and float64 paths predict in their own dtype and agree to ``F32_RTOL``."""
    paths = {dt: est.path().fit(X.to(dt), Y.to(dt)) for dt in (F64, F32)}
    grid = path_grid(paths[F64], 4)
    preds = {dt: paths[dt].predict(flat(X).to(dt), grid) for dt in (F64, F32)}
    for dt in (F64, F32):
        assert preds[dt].dtype == dt and paths[dt].regressor(grid[0]).coef_.dtype == dt
    for g in range(len(grid)):
        assert relative_error(preds[F32][g], preds[F64][g]) < F32_RTOL
    with pytest.raises(TypeError, match="dtype"):
        paths[F64].predict(flat(X).to(F32), grid)


def check_path_bad_input(est: Any, X: Tensor, Y: Tensor) -> None:
    """Clear errors: wrong column count (naming p), NaN at fit, non-tensors, mismatched rows,
    an empty grid and an invalid grid value."""
    path = est.path().fit(X, Y)
    p = flat(X).shape[1]
    value = path_grid(path)[0]
    with pytest.raises(ValueError, match=rf"\b{p}\b"):
        path.predict(torch.ones(3, p + 1, dtype=X.dtype), [value])
    nan = X.clone()
    nan.view(-1)[5] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        est.path().fit(nan, Y)
    with pytest.raises(TypeError, match="Tensor"):
        est.path().fit(X.numpy(), Y.numpy())
    with pytest.raises(TypeError, match="Tensor"):
        path.predict(flat(X).numpy(), [value])
    with pytest.raises(ValueError, match="rows"):
        est.path().fit(X[:-1], Y)
    with pytest.raises(ValueError, match="empty"):
        path.predict(flat(X), [])
    name = est.regularisation
    bad = path.max_components_ + 1 if name == "n_components" else -1.0
    with pytest.raises(ValueError, match=name):
        path.predict(flat(X), [bad])
    with pytest.raises(ValueError, match=name):
        path.regressor(bad)


def check_path_params(est: Any, X: Tensor, Y: Tensor) -> None:
    """The path's parameters: the regressor's, less the swept one; ``clone`` and
    ``set_params`` as for regressors."""
    path = est.path()
    expected = {k: v for k, v in est.get_params().items() if k != est.regularisation}
    # Fixed-penalty FIR classes carry the penalty in the class, the path as a parameter.
    assert expected.items() <= path.get_params().items()
    check_params(path)


#: Every check a regularisation path passes (see :func:`check_path`).
PATH_CHECKS: list[Callable[[Any, Tensor, Tensor], None]] = [
    check_path_fit_returns_self,
    check_path_unfitted_raises,
    check_path_matches_separate_fits,
    check_path_state_dict_round_trip,
    check_path_batch_consistency,
    check_path_dtypes,
    check_path_bad_input,
    check_path_params,
]


def check_path(est: Any, X: Tensor, Y: Tensor) -> None:
    """Run every path check on ``est.path()``."""
    for check in PATH_CHECKS:
        check(est, X, Y)


# -------------------------------------------------------------------- pipeline checks
def fit_pipeline(rec: Any, u: Tensor, z: Tensor) -> Any:
    """Fit a reconstructor: scalers and map for closed-form maps, scalers alone otherwise."""
    if callable(getattr(rec.map, "fit", None)):
        return rec.fit(u, z)
    return rec.fit_scalers(u, z)


def check_reconstructor_round_trip(rec: Any, u: Tensor, z: Tensor, zv: Tensor) -> None:
    """A fitted reconstructor's ``state_dict`` loads (weights-only) into a fresh clone and
    reconstructs identically; the clone itself is unfitted."""
    fitted = fit_pipeline(clone(rec), u, z).eval()
    expected = fitted(zv)
    assert expected.shape == (zv.shape[0], u.shape[1], zv.shape[-1]) and expected.dtype == F64
    with pytest.raises(RuntimeError, match="fit"):
        clone(fitted)(zv)
    for state in (fitted.state_dict(), round_trip(fitted.state_dict())):
        fresh = clone(rec)
        fresh.load_state_dict(state)
        assert torch.equal(fresh.eval()(zv), expected)


def check_reconstructor_batch_consistency(rec: Any, u: Tensor, z: Tensor, zv: Tensor) -> None:
    """Reconstructing a batch equals the per-recording reconstructions concatenated."""
    fitted = fit_pipeline(clone(rec), u, z).eval()
    with torch.no_grad():
        parts = torch.cat([fitted(zv[i : i + 1]) for i in range(zv.shape[0])])
        torch.testing.assert_close(fitted(zv), parts, **BATCH_TOL)


def check_reconstructor_dtypes(rec: Any, u: Tensor, z: Tensor, zv: Tensor) -> None:
    """A reconstructor fitted in float32 agrees with float64 to ``F32_RTOL`` and returns
    drives in the dtype of its input."""
    r64 = fit_pipeline(clone(rec), u, z)
    r32 = fit_pipeline(clone(rec), u.to(F32), z.to(F32))
    out32 = r32(zv.to(F32))
    assert out32.dtype == F32
    assert relative_error(out32, r64(zv)) < F32_RTOL


def check_reconstructor_params(rec: Any, u: Tensor, z: Tensor, zv: Tensor) -> None:
    """The reconstructor's (deep) parameters round-trip and reach the map (``map__<name>``)."""
    check_params(rec)
    deep = rec.get_params(deep=True)
    map_params = rec.map.get_params(deep=False)
    assert {f"map__{k}": v for k, v in map_params.items()}.items() <= deep.items()


def check_reconstruct_path(
    est: Any, u: Tensor, z: Tensor, zv: Tensor, merge: str = "ada", size: int = 6
) -> None:
    """``ReconstructionPath.reconstruct_path`` equals separately fitted reconstructors for
    every grid value (and ``reconstructor(value)`` too); a fresh path loads its state."""
    path = ReconstructionPath(size, est, merge=merge).fit(u, z)
    grid = path_grid(path, 3)
    drives = path.reconstruct_path(zv, grid)
    assert drives.shape == (len(grid), zv.shape[0], u.shape[1], zv.shape[-1])
    for g, value in enumerate(grid):
        reg = clone(est).set_params(**{est.regularisation: value})
        expected = ResponseReconstructor(size, reg, merge=merge).fit(u, z)(zv)
        torch.testing.assert_close(drives[g], expected, rtol=PATH_RTOL, atol=PATH_RTOL)
        torch.testing.assert_close(
            path.reconstructor(value)(zv), expected, rtol=PATH_RTOL, atol=PATH_RTOL
        )
    fresh = ReconstructionPath(size, est, merge=merge)
    fresh.load_state_dict(round_trip(path.state_dict()))
    assert torch.equal(fresh.reconstruct_path(zv, grid), drives)


#: Every check of a map inside :class:`ResponseReconstructor` (see :func:`check_pipeline`).
PIPELINE_CHECKS: list[Callable[[Any, Tensor, Tensor, Tensor], None]] = [
    check_reconstructor_round_trip,
    check_reconstructor_batch_consistency,
    check_reconstructor_dtypes,
    check_reconstructor_params,
]


def check_pipeline(rec: Any, u: Tensor, z: Tensor, zv: Tensor) -> None:
    """Run every pipeline check on an unfitted reconstructor."""
    for check in PIPELINE_CHECKS:
        check(rec, u, z, zv)


# ------------------------------------------------------------------- trainable maps
def check_map_batch_consistency(map: nn.Module, X: Tensor) -> None:
    """In eval mode, a stacked batch ``(B, n, o*s)`` maps like its items one by one."""
    map = clone(map).eval()
    with torch.no_grad():
        stacked = torch.stack([map(x) for x in X])
        torch.testing.assert_close(map(X), stacked, rtol=1e-6, atol=1e-6)


def check_map_params(map: nn.Module, X: Tensor) -> None:
    """get_params / set_params / clone of a trainable map (a clone has fresh weights)."""
    check_params(map)


#: Checks of a trainable map on its own; with :data:`PIPELINE_CHECKS` in a reconstructor.
TRAINABLE_CHECKS: list[Callable[[nn.Module, Tensor], None]] = [
    check_map_batch_consistency,
    check_map_params,
]


def check_trainable_map(map: nn.Module, X: Tensor) -> None:
    """Run every trainable-map check (``X``: windows ``(B, n, o*s)`` in the map's dtype)."""
    for check in TRAINABLE_CHECKS:
        check(map, X)


# ----------------------------------------------------------------------------- tests
def _id(f: Callable) -> str:
    return f.__name__.removeprefix("check_")


@pytest.mark.parametrize("check", REGRESSOR_CHECKS, ids=_id)
@pytest.mark.parametrize("name", NAMES)
def test_regressor_contract(name: str, check: Callable) -> None:
    est = REGRESSORS[name]()
    check(est, *regressor_data(est))


@pytest.mark.parametrize("name", NAMES)
def test_failed_set_params_keeps_fit(name: str) -> None:
    est = REGRESSORS[name]()
    check_failed_set_params_keeps_fit(est, *regressor_data(est))


@pytest.mark.parametrize("check", PATH_CHECKS, ids=_id)
@pytest.mark.parametrize("name", NAMES)
def test_path_contract(name: str, check: Callable) -> None:
    est = REGRESSORS[name]()
    check(est, *regressor_data(est))


@pytest.fixture(scope="module")
def signals() -> tuple[Tensor, Tensor, Tensor]:
    return signal_data()


@pytest.mark.parametrize("merge", ["ada", "average"])
@pytest.mark.parametrize("name", NAMES)
def test_reconstruct_path_matches_separate_fits(name: str, merge: str, signals) -> None:
    check_reconstruct_path(REGRESSORS[name](), *signals, merge=merge)


@pytest.mark.parametrize("check", PIPELINE_CHECKS, ids=_id)
@pytest.mark.parametrize("name", NAMES)
def test_pipeline_contract(name: str, check: Callable, signals) -> None:
    check(ResponseReconstructor(6, REGRESSORS[name]()), *signals)


def neural_maps() -> dict[str, Callable[[], nn.Module]]:
    """Small trainable maps for windows of 6 samples, 3 responses -> 2 drives."""
    return {
        "mlp": lambda: MLP(6, 3, 2, hidden=(8,), dropout=0.1),
        "tcn": lambda: TemporalConvMap(6, 3, 2, channels=4, kernel_size=3, layers=2),
    }


@pytest.mark.parametrize("check", TRAINABLE_CHECKS, ids=_id)
@pytest.mark.parametrize("name", list(neural_maps()))
def test_trainable_map_contract(name: str, check: Callable) -> None:
    X = torch.randn(4, 5, 18, generator=torch.Generator().manual_seed(0))
    check(neural_maps()[name](), X)


@pytest.mark.parametrize(
    "check",
    [check_reconstructor_round_trip, check_reconstructor_batch_consistency],
    ids=_id,
)
@pytest.mark.parametrize("name", list(neural_maps()))
def test_trainable_pipeline_contract(name: str, check: Callable, signals) -> None:
    rec = ResponseReconstructor(6, neural_maps()[name]())
    with pytest.raises(TypeError, match="fit_scalers"):
        clone(rec).fit(*signals[:2])  # trainable: the scalers alone are fitted
    check(rec, *signals)


@pytest.mark.parametrize("name", list(neural_maps()))
def test_trainable_pipeline_params(name: str, signals) -> None:
    rec = ResponseReconstructor(6, neural_maps()[name]())
    check_reconstructor_params(rec, *signals)
    # A float32 map runs the pipeline in float32 and returns drives in the input's dtype.
    fitted = rec.fit_scalers(*signals[:2]).eval()
    assert fitted.x_scaler.mean_.dtype == F32 and fitted(signals[2]).dtype == F64


class _FitInPlainAttribute(nn.Module):
    """Breaks the protocol: fitted state in a plain attribute, no input checks, no Params."""

    regularisation = "alpha"

    def __init__(self, alpha: float = 1.0) -> None:
        super().__init__()
        self.alpha = alpha
        self.coef_ = None

    def fit(self, X: Tensor, Y: Tensor) -> _FitInPlainAttribute:
        self.coef_ = torch.linalg.lstsq(X, Y).solution
        return self

    def forward(self, X: Tensor) -> Tensor:
        if self.coef_ is None:
            raise RuntimeError("call fit first")
        return X @ self.coef_


def _fails(check: Callable, *args: Any) -> bool:
    try:
        check(*args)
    except (AssertionError, AttributeError, RuntimeError, TypeError, ValueError):
        return True
    except pytest.fail.Exception:  # pytest.raises saw nothing raised
        return True
    return False


def test_checks_catch_protocol_violations():
    est = _FitInPlainAttribute()
    X, Y = regressor_data(est)
    assert not _fails(check_fit_returns_self, est, X, Y)
    assert not _fails(check_unfitted_forward_raises, est, X, Y)
    assert not _fails(check_batch_consistency, est, X, Y)
    # No buffer: nothing in state_dict, so a fresh instance cannot be restored.
    assert _fails(check_fitted_buffers, est, X, Y)
    assert _fails(check_state_dict_round_trip, est, X, Y)
    # No validation and no get_params.
    assert _fails(check_bad_input, est, X, Y)
    assert _fails(check_params, est, X, Y)
