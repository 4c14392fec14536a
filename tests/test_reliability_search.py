"""Rig faults during a search: divergence, error_score, upfront grid checks, a safe refit."""

from __future__ import annotations

import math
import warnings

import pytest
import torch
from conftest import smooth_noise

from torchrr.nn import PCR, Ridge
from torchrr.nn.regressors import LatentRankError
from torchrr.reconstruct import ReconstructionPath, ResponseReconstructor
from torchrr.rig import FunctionRig, LinearRig, QuarterCar, QuarterCarParams, RigDivergedError
from torchrr.scoring import evaluate, score_drives, simulate
from torchrr.selection import (
    RefitRankWarning,
    RigErrorWarning,
    SkippedCellsWarning,
    grid_search,
    refit_best,
)

SEARCH = dict(window_sizes=[10], regressors=("ridge",), alpha_grid=[1e-3, 1e-2, 0.1, 1.0])


@pytest.fixture
def sets(mimo_rig):
    u_tr = smooth_noise(1, 2, 700, seed=3, cutoff=30)
    u_val = smooth_noise(1, 2, 300, seed=4, cutoff=15)
    return (u_tr, mimo_rig(u_tr)), (u_val, mimo_rig(u_val))


def _wrap(fn, like) -> FunctionRig:
    return FunctionRig(fn, fs=like.fs, n_inputs=like.n_inputs, sensors=like.sensors)


def _lost_connection(at: int):
    """A fault of one call, the ``at``-th: a lost controller connection."""

    def fail(call, u):
        if call == at:
            raise OSError("controller connection lost")

    return fail


class _Calls:
    """A rig function that counts its calls and fails where told to."""

    def __init__(self, rig, fail=lambda call, u: None) -> None:
        self.rig, self.fail, self.calls = rig, fail, 0

    def __call__(self, u):
        self.calls += 1
        self.fail(self.calls, u)
        return self.rig(u)


# ---------------------------------------------------------------- divergence scores inf
def test_library_rigs_raise_rig_diverged_error():
    assert issubclass(RigDivergedError, RuntimeError)
    with pytest.warns(RuntimeWarning):
        soft = QuarterCarParams(cubic_stiffness=-1e7)
    u = torch.full((1, 1, 400), 0.1, dtype=torch.float64)
    u[..., 0] = 0.0
    with pytest.raises(RigDivergedError, match=r"non-finite at sample \d+"):
        QuarterCar(soft, fs=200.0, substeps=1)(u)
    # A finite drive whose response overflows the dtype (steady-state gain 1e10).
    rig = LinearRig([[-1.0]], [[1.0]], [[1e10]], fs=100.0)
    with pytest.raises(RigDivergedError, match="LinearRig response became non-finite"):
        rig(torch.full((1, 1, 1000), 1e300, dtype=torch.float64))


def test_diverged_drive_scores_inf_and_spares_its_neighbours(mimo_rig, sets):
    _, (u, z) = sets

    def fragile(v):
        if v.abs().max() > 10 * u.abs().max():
            raise RigDivergedError("beyond the stroke")
        return mimo_rig(v)

    calls = _Calls(fragile)
    rig = _wrap(calls, mimo_rig)
    u_hat = torch.stack([u, 100 * u, u.clone().fill_(math.nan), 0.5 * u])  # (G=4, B=1, q, m)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, out, z_hat = score_drives(rig, u_hat, u, z)
    assert torch.isinf(out[1]).all() and torch.isinf(out[2]).all()
    assert torch.isfinite(out[[0, 3]]).all() and float(out[0].max()) < 1e-8
    assert torch.isnan(z_hat[1]).all() and torch.isnan(z_hat[2]).all()
    # One batch call, then one call per finite drive; the NaN drive never reached the rig.
    assert calls.calls == 1 + 3
    # A rig returning non-finite responses diverged as well; a single evaluation scores inf.
    nan_rig = _wrap(lambda v: torch.full_like(mimo_rig(v), math.nan), mimo_rig)
    model = ResponseReconstructor(10, Ridge(0.1)).fit(*sets[0])
    assert all(math.isinf(v) for v in evaluate(nan_rig, model, u, z)["output"].values())


def test_search_on_diverging_rig(mimo_rig, sets):
    train, val = sets

    def unstable_at(call, u):
        if call in (2, 4):
            raise RigDivergedError("beyond the stroke")

    rig = _wrap(_Calls(mimo_rig, unstable_at), mimo_rig)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RigErrorWarning)
        result = grid_search(
            rig, train=train, val=val, verbose=False, refit=False, rig_batch=1, **SEARCH
        )
    costs = [r["cost"] for r in result.table]
    assert [math.isinf(c) for c in costs] == [False, True, False, True]
    assert all(r["rig_error"] is None for r in result.table)

    def unstable(v):
        raise RigDivergedError("unstable")

    always = _wrap(unstable, mimo_rig)
    with pytest.raises(RuntimeError, match="Every candidate's validation drive made the rig"):
        grid_search(always, train=train, val=val, verbose=False, **SEARCH)


# ------------------------------------------------------------------------ error_score
def test_flaky_rig_leaves_a_complete_table_with_one_inf_cell(mimo_rig, sets):
    train, val = sets
    kw = dict(train=train, val=val, verbose=False, refit=False, **SEARCH)
    clean = grid_search(mimo_rig, rig_batch=1, **kw)
    flaky = _wrap(_Calls(mimo_rig, _lost_connection(3)), mimo_rig)
    with pytest.warns(RigErrorWarning, match=r"OSError: controller connection lost.*window 10"):
        result = grid_search(flaky, rig_batch=1, **kw)
    assert len(result.table) == len(clean.table) == 4
    inf = [r for r in result.table if math.isinf(r["cost"])]
    assert len(inf) == 1 and inf[0]["value"] == 0.1
    assert all(math.isinf(v) for v in inf[0]["val_mffe"].values())
    for got, ref in zip(result.table, clean.table, strict=True):
        assert got is inf[0] or got["cost"] == ref["cost"]
    assert inf[0]["rig_error"] == "OSError: controller connection lost"
    assert sum(r["rig_error"] is not None for r in result.table) == 1
    assert "rig_error" in result.to_csv().splitlines()[0]
    # In a batch, the retry one drive at a time recovers a fault that does not repeat.
    flaky = _wrap(_Calls(mimo_rig, _lost_connection(2)), mimo_rig)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RigErrorWarning)
        batched = grid_search(flaky, rig_batch=2, **kw)
    assert [r["cost"] for r in batched.table] == pytest.approx(
        [r["cost"] for r in clean.table], rel=1e-9
    )


def test_error_score_raise_and_numeric(mimo_rig, sets):
    train, val = sets
    kw = dict(train=train, val=val, verbose=False, refit=False, rig_batch=1, **SEARCH)
    flaky = _wrap(_Calls(mimo_rig, _lost_connection(2)), mimo_rig)
    with pytest.raises(OSError, match="controller connection lost"):
        grid_search(flaky, error_score="raise", **kw)
    flaky = _wrap(_Calls(mimo_rig, _lost_connection(2)), mimo_rig)
    with pytest.warns(RigErrorWarning, match="scores 1000.0"):
        result = grid_search(flaky, error_score=1e3, **kw)
    assert sorted(r["cost"] for r in result.table)[-1] == 1e3
    with pytest.raises(ValueError, match="not NaN"):
        grid_search(mimo_rig, error_score=math.nan, **kw)
    with pytest.raises(TypeError, match="error_score must be 'raise' or a number"):
        grid_search(mimo_rig, error_score="ignore", **kw)


def test_buggy_rig_stops_the_search_with_its_own_exception(mimo_rig, sets):
    train, val = sets

    def bug(call, u):
        raise TypeError("unsupported operand type(s) for *: 'Tensor' and 'NoneType'")

    calls = _Calls(mimo_rig, bug)
    kw = dict(train=train, val=val, regressors=("ridge", "pcr"), verbose=False)
    with pytest.raises(TypeError, match="unsupported operand") as info:
        grid_search(_wrap(calls, mimo_rig), window_sizes=[10, 20], **kw)
    assert "diverge" not in str(info.value)
    assert "the rig itself fails" in "".join(getattr(info.value, "__notes__", []))
    # Stopped after the first candidate's 30 drives (2 batch calls, 30 single retries).
    assert calls.calls == 32
    # A single evaluation never hides a rig fault.
    model = ResponseReconstructor(10, Ridge(0.1)).fit(*train)
    with pytest.raises(TypeError, match="unsupported operand"):
        evaluate(_wrap(_Calls(mimo_rig, bug), mimo_rig), model, *val)
    with pytest.raises(TypeError, match="unsupported operand"):
        simulate(_wrap(_Calls(mimo_rig, bug), mimo_rig), val[0])


def test_all_inf_table_names_the_rig_errors(mimo_rig, sets):
    train, val = sets

    def broken(call, u):  # the batch call faults, the first drive diverges, the rest fault
        if call == 2:
            raise RigDivergedError("beyond the stroke")
        raise OSError("controller connection lost")

    rig = _wrap(_Calls(mimo_rig, broken), mimo_rig)
    with (
        pytest.warns(RigErrorWarning),
        pytest.raises(RuntimeError, match="rig raised on 3") as info,
    ):
        grid_search(rig, train=train, val=val, verbose=False, **SEARCH)
    assert "OSError: controller connection lost" in str(info.value)


# ------------------------------------------------------- invalid grids found before fitting
@pytest.fixture
def no_fit(monkeypatch):
    """Any fit or decomposition fails the test: the checks must come first."""

    class Fitted(Exception):
        pass

    def boom(*args, **kwargs):
        raise Fitted

    monkeypatch.setattr(ReconstructionPath, "fit", boom)
    monkeypatch.setattr(ResponseReconstructor, "fit", boom)
    return Fitted


def test_invalid_grids_are_refused_before_the_first_fit(mimo_rig, sets, no_fit):
    train, val = sets
    kw = dict(train=train, val=val, verbose=False)
    # The second window size cannot use the second stride with a block merge.
    with pytest.raises(ValueError, match=r"stride <= size, got stride=8 > size=4"):
        grid_search(mimo_rig, window_sizes=[10, 4], strides=(1, 8), merges=("first",), **kw)
    with pytest.raises(TypeError, match="latent_grid value must be an integer"):
        grid_search(mimo_rig, window_sizes=[10, 20], regressors=("pcr",), latent_grid=["3"], **kw)
    with pytest.raises(TypeError, match="alpha_grid value must be a real number"):
        grid_search(mimo_rig, window_sizes=[10], alpha_grid=[0.1, None], **kw)
    with pytest.raises(TypeError, match="must be a sequence of values or 'eq5.1'"):
        grid_search(mimo_rig, window_sizes=[10], regressors=("pcr",), latent_grid=5, **kw)
    # Above o*s = 30 and 60 columns: no cell of any window exists.
    with pytest.warns(SkippedCellsWarning), pytest.raises(ValueError, match="No grid cell can"):
        grid_search(mimo_rig, window_sizes=[10, 20], regressors=("pcr",), latent_grid=[61], **kw)
    short = ([train[0][..., :50], train[0]], [train[1][..., :50], train[1]])
    with pytest.raises(ValueError, match="Training recording 0 has 50 samples"):
        grid_search(mimo_rig, train=short, val=val, window_sizes=[10, 60], verbose=False)


def test_latent_values_above_the_window_bound_are_skipped_upfront(mimo_rig, sets, no_fit):
    train, val = sets
    kw = dict(train=train, val=val, regressors=("pcr",), verbose=False)
    # Window 4 has o*s = 12 columns; stride 100 leaves 7 training windows of size 10.
    with pytest.warns(SkippedCellsWarning, match=r"\[20\] exceed the 12 windows or columns"):
        with pytest.raises(no_fit):
            grid_search(mimo_rig, window_sizes=[10, 4], latent_grid=[5, 20], **kw)
    with pytest.warns(SkippedCellsWarning, match=r"\[8\] exceed the 7 windows or columns"):
        with pytest.raises(no_fit):
            grid_search(mimo_rig, window_sizes=[10], strides=(100,), latent_grid=[5, 8], **kw)


def test_regressor_without_path_skips_values_above_rank(mimo_rig, sets):
    class NoPathPCR(PCR):
        path = None  # fitted once per value

    train, val = sets
    twin = _wrap(lambda u: mimo_rig(u)[:, [1, 1, 2]], mimo_rig)  # two equal sensors
    train = (train[0], twin(train[0]))
    val = (val[0], twin(val[0]))
    kw = dict(train=train, val=val, window_sizes=[10], regressors=(NoPathPCR(),), verbose=False)
    with pytest.raises(ValueError, match="NoPathPCR has no path.*give the values"):
        grid_search(twin, **kw)
    # rank X <= 20 < 25 <= o*s = 30: only the fit knows; the cell is skipped, not an error.
    with pytest.warns(SkippedCellsWarning, match=r"\[25\] exceed the 20 latent variables"):
        result = grid_search(twin, latent_grid=[3, 25], refit=False, **kw)
    assert [r["value"] for r in result.table] == [3]


# ----------------------------------------------------- the refit after a successful search
def _collinear_sets():
    """Two sensors equal up to 7e-13 relative: rank 2 on 1000 windows, 1 on 4000."""
    rig = FunctionRig(
        lambda u: torch.cat([u, u + 7e-13 * u**2], 1), fs=100.0, n_inputs=1, sensors=("a", "b")
    )
    u_tr = smooth_noise(1, 1, 1000, seed=3, cutoff=30)
    u_val = smooth_noise(1, 1, 3000, seed=4, cutoff=30)
    return rig, (u_tr, rig(u_tr)), (u_val, rig(u_val))


def test_refit_clamps_a_latent_count_above_the_refit_rank():
    rig, train, val = _collinear_sets()
    u_all, z_all = [train[0], val[0]], [train[1], val[1]]
    # The failure: L = 2 is the training rank, but not the rank of the refit data.
    assert ReconstructionPath(1, "pcr").fit(*train).max_components == 2
    with pytest.raises(LatentRankError, match="n_components=2 exceeds"):
        ResponseReconstructor(1, PCR(2)).fit(u_all, z_all)
    with pytest.warns(RefitRankWarning, match="n_components=2 exceeds the 1 latent"):
        result = grid_search(
            rig,
            train=train,
            val=val,
            window_sizes=[1],
            regressors=("pcr",),
            latent_grid=[2],
            verbose=False,
        )
    assert result.best["value"] == 2 and result.model.map.n_components == 1
    assert math.isfinite(max(evaluate(rig, result.model, *val)["output"].values()))
    best = {"window_size": 1, "stride": 1, "merge": "ada"}
    with pytest.warns(RefitRankWarning):
        model = refit_best(
            {**best, "regularisation": "n_components", "value": 2},
            "pcr",
            u_all,
            z_all,
            fs_rig=rig.fs,
        )
    assert model.map.n_components == 1


# ------------------------------------------------------------------------ Lightning
def test_lightning_validation_of_a_diverging_candidate_logs_inf(mimo_rig, sets):
    import lightning as L

    from torchrr.lightning import ReconstructionModule, WindowDataModule

    def diverge(u):
        raise RigDivergedError("unstable")

    rig = _wrap(diverge, mimo_rig)
    dm = WindowDataModule(10, train=sets[0], val=sets[1], rig=rig)
    model = ReconstructionModule(Ridge(1.0), 10)
    trainer = L.Trainer(
        accelerator="cpu",
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        enable_checkpointing=False,
        max_epochs=1,
        limit_train_batches=1,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # closed-form map: no optimizer steps
        trainer.fit(model, dm)
    assert math.isinf(float(trainer.callback_metrics["val_mffe"]))
    assert math.isinf(float(trainer.callback_metrics["val_mffe/disp1"]))
    # A rig fault is not a score: the validation stops with the rig's exception.
    lost = _wrap(_Calls(mimo_rig, _lost_connection(1)), mimo_rig)
    with pytest.raises(OSError, match="controller connection lost"):
        trainer.validate(model, WindowDataModule(10, train=sets[0], val=sets[1], rig=lost))


STUDY = """
name: groups
rig: {fs: 40.0, linear: true}
sensors: [sprung_acc, spring_defl]
signals:
  dead_time: 0.5
  train: {duration: 5.0}
  val: {duration: 3.0}
  test: {duration: 2.5, band: [0.01, 2.0]}
grid:
  window_lengths: [0.4, 0.2]
  latent_grid: [20]
  regressors: [pcr]
cases:
  - {name: Overlaps, grid: {merges: [ada], overlaps: [0.5]}}
"""


def test_study_checks_every_window_group_before_the_first_fit(tmp_path, no_fit):
    from torchrr.experiments import load_config
    from torchrr.experiments.runner import run_case

    path = tmp_path / "study.yaml"
    path.write_text(STUDY)
    run = load_config(path)["runs"]["Overlaps"]
    # One search per window length: 16 samples (32 columns) can take L = 20, but the
    # second group, 8 samples (16 columns), has no cell at all.
    with pytest.raises(ValueError, match="No grid cell can be evaluated"):
        run_case(run)
