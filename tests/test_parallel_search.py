"""grid_search on executors: thread and process pools and a Dask cluster equal the serial run."""

from __future__ import annotations

import math
import os
import threading
import warnings
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import pytest
import torch
from conftest import smooth_noise

import torchrr.selection.cells as selection_cells
from torchrr._parallel import portable_error, recorded_warnings
from torchrr.nn import Ridge
from torchrr.rig import FunctionRig
from torchrr.selection import RigErrorWarning, grid_search

GRID = dict(window_sizes=[8, 12], regressors=("ridge", "pcr"), latent_grid=[2, 4, 8])


@pytest.fixture
def sets(mimo_rig):
    u_tr = smooth_noise(1, 2, 500, seed=3, cutoff=30)
    u_val = smooth_noise(1, 2, 200, seed=4, cutoff=15)
    return dict(train=(u_tr, mimo_rig(u_tr)), val=(u_val, mimo_rig(u_val)), verbose=False)


@pytest.fixture
def one_thread():
    """torch at one thread, as in the workers (its kernels round by thread count)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _same_search(got, ref) -> None:
    assert got.table == ref.table  # exact: every float of every row, in the same order
    assert got.best == ref.best
    want = ref.model.state_dict()
    assert all(torch.equal(v, want[k]) for k, v in got.model.state_dict().items())


class _Flaky:
    """A rig function (module level, so it pickles) whose ``at``-th call loses the link."""

    def __init__(self, rig, at: int) -> None:
        self.rig, self.at, self.calls = rig, at, 0

    def __call__(self, u):
        self.calls += 1
        if self.calls == self.at:
            raise OSError("controller connection lost")
        return self.rig(u)


class _Broken:
    """A rig function with a bug: it raises on every call."""

    def __call__(self, u):
        raise TypeError("unsupported operand type(s) for *: 'Tensor' and 'NoneType'")


def _wrap(fn, like) -> FunctionRig:
    return FunctionRig(fn, fs=like.fs, n_inputs=like.n_inputs, sensors=like.sensors)


def test_thread_pool_equals_serial(mimo_rig, sets):
    serial = grid_search(mimo_rig, **GRID, **sets)
    with ThreadPoolExecutor(2) as pool:
        threaded = grid_search(mimo_rig, executor=pool, **GRID, **sets)
    _same_search(threaded, serial)
    assert len(serial.table) == 2 * (30 + 3)


def test_process_pool_equals_serial(mimo_rig, sets, one_thread):
    serial = grid_search(mimo_rig, **GRID, **sets)
    with ProcessPoolExecutor(2) as pool:
        parallel = grid_search(mimo_rig, executor=pool, **GRID, **sets)
    _same_search(parallel, serial)


@pytest.fixture
def environ():
    """The process environment restored afterwards: a Dask nanny leaves its variables in it
    (``OMP_NUM_THREADS=1`` among them), which would reach later subprocesses."""
    saved = dict(os.environ)
    yield
    os.environ.clear()
    os.environ.update(saved)


def test_dask_local_cluster_equals_serial(mimo_rig, sets, one_thread, environ):
    distributed = pytest.importorskip("distributed")
    serial = grid_search(mimo_rig, **GRID, **sets)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_dask = grid_search(mimo_rig, executor=client.get_executor(), **GRID, **sets)
    _same_search(on_dask, serial)


def test_flaky_rig_in_a_process_pool_warns_here(mimo_rig, sets):
    kw = dict(window_sizes=[10], alpha_grid=[1e-3, 1e-2, 0.1, 1.0], rig_batch=1, refit=False)
    clean = grid_search(mimo_rig, **kw, **sets)
    flaky = _wrap(_Flaky(mimo_rig, at=3), mimo_rig)
    with (
        ProcessPoolExecutor(2) as pool,
        pytest.warns(RigErrorWarning, match=r"OSError: controller connection lost.*window 10"),
    ):
        result = grid_search(flaky, executor=pool, **kw, **sets)
    inf = [r for r in result.table if math.isinf(r["cost"])]
    assert len(inf) == 1 and inf[0]["value"] == 0.1
    assert inf[0]["rig_error"] == "OSError: controller connection lost"
    assert len(result.table) == len(clean.table) == 4


def test_broken_rig_stops_a_parallel_search(mimo_rig, sets):
    with ThreadPoolExecutor(2) as pool, pytest.raises(TypeError, match="unsupported") as info:
        grid_search(_wrap(_Broken(), mimo_rig), executor=pool, **GRID, **sets)
    assert "the rig itself fails" in "".join(getattr(info.value, "__notes__", []))


def test_unpicklable_rig_is_refused_with_advice(mimo_rig, sets):
    rig = _wrap(lambda u: mimo_rig(u), mimo_rig)
    with (
        ProcessPoolExecutor(1) as pool,
        pytest.raises(TypeError, match=r"rig \(FunctionRig\) cannot be pickled.*ThreadPool"),
    ):
        grid_search(rig, executor=pool, **GRID, **sets)
    ridge = Ridge()
    ridge.hook = lambda: None
    with (
        ProcessPoolExecutor(1) as pool,
        pytest.raises(TypeError, match=r"regressor Ridge \(Ridge\) cannot be pickled"),
    ):
        grid_search(mimo_rig, executor=pool, window_sizes=[8], regressors=[ridge], **sets)
    with ThreadPoolExecutor(1) as pool:  # threads share the rig: no pickling
        assert grid_search(rig, executor=pool, window_sizes=[8], refit=False, **sets).table
    with pytest.raises(TypeError, match="concurrent.futures.Executor"):
        grid_search(mimo_rig, executor="processes", window_sizes=[8], **sets)


def test_progress_reaches_the_total(mimo_rig, sets, monkeypatch):
    bars = []

    class Bar:
        def __init__(self, *args, total=None, **kwargs):
            self.total, self.n = total, 0
            bars.append(self)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def update(self, n=1):
            self.n += n

    monkeypatch.setattr(selection_cells, "tqdm", Bar)
    with ThreadPoolExecutor(2) as pool:
        grid_search(mimo_rig, executor=pool, refit=False, **{**GRID, **sets, "verbose": True})
    assert [(b.total, b.n) for b in bars] == [(4, 4)]


def test_each_thread_records_its_own_warnings():
    start = threading.Barrier(2)
    logs = {}

    def work(name):
        with recorded_warnings() as log:
            start.wait()
            for i in range(50):
                warnings.warn(f"{name} {i}", UserWarning, stacklevel=1)
        logs[name] = [text for _, text, _, _ in log]

    threads = [threading.Thread(target=work, args=(n,)) for n in ("a", "b")]
    with warnings.catch_warnings(record=True) as outside:
        warnings.simplefilter("always")
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert logs == {n: [f"{n} {i}" for i in range(50)] for n in ("a", "b")}
    assert outside == []


def test_an_exception_that_does_not_pickle_travels_as_its_type_and_text():
    err = OSError("controller connection lost")
    assert portable_error(err) is err and portable_error(None) is None
    bad = ConnectionError("drive refused")
    bad.retry = lambda: None  # its state does not pickle
    back = portable_error(bad)
    assert type(back) is RuntimeError and str(back) == "ConnectionError: drive refused"
