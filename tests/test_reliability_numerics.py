"""Numerics that must never be silently wrong (docs/reliability.md, section Numerics).

Each test either checks a clear error with ``pytest.raises(..., match=...)`` or compares
with an independent reference (scipy, a search without the offending sensor, the exact
limit of a formula).
"""

from __future__ import annotations

import math

import lightning as L
import numpy as np
import pytest
import scipy.integrate
import scipy.signal
import torch

from torchrr import ReconstructionPath, ResponseReconstructor
from torchrr._checks import check_signal, check_tensor
from torchrr.functional import constant_channels, mffe, zscore_stats
from torchrr.models import MLP
from torchrr.nn import Standardize
from torchrr.nn.regressors import PCR, REGRESSORS, Ridge, RidgePath
from torchrr.rig import MAX_STEP_RATE, MAX_SUBSTEPS, FunctionRig, LinearRig, QuarterCar
from torchrr.rig.params import QuarterCarParams
from torchrr.scoring import evaluate, score_drives
from torchrr.selection import grid_search
from torchrr.signals import aprbs

FS = 50.0


def _rig(flat: bool = False) -> LinearRig:
    """Two first-order lags; with ``flat``, a third sensor that always reads zero."""
    C = [[1.0, 0.0], [0.0, 1.0]] + ([[0.0, 0.0]] if flat else [])
    sensors = ("a", "b", "flat") if flat else ("a", "b")
    A, B = [[-5.0, 0.0], [0.0, -3.0]], [[5.0], [3.0]]
    return LinearRig(A, B, C, fs=FS, sensors=sensors, default_cost=("a", "b"))


@pytest.fixture(scope="module")
def data():
    g = torch.Generator().manual_seed(0)
    u = torch.randn(2, 1, 300, dtype=torch.float64, generator=g)
    uv = torch.randn(1, 1, 200, dtype=torch.float64, generator=g)
    rig = _rig(flat=True)
    return u, rig(u), uv, rig(uv)


def _search(rig, train, val, **kw):
    opts = dict(window_sizes=[8], alpha_grid=[1e-3, 1e-1], refit=False, verbose=False)
    opts.update(kw)
    return grid_search(rig, train=train, val=val, **opts)


# --- 1. unstable linear models ----------------------------------------------------------------

A_UNSTABLE = np.array([[0.3, 1.0], [-2.0, 0.1]])  # poles 0.2 +- 1.41j: grows as exp(0.2 t)
B_UNSTABLE, C_UNSTABLE = np.array([[0.0], [1.0]]), np.eye(2)


def test_unstable_linear_rig_matches_solve_ivp():
    m = 100  # 2 s: short enough for a tight adaptive reference
    u = torch.randn(1, 1, m, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    y = LinearRig(A_UNSTABLE, B_UNSTABLE, C_UNSTABLE, fs=FS)(u)[0].numpy()
    drive, T = u[0, 0].numpy(), 1 / FS
    ref, x = [np.zeros(2)], np.zeros(2)
    for k in range(m - 1):  # one solve per sample interval, where the drive is linear

        def rhs(t, x, k=k):
            return A_UNSTABLE @ x + B_UNSTABLE[:, 0] * (
                drive[k] + (drive[k + 1] - drive[k]) * t / T
            )

        x = scipy.integrate.solve_ivp(rhs, (0, T), x, method="DOP853", rtol=1e-13, atol=1e-15).y[
            :, -1
        ]
        ref.append(x)
    ref = np.stack(ref, axis=1)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-10 * np.abs(ref).max())


def test_unstable_linear_rig_is_accurate_in_every_sample_of_a_long_record():
    # exp(0.2 * 60) ~ 1.6e5 of growth; FFT convolution lost the early samples to rounding.
    m = 3000
    u = torch.randn(2, 1, m, dtype=torch.float64, generator=torch.Generator().manual_seed(2))
    y = LinearRig(A_UNSTABLE, B_UNSTABLE, C_UNSTABLE, fs=FS)(u).numpy()
    t = np.arange(m) / FS
    sys = (A_UNSTABLE, B_UNSTABLE, C_UNSTABLE, np.zeros((2, 1)))
    for b in range(2):
        ref = scipy.signal.lsim(sys, u[b, 0].numpy(), t, interp=True)[1].T
        running = np.maximum.accumulate(np.abs(ref), axis=-1)  # the scale up to each sample
        assert np.all(np.abs(y[b] - ref)[:, 1:] <= 1e-10 * running[:, 1:])


def test_unstable_linear_rig_is_differentiable():
    rig = LinearRig([[1.0]], [[1.0]], [[1.0]], fs=10.0)  # recursion path: grows e^1.9
    u = torch.randn(2, 1, 20, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(rig, (u,))


def test_overflowing_unstable_linear_rig_raises():
    rig = LinearRig([[5.0]], [[1.0]], [[1.0]], fs=10.0)
    with pytest.raises(RuntimeError, match=r"non-finite at sample \d+.*unstable.*real part 5"):
        rig(torch.ones(1, 1, 2000, dtype=torch.float64))


def test_undamped_quarter_car_exact_path_matches_lsim():
    # The marginally stable car (damping 0) stays on the FFT path of QuarterCar's exact mode.
    car = QuarterCar(QuarterCarParams(damping=0.0, cubic_stiffness=0.0), fs=100.0)
    assert car.uses_exact
    u = 0.01 * torch.randn(1, 1, 4000, dtype=torch.float64)
    ss = car.linearize()
    sys = tuple(x.numpy() for x in (ss.A, ss.B, ss.C, ss.D))
    ref = scipy.signal.lsim(sys, u[0, 0].numpy(), np.arange(4000) / 100.0, interp=True)[1].T
    np.testing.assert_allclose(car(u)[0].numpy(), ref, rtol=0, atol=1e-10 * np.abs(ref).max())


# --- 2. scale invariance -----------------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e-20, 1e20])
@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_reconstruction_is_scale_invariant(data, scale, dtype):
    u, z, uv, zv = (x.to(dtype)[:, :2] for x in data)
    tol = 1e-10 if dtype == torch.float64 else 1e-4

    def drives(c_u, c_z):
        rec = ResponseReconstructor(16, Ridge(alpha=1e-2)).fit(c_u * u, c_z * z)
        path = ReconstructionPath(16, PCR()).fit(c_u * u, c_z * z)
        return rec(c_z * zv) / c_u, path(c_z * zv, [1, 5]) / c_u

    ref = drives(1.0, 1.0)
    for got, want in zip(drives(1.0, scale), ref):  # responses scaled
        assert float((got - want).abs().max()) <= tol * float(want.abs().max())
    for got, want in zip(drives(scale, 1.0), ref):  # drives scaled
        assert float((got - want).abs().max()) <= tol * float(want.abs().max())


@pytest.mark.parametrize("scale", [1e-300, 1e-20, 1.0, 1e20, 1e300])
def test_zscore_stats_relative_to_each_column(scale):
    X = torch.randn(40, 3, dtype=torch.float64)
    X[:, 1] = 0.1  # constant up to rounding at every scale
    mean, std = zscore_stats(X * scale)
    mean1, std1 = zscore_stats(X)
    assert std[1] == 1 and std1[1] == 1
    torch.testing.assert_close(std[[0, 2]] / scale, std1[[0, 2]], rtol=1e-14, atol=0)
    torch.testing.assert_close(mean / scale, mean1, rtol=1e-14, atol=0)
    s = Standardize().fit(X * scale)
    assert bool(torch.isfinite(s(X * scale)).all())


def test_mffe_of_tiny_signals_and_constant_channels():
    t = torch.linspace(0, 1, 200, dtype=torch.float64)
    z = torch.stack([torch.sin(7 * t), torch.full_like(t, 0.1)])[None]
    z_hat = z + 0.01 * torch.cos(3 * t)
    for c in (1e-20, 1.0, 1e20):
        assert constant_channels(c * z).tolist() == [[False, True]]
        err = mffe(c * z, c * z_hat, undefined="nan")
        assert math.isnan(float(err[0, 1]))
        torch.testing.assert_close(err[:, :1], mffe(z[:, :1], z_hat[:, :1]), rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match=r"constant over the scored samples.*\[\[0, 1\]\]"):
        mffe(z, z_hat)


# --- 3. dtypes ---------------------------------------------------------------------------------

BAD_DTYPES = [torch.float16, torch.bfloat16, torch.complex64, torch.complex128]
MATCH = "must be floating point, float32 or float64"


@pytest.mark.parametrize("dtype", BAD_DTYPES)
def test_unsupported_dtypes_are_refused_where_signals_enter(data, dtype):
    u, z, uv, zv = data
    rig = _rig(flat=True)
    fitted = ResponseReconstructor(8, Ridge(alpha=1e-2)).fit(u, z)
    bad_u, bad_z = u.to(dtype), z.to(dtype)
    calls = {
        "check_tensor": lambda: check_tensor(bad_u, "x"),
        "check_signal": lambda: check_signal(bad_u, "x"),
        "LinearRig": lambda: rig(bad_u),
        "QuarterCar": lambda: QuarterCar(fs=FS)(bad_u),
        "FunctionRig": lambda: FunctionRig(lambda v: v, fs=FS, n_inputs=1, sensors=("y",))(bad_u),
        "fit": lambda: ResponseReconstructor(8, Ridge()).fit(bad_u, bad_z),
        "forward": lambda: fitted(bad_z),
        "path fit": lambda: ReconstructionPath(8, "pcr").fit(bad_u, bad_z),
        "grid_search": lambda: _search(rig, (bad_u, bad_z), (uv, zv)),
        "evaluate": lambda: evaluate(rig, fitted, uv.to(dtype), zv.to(dtype)),
        "Ridge.fit": lambda: Ridge().fit(bad_z[0].mT, bad_u[0].mT),
        "Standardize.fit": lambda: Standardize().fit(bad_z[0]),
        "mffe": lambda: mffe(bad_z, bad_z),
    }
    for name, call in calls.items():
        with pytest.raises(TypeError, match=MATCH):
            call()
            pytest.fail(f"{name} accepted {dtype}")


def test_half_precision_maps_and_generators_are_refused(data):
    u, z, _, _ = data
    rec = ResponseReconstructor(8, MLP(8, 3, 1, hidden=(4,)).half())
    with pytest.raises(TypeError, match="map's parameter dtype must be .*float32 or float64"):
        rec.fit_scalers(u, z)
    with pytest.raises(TypeError, match=MATCH):
        aprbs(1.0, fs=FS, dtype=torch.float16, seed=0)


# --- 4. edge cases -----------------------------------------------------------------------------


def test_empty_batches(data):
    u, z, uv, zv = data
    rig = _rig(flat=True)
    with pytest.raises(ValueError, match=r"u has no recordings \(shape \(0, 1, 300\), B = 0\)"):
        ResponseReconstructor(8, Ridge()).fit(u[:0], z[:0])
    with pytest.raises(ValueError, match="val u has no recordings"):
        _search(rig, (u, z), (uv[:0], zv[:0]))
    rec = ResponseReconstructor(8, Ridge(alpha=1e-2)).fit(u, z)
    with pytest.raises(ValueError, match="z has no recordings"):
        evaluate(rig, rec, uv[:0], zv[:0])
    # Forward maps and rigs give the correct empty result.
    assert rec(zv[:0]).shape == (0, 1, 200)
    assert rig(uv[:0]).shape == (0, 3, 200)
    for method in ("exact", "rk4"):
        car = QuarterCar(QuarterCarParams(cubic_stiffness=0.0), fs=FS, method=method)
        assert car(uv[:0]).shape == (0, 2, 200)


def test_rig_batch_and_cost_must_be_usable(data):
    u, z, uv, zv = data
    rig = _rig(flat=True)
    with pytest.raises(ValueError, match="rig_batch must be >= 1, got 0"):
        _search(rig, (u, z), (uv, zv), rig_batch=0)
    with pytest.raises(ValueError, match="batch_size must be >= 1, got 0"):
        score_drives(rig, uv[None], uv, zv, batch_size=0)
    with pytest.raises(ValueError, match="cost must name at least one sensor"):
        _search(rig, (u, z), (uv, zv), cost=[])


def test_constant_sensor_outside_the_cost_does_not_change_the_search(data):
    u, z, uv, zv = data
    res = _search(_rig(flat=True), (u, z), (uv, zv), cost=("a", "b"))
    ref = _search(_rig(), (u, z[:, :2]), (uv, zv[:, :2]), cost=("a", "b"))
    # The flat sensor's windows are inputs of the map too (centred to zero), so the fits
    # differ from the reference only by rounding. With a third channel the path may be
    # evaluated by the other route (ada_path_fir_is_cheaper counts channels): drives equal
    # to ~1e-13 of their scale, which an MFFE of ~0.002 % magnifies to ~1e-8 of itself.
    for row, want in zip(res.table, ref.table, strict=True):
        assert math.isnan(row["val_mffe"]["flat"])
        assert row["cost"] == pytest.approx(want["cost"], rel=1e-7)
        for s in "ab":
            assert row["val_mffe"][s] == pytest.approx(want["val_mffe"][s], rel=1e-7)
    assert res.best["value"] == ref.best["value"]
    with pytest.raises(ValueError, match=r"cost sensor\(s\) \['flat'\] are constant"):
        _search(_rig(flat=True), (u, z), (uv, zv), cost=("a", "flat"))


def test_huge_ridge_constant_gives_the_ridge_limit(data):
    u, z, uv, zv = data
    X, Y = torch.randn(50, 6, dtype=torch.float64), torch.randn(50, 2, dtype=torch.float64)
    for dtype in (torch.float64, torch.float32):
        coef = Ridge(alpha=1e300).fit(X.to(dtype), Y.to(dtype)).coef_
        assert coef.dtype == dtype and bool((coef == 0).all())
    path = RidgePath().fit(X, Y)
    assert bool((path.filters([1e300]) == 0).all())
    torch.testing.assert_close(path.filters([0.0])[0], 1 / path.singular_values_, rtol=0, atol=0)
    res = _search(_rig(flat=True), (u, z), (uv, zv), alpha_grid=[1e300, 1e-3])
    assert all(math.isfinite(r["cost"]) for r in res.table)
    fir = REGRESSORS["fir_ridge"](alpha=1e300)
    assert bool((ResponseReconstructor(9, fir).fit(u, z).map.coef_ == 0).all())


def test_all_zero_drives(data):
    u, z, uv, zv = data
    rig = _rig(flat=True)
    zero_u = torch.zeros_like(u)
    rec = ResponseReconstructor(8, Ridge(alpha=1e-2)).fit(zero_u, rig(zero_u))
    assert torch.equal(rec(zv), torch.zeros_like(uv))  # what the data say: no drive
    res = _search(rig, (zero_u, rig(zero_u)), (uv, zv))
    assert all(r["cost"] == pytest.approx(100.0, rel=1e-12) for r in res.table)
    # An all-zero validation drive has constant (zero) responses: nothing to score.
    with pytest.raises(ValueError, match=r"cost sensor\(s\) \['a', 'b'\] are constant"):
        _search(rig, (u, z), (torch.zeros_like(uv), rig(torch.zeros_like(uv))))
    out = evaluate(rig, rec, torch.zeros_like(uv), zv)
    assert math.isnan(out["input"]["u"]) and math.isfinite(out["output"]["a"])


def test_stride_longer_than_the_recording(data):
    u, z, uv, zv = data
    with pytest.raises(ValueError, match=r"stride=1000 is longer than the signal \(length=300"):
        ResponseReconstructor(8, Ridge(), stride=1000).fit(u, z)
    with pytest.raises(ValueError, match="stride=1000 is longer than the signal"):
        _search(_rig(flat=True), (u, z), (uv, zv), strides=[1000])


# --- 5. a Lightning map whose weights become NaN -----------------------------------------------


class _PoisonFromSecondEpoch(L.Callback):
    def on_train_epoch_start(self, trainer, pl_module):
        if trainer.current_epoch == 1:
            with torch.no_grad():
                for p in pl_module.map.parameters():
                    p.fill_(math.nan)


@pytest.fixture(scope="module")
def car_splits():
    from torchrr.lightning import simulate_split

    rig = QuarterCar(fs=FS)
    train = simulate_split(rig, {"kind": "aprbs", "duration": 4.0, "seed": 0})
    val = simulate_split(rig, {"kind": "aprbs", "duration": 3.0, "seed": 1})
    return rig, train[:2], val[:2]


def _car_dm(car_splits, **kw):
    from torchrr.lightning import WindowDataModule

    rig, train, val = car_splits
    return WindowDataModule(16, train=train, val=val, rig=rig, batch_size=64, **kw)


def _fast_trainer(tmp_path, **kw):
    opts = dict(
        accelerator="cpu",
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=tmp_path,
    )
    return L.Trainer(**{**opts, **kw})


def test_nan_weights_score_inf_and_the_best_checkpoint_survives(car_splits, tmp_path):
    from lightning.pytorch.callbacks import ModelCheckpoint

    from torchrr.lightning import ReconstructionModule

    model = ReconstructionModule(MLP(16, 2, 1, hidden=(8,)), 16, lr=1e-3)
    ckpt = ModelCheckpoint(dirpath=tmp_path, monitor="val_mffe", mode="min", save_top_k=1)
    callbacks = [ckpt, _PoisonFromSecondEpoch()]
    trainer = _fast_trainer(tmp_path, max_epochs=3, limit_train_batches=2, callbacks=callbacks)
    trainer.fit(model, _car_dm(car_splits))  # does not raise
    assert trainer.current_epoch == 3
    assert float(trainer.callback_metrics["val_mffe"]) == math.inf
    assert math.isfinite(float(ckpt.best_model_score)) and "epoch=0" in ckpt.best_model_path
    state = torch.load(ckpt.best_model_path, weights_only=True)["state_dict"]
    assert all(bool(torch.isfinite(v).all()) for v in state.values() if v.is_floating_point())


def test_nan_weights_give_a_nan_response_loss_and_cost_is_checked_at_setup(car_splits, tmp_path):
    from torchrr.lightning import ReconstructionModule
    from torchrr.models import TemporalConvMap

    dm = _car_dm(car_splits, segment=50, segment_hop=25)
    dm.setup("fit")
    model = ReconstructionModule(
        TemporalConvMap(16, 2, 1, channels=2, layers=1), 16, loss="response"
    )
    us, zs = ([r[None] for r in part] for part in dm.train_recordings)
    model.reconstructor.fit_scalers(us, zs)
    model._rig, model.z_scale_ = car_splits[0], dm.z_scale
    with torch.no_grad():
        for p in model.map.parameters():
            p.fill_(math.nan)
    assert math.isnan(float(model._response_loss(next(iter(dm.train_dataloader())))))
    bad_cost = ReconstructionModule(MLP(16, 2, 1, hidden=(4,)), 16, cost=[])
    with pytest.raises(ValueError, match="cost must name at least one sensor"):
        _fast_trainer(tmp_path, max_epochs=1).fit(bad_cost, _car_dm(car_splits))


# --- 6. no autograd graph in fitted buffers ----------------------------------------------------


@pytest.mark.parametrize("name", sorted(REGRESSORS))
def test_fitted_buffers_keep_no_graph(data, name):
    u, z = (x.clone().requires_grad_(True) for x in data[:2])
    size = 9
    fitted = [
        ResponseReconstructor(size, REGRESSORS[name]()).fit(u, z),
        ReconstructionPath(size, name).fit(u, z),
        Standardize().fit(z.mT),
    ]
    for module in fitted:
        buffers = dict(module.named_buffers())
        assert buffers
        for key, b in buffers.items():
            assert not b.requires_grad and b.grad_fn is None, f"{type(module).__name__}.{key}"
    # Forward stays differentiable with respect to the responses.
    assert fitted[0](z).grad_fn is not None


# --- 7. bounded RK4 substeps -------------------------------------------------------------------


def test_quarter_car_substeps_are_bounded():
    with pytest.raises(ValueError, match=r"substeps=1000000 at fs=100 Hz.*at most 10000 substeps"):
        QuarterCar(fs=100.0, substeps=10**6)
    with pytest.raises(ValueError, match=rf"substeps <= MAX_SUBSTEPS = {MAX_SUBSTEPS}"):
        QuarterCar(fs=1.0, substeps=MAX_SUBSTEPS + 1)
    assert QuarterCar(fs=100.0, substeps=int(MAX_STEP_RATE / 100.0)).substeps == 10_000
    assert QuarterCar(fs=2 * MAX_STEP_RATE).substeps == 1  # one step per sample is allowed


# --- determinism -------------------------------------------------------------------------------


def test_the_same_search_twice_gives_identical_tables(data):
    u, z, uv, zv = data
    runs = [_search(_rig(flat=True), (u, z), (uv, zv), alpha_grid="dissertation") for _ in range(2)]
    # Bitwise: floats compare with ==, and NaN (the constant sensor) matches NaN.
    assert _nan_as_text(runs[0].rows()) == _nan_as_text(runs[1].rows())


def _nan_as_text(rows):
    return [
        {k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
        for r in rows
    ]
