"""ResponseReconstructor and ReconstructionPath on MIMO and multi-recording data."""

from __future__ import annotations

import io

import pytest
import torch
import torch.nn.functional as F
from conftest import smooth_noise

from torchrr.functional import mffe
from torchrr.nn import PCR, Ridge
from torchrr.reconstruct import ReconstructionPath, ResponseReconstructor


@pytest.fixture
def mimo_data(mimo_rig):
    u = smooth_noise(2, 2, 600, seed=0, cutoff=25)
    z = mimo_rig(u)
    u_test = smooth_noise(1, 2, 400, seed=1, cutoff=20)
    return u, z, u_test, mimo_rig(u_test)


def test_mimo_reconstruction_reproduces_responses(mimo_rig, mimo_data):
    u, z, u_test, z_test = mimo_data
    rec = ResponseReconstructor(20, Ridge(alpha=1e-3)).fit(u, z)
    u_hat = rec(z_test)
    assert u_hat.shape == u_test.shape and u_hat.dtype == torch.float64
    # A linear rig with feed-through is invertible: the response error is small.
    assert mffe(z_test, mimo_rig(u_hat)).max() < 1.0
    assert (rec.drive_channels, rec.response_channels) == (2, 3)


def test_state_dict_round_trip_is_exact(mimo_data):
    u, z, _, z_test = mimo_data
    rec = ResponseReconstructor(16, PCR(10), stride=2, merge="ada").fit(u, z)
    buf = io.BytesIO()
    torch.save(rec.state_dict(), buf)
    buf.seek(0)
    fresh = ResponseReconstructor(16, PCR(10), stride=2, merge="ada")
    fresh.load_state_dict(torch.load(buf, weights_only=True))
    assert torch.equal(fresh(z_test), rec(z_test))


def test_windows_never_straddle_recordings(mimo_data):
    u, z, _, _ = mimo_data
    size = 10
    rec = ResponseReconstructor(size, Ridge(alpha=0.1)).fit([u[:1], u[1:]], [z[:1], z[1:]])
    # Reference: windows of each recording, stacked (no window across the junction).
    x_view = z.reshape(2, 3, -1, 1)
    X = F.unfold(x_view, (size, 1)).transpose(1, 2).reshape(-1, 3 * size)
    torch.testing.assert_close(rec.x_scaler.mean_, X.mean(0))
    joined = ResponseReconstructor(size, Ridge(alpha=0.1)).fit(
        torch.cat([u[0], u[1]], -1)[None], torch.cat([z[0], z[1]], -1)[None]
    )
    assert not torch.allclose(joined.x_scaler.mean_, rec.x_scaler.mean_)


def test_recordings_of_different_lengths(mimo_data):
    u, z, _, z_test = mimo_data
    rec = ResponseReconstructor(12, Ridge(alpha=0.1))
    rec.fit([u[:1, :, :500], u[1:]], [z[:1, :, :500], z[1:]])
    assert rec(z_test).shape == (1, 2, z_test.shape[-1])


@pytest.mark.parametrize("merge", ["ada", "average", "middle", "none"])
@pytest.mark.parametrize("regressor,grid", [("pcr", [1, 5, 20]), ("ridge", [1e-3, 0.1, 3.0])])
def test_path_equals_separate_fits(mimo_data, merge, regressor, grid):
    u, z, _, z_test = mimo_data
    size = 12
    stride = 3 if merge != "none" else None
    path = ReconstructionPath(size, regressor, stride=stride, merge=merge).fit(u, z)
    drives = path.reconstruct_path(z_test, grid)
    assert drives.shape == (len(grid), 1, 2, z_test.shape[-1])
    cls = {"pcr": PCR, "ridge": Ridge}[regressor]
    key = cls.regularisation
    for g, value in enumerate(grid):
        separate = ResponseReconstructor(size, cls(value), stride=stride, merge=merge)
        expected = separate.fit(u, z)(z_test)
        torch.testing.assert_close(drives[g], expected, rtol=1e-8, atol=1e-10)
        assert key in ("n_components", "alpha")
        torch.testing.assert_close(path.reconstructor(value)(z_test), expected)


@pytest.mark.parametrize("merge,stride", [("ada", 15), ("ada", 5), ("middle", 5), ("last", 1)])
def test_edge_fill_path_equals_separate_fits(mimo_data, merge, stride):
    import torchrr.functional as Fn

    u, z, _, z_test = mimo_data
    m = 12 + 15 * ((z_test.shape[-1] - 14) // 15) + 2
    z_test = z_test[..., :m]  # strides 5 and 15 leave a 2-sample tail that no window covers
    grid = [1e-3, 0.1, 3.0]
    path = ReconstructionPath(12, "ridge", stride=stride, merge=merge, fill="edge").fit(u, z)
    drives = path.reconstruct_path(z_test, grid)
    for g, alpha in enumerate(grid):
        separate = ResponseReconstructor(12, Ridge(alpha), stride=stride, merge=merge, fill="edge")
        separate.fit(u, z)
        expected = Fn.merge(
            separate.predict_windows(z_test), separate.spec, channels=2, length=z_test.shape[-1]
        )
        torch.testing.assert_close(drives[g], expected, rtol=1e-8, atol=1e-10)
        torch.testing.assert_close(separate(z_test), expected, rtol=1e-10, atol=1e-12)
    # Nothing is left at a constant: every sample of a drive is some window's prediction.
    zeroed = ReconstructionPath(12, "ridge", stride=stride, merge=merge).fit(u, z)
    uncovered = ~Fn.coverage(merge, size=12, stride=stride, length=z_test.shape[-1])
    assert bool(uncovered.any())
    assert bool((zeroed.reconstruct_path(z_test, grid)[..., uncovered] == 0).all())
    assert bool((drives[..., uncovered] != 0).all())


def test_bad_input_messages(mimo_data):
    u, z, _, _ = mimo_data
    rec = ResponseReconstructor(12, Ridge(alpha=0.1))
    with pytest.raises(ValueError, match="same instants"):
        rec.fit(u[..., :-1], z)
    with pytest.raises(ValueError, match="fewer than the window size"):
        ResponseReconstructor(1000, Ridge(alpha=0.1)).fit(u, z)
    with pytest.raises(ValueError, match="3-D"):
        rec.fit(u[0], z[0])
    with pytest.raises(ValueError, match="stride == window_size"):
        ResponseReconstructor(12, Ridge(alpha=0.1), stride=3, merge="none")
    with pytest.raises(ValueError, match="valid names"):
        ResponseReconstructor(12, Ridge(alpha=0.1), merge="mean")
    with pytest.raises(RuntimeError, match="fit"):
        rec(z)


@pytest.mark.parametrize("name", ["fir_ridge", "fir_triangular", "fir_difference_triangular"])
def test_fir_path_equals_separate_fits(mimo_data, name):
    from torchrr.nn import REGRESSORS

    u, z, _, z_test = mimo_data
    size, grid = 15, [1e-3, 0.5]
    path = ReconstructionPath(size, name).fit(u, z)
    assert path.spec.merge == "centre"
    drives = path.reconstruct_path(z_test, grid)
    for g, alpha in enumerate(grid):
        rec = ResponseReconstructor(size, REGRESSORS[name](alpha))
        expected = rec.fit(u, z)(z_test)
        torch.testing.assert_close(drives[g], expected, rtol=1e-8, atol=1e-10)
        # Centre predictions cover all but the first and last half windows.
        assert torch.all(expected[..., : size // 2] == 0)


def test_fir_learns_the_channel_count_in_fit(mimo_data):
    from torchrr.nn import FIR, FIRTriangular
    from torchrr.nn.regressors import fir_penalty

    u, z, _, _ = mimo_data
    rec = ResponseReconstructor(15, FIRTriangular(0.1)).fit(u, z)
    # The standardized windows with their lag axis apart: the penalty acts per channel.
    X, Y = rec.training_windows(u, z)
    Xs, Ys = rec.x_scaler(X), rec.y_scaler(Y)
    M = fir_penalty("triangular", 15, channels=3)
    coef = torch.linalg.solve(Xs.mT @ Xs + 0.1**2 * M, Xs.mT @ Ys)
    torch.testing.assert_close(rec.map.coef_, coef, rtol=1e-8, atol=1e-10)
    # A 2-D X is one channel: the triangular penalty then spans all 45 columns as one block.
    single = FIR(0.1, "triangular").fit(Xs, Ys)
    per_channel = FIR(0.1, "triangular").fit(Xs.reshape(-1, 3, 15), Ys)
    assert not torch.allclose(single.coef_, per_channel.coef_)


def test_path_fill_and_state_dict_round_trip(mimo_data):
    u, z, _, z_test = mimo_data
    # Stride 7 leaves an uncovered tail, which both routes must fill alike.
    path = ReconstructionPath(12, "ridge", stride=7, fill=5.0).fit(u, z)
    drives = path.reconstruct_path(z_test, [0.01, 1.0])
    torch.testing.assert_close(drives[1], path.reconstructor(1.0)(z_test))
    assert torch.all(drives[..., -1] == 5.0)
    buf = io.BytesIO()
    torch.save(path.state_dict(), buf)
    buf.seek(0)
    fresh = ReconstructionPath(12, "ridge", stride=7, fill=5.0)
    fresh.load_state_dict(torch.load(buf, weights_only=True))
    torch.testing.assert_close(fresh.reconstruct_path(z_test, [0.01, 1.0]), drives)


def test_recordings_must_share_dtype(mimo_data):
    u, z, _, _ = mimo_data
    rec = ResponseReconstructor(12, Ridge(alpha=0.1))
    with pytest.raises(TypeError, match="dtype"):
        rec.fit([u[:1], u[1:].float()], [z[:1], z[1:].float()])
    with pytest.raises(TypeError, match="fill"):
        ResponseReconstructor(12, Ridge(alpha=0.1), fill=[3.0])
    with pytest.raises(ValueError, match="fill must be a real number or 'edge'"):
        ResponseReconstructor(12, Ridge(alpha=0.1), fill="3")


def test_nonoverlapping_windows_need_the_cars_states_beyond_sbtrs_cap():
    """A window of the linear car's displacements also carries the car's four states at its
    start: the response windows have rank s + 4, PCR with all of them inverts the car exactly,
    and SBTR (L_x = L_y, capped at the drive windows' rank s) cannot (docs/results.md,
    Tables 5.3-5.4)."""
    from torchrr.nn import SBTR
    from torchrr.rig import QuarterCar, QuarterCarParams
    from torchrr.signals import aprbs

    fs, size = 50.0, 17
    rig = QuarterCar(QuarterCarParams().linear(), sensors=("sprung_disp", "unsprung_disp"), fs=fs)
    u = aprbs(26.3, fs, antialias=True, seed=0)
    u_test = aprbs(15.9, fs, antialias=True, seed=1)
    z, z_test = rig(u), rig(u_test)
    pcr = ReconstructionPath(size, PCR(), merge="none").fit(u, z)
    sbtr = ReconstructionPath(size, SBTR(), merge="none").fit(u, z)
    assert (pcr.max_components, sbtr.max_components) == (size + 4, size)
    covered = torch.arange(u_test.shape[-1]) < (u_test.shape[-1] // size) * size
    exact = mffe(z_test, rig(pcr.reconstructor(size + 4)(z_test)), covered)
    capped = mffe(z_test, rig(sbtr.reconstructor(size)(z_test)), covered)
    assert exact.max() < 1e-6
    assert capped.min() > 1e4 * exact.max()


@pytest.mark.parametrize(
    "merge,stride,length,scores_route",
    [
        ("middle", 1, 600, False),  # one kept column per channel: its maps filter the signal
        ("average", 1, 600, False),
        ("sigmoid", 4, 600, True),  # 8 of 12 columns: the window scores once, then each value
        ("first", 5, 600, True),
        ("none", None, 60, True),
    ],
)
@pytest.mark.parametrize("fill", [0.0, "edge"])
def test_block_merges_predict_only_kept_columns(
    mimo_data, monkeypatch, merge, stride, length, scores_route, fill
):
    import torchrr.functional as Fn
    import torchrr.reconstruct as recmod

    u, z, _, z_test = mimo_data
    u, z, size = u[..., :length], z[..., :length], 12
    path = ReconstructionPath(size, "pcr", stride=stride, merge=merge, fill=fill).fit(u, z)
    grid = path.default_grid()
    X = path.x_scaler(Fn.unfold(z_test, size, path.spec.stride))
    windows = path.y_scaler.inverse(path.path.predict(X, grid))
    G, B, n, r = windows.shape
    kw = {"channels": 2, "length": z_test.shape[-1]}
    expected = Fn.merge(windows.reshape(G * B, n, r), path.spec, **kw).reshape(G, B, 2, -1)

    def no_window_matrix(*args, **kwargs):
        raise AssertionError("the block route formed the window matrix")

    calls = []

    def recording_scores(z, weights, **kwargs):
        calls.append(weights is path.path.weights_)
        return Fn.window_scores(z, weights, **kwargs)

    monkeypatch.setattr(recmod, "unfold", no_window_matrix)
    monkeypatch.setattr(recmod, "window_scores", recording_scores)
    drives = path.reconstruct_path(z_test, grid)
    torch.testing.assert_close(drives, expected, rtol=1e-10, atol=1e-12)
    assert calls == [scores_route] * len(calls) and calls  # W itself, or the kept maps


@pytest.mark.parametrize(
    "merge,stride", [("middle", 1), ("average", 1), ("sigmoid", 4), ("last", 3), ("none", None)]
)
@pytest.mark.parametrize("fill", [0.0, "edge"])
def test_linear_block_merge_forward_reads_only_kept_columns(
    mimo_data, monkeypatch, merge, stride, fill
):
    import torchrr.functional as Fn
    import torchrr.reconstruct as recmod

    u, z, _, z_test = mimo_data
    kw = {"stride": stride, "merge": merge, "fill": fill}
    rec = ResponseReconstructor(12, Ridge(alpha=1e-2), **kw).fit(u, z)
    windows = rec.predict_windows(z_test)  # whole windows, then the merge: the reference
    expected = Fn.merge(windows, rec.spec, channels=2, length=z_test.shape[-1])

    def no_window_matrix(*args, **kwargs):
        raise AssertionError("the linear block route formed the window matrix")

    monkeypatch.setattr(recmod, "unfold", no_window_matrix)
    torch.testing.assert_close(rec(z_test), expected, rtol=1e-10, atol=1e-12)
    lo, _ = Fn.block_columns(rec.spec.merge, 12, rec.spec.stride)
    if fill == "edge" and lo > 0:  # the outermost windows are predicted whole
        rec.map.coef_[0, 0] = float("nan")
        assert bool(rec(z_test).isnan().all())
        rec.map.coef_[0, 0] = 0.0
    rec.map.coef_[0, lo] = float("nan")  # a kept column: the recording's drive is all NaN
    assert bool(rec(z_test).isnan().all())
