"""Iterative drive correction and refinement on small linear rigs."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.conftest import smooth_noise
from torchrr import ResponseReconstructor
from torchrr.functional import mffe
from torchrr.iterate import correction_window, iterate
from torchrr.limits import DriveLimitError, DriveLimits, drive_levels
from torchrr.nn import Ridge
from torchrr.refine import refine
from torchrr.rig import FunctionRig, QuarterCar, QuarterCarParams
from torchrr.signals import add_noise, aprbs, pad


class RecordingRig(torch.nn.Module):
    """Wraps a rig, records every drive it receives, asserts each is within the limits."""

    def __init__(self, rig, limits=None):
        super().__init__()
        self.rig, self.limits, self.drives = rig, limits, []
        self.fs, self.n_inputs, self.sensors = rig.fs, rig.n_inputs, rig.sensors
        self.differentiable = getattr(rig, "differentiable", False)

    def forward(self, u):
        if self.limits is not None:
            levels = drive_levels(u.detach(), self.fs)
            for name in ("displacement", "velocity", "acceleration", "rms"):
                bound = getattr(self.limits, name)
                if bound is not None:
                    assert bool((levels[name] <= torch.tensor(bound, dtype=u.dtype)).all()), name
        self.drives.append(u.detach().clone())
        return self.rig(u)


@pytest.fixture(scope="module")
def car():
    """A linear quarter car at 50 Hz, a reconstructor and a road-like target with dead time."""
    rig = QuarterCar(QuarterCarParams().linear(), fs=50.0)
    u_tr, _ = pad(aprbs(30.0, 50.0, seed=0), 1.0, 50.0)
    rec = ResponseReconstructor(100, Ridge(alpha=1e-6)).fit(u_tr, rig(u_tr))
    u = torch.zeros(1, 1, 400, dtype=torch.float64)
    u[..., 50:350] = 0.04 * smooth_noise(1, 1, 300, seed=5, cutoff=25)
    u[..., 50:350] *= torch.hann_window(300, dtype=torch.float64)
    mask = torch.zeros(400, dtype=torch.bool)
    mask[50:350] = True
    return rig, rec, rig(u), u, mask


def test_first_step_is_the_difference_of_reconstructions(mimo_rig):
    u = smooth_noise(2, 2, 400, seed=1)
    rec = ResponseReconstructor(12, Ridge(alpha=1e-2)).fit(u, mimo_rig(u))
    target = mimo_rig(smooth_noise(1, 2, 300, seed=7))
    res = iterate(mimo_rig, rec, target, gain=[0.8, 0.5], max_iter=1, target_mffe=0.0)
    with torch.no_grad():
        u0 = rec(target)
        expected = u0 + torch.tensor([0.8, 0.5], dtype=torch.float64)[None, :, None] * (
            rec(target) - rec(mimo_rig(u0))
        )
    torch.testing.assert_close(res.history[1].drive, expected)
    assert res.history[1].gain == (0.8, 0.5)


def test_second_inverse_is_used_for_the_correction(mimo_rig):
    u = smooth_noise(2, 2, 400, seed=1)
    z = mimo_rig(u)
    rec = ResponseReconstructor(12, Ridge(alpha=1e-2)).fit(u, z)
    other = ResponseReconstructor(20, Ridge(alpha=1e-4)).fit(u, z)
    target = mimo_rig(smooth_noise(1, 2, 300, seed=7))
    res = iterate(mimo_rig, rec, target, inverse=other, max_iter=1, target_mffe=0.0)
    with torch.no_grad():
        u0 = rec(target)
        expected = u0 + other(target) - other(mimo_rig(u0))
    torch.testing.assert_close(res.history[1].drive, expected)


def test_converges_on_the_car_and_scores_independently(car):
    rig, rec, z, _, mask = car
    res = iterate(rig, rec, z, mask=mask, target_mffe=0.6, max_iter=8)
    scores = [r.score for r in res.history.records]
    assert res.reason == "target" and res.score <= 0.6 < scores[0]
    assert scores == sorted(scores, reverse=True)
    # The reported errors are the MFFE of the returned drive's response, recomputed.
    err = mffe(z, rig(res.drive), mask)[0]
    assert res.mffe["spring_defl"] == pytest.approx(float(err[1]))
    assert res.history.errors().shape == (len(res.history), 2)


def test_too_high_gain_is_detected_and_reduced(car):
    rig, rec, z, _, mask = car
    res = iterate(rig, rec, z, mask=mask, gain=3.0, target_mffe=0.0, max_iter=6)
    events = [r.event for r in res.history.records]
    assert "rise" in events
    k = events.index("rise")
    assert res.history[k + 1].gain[0] == pytest.approx(1.5)
    assert res.score <= res.history[0].score


def test_limits_are_never_exceeded_and_recorded(car):
    rig, rec, z, u, mask = car
    peak = float(u.abs().max())
    limits = DriveLimits(displacement=0.8 * peak, velocity=5.0, policy="clip")
    guarded = RecordingRig(rig, limits)
    res = iterate(guarded, rec, z, mask=mask, limits=limits, target_mffe=0.0, max_iter=5)
    assert len(guarded.drives) == res.n_played >= 2
    assert res.history.limited_iterations()
    assert res.history[res.history.limited_iterations()[0]].limits.status in ("clipped", "scaled")
    assert float(res.drive.abs().max()) <= 0.8 * peak


def test_refused_start_raises(car):
    rig, rec, z, u, mask = car
    limits = DriveLimits(displacement=0.5 * float(u.abs().max()), policy="refuse")
    guarded = RecordingRig(rig, limits)
    with pytest.raises(DriveLimitError, match="starting drive cannot be played"):
        iterate(guarded, rec, z, mask=mask, limits=limits)
    assert guarded.drives == []


def test_callback_sees_each_drive_first_and_can_stop(car):
    rig, rec, z, _, mask = car
    guarded = RecordingRig(rig)
    seen = []

    def callback(step):
        seen.append((step.iteration, len(guarded.drives)))
        return False if step.iteration == 3 else None

    res = iterate(guarded, rec, z, mask=mask, target_mffe=0.0, callback=callback)
    assert res.reason == "callback" and seen == [(1, 1), (2, 2), (3, 3)]
    replaced = iterate(
        rig,
        rec,
        z,
        mask=mask,
        max_iter=1,
        target_mffe=0.0,
        callback=lambda step: torch.zeros_like(step.drive),
    )
    assert float(replaced.history[1].drive.abs().max()) == 0.0


def test_function_rig_without_gradients(car):
    rig, rec, z, _, mask = car
    lab = FunctionRig(
        lambda u: rig(torch.as_tensor(u)).numpy(),
        fs=rig.fs,
        n_inputs=1,
        sensors=rig.sensors,
        numpy=True,
    )
    res = iterate(lab, rec, z, mask=mask, max_iter=2, target_mffe=0.0)
    assert res.score < res.history[0].score
    with pytest.raises(TypeError, match="not differentiable"):
        refine(lab, z, res.drive, mask=mask)


def test_refine_reaches_the_iteration_within_limits(car):
    rig, rec, z, u, mask = car
    it = iterate(rig, rec, z, mask=mask, max_iter=2, target_mffe=0.0)
    limits = DriveLimits(displacement=1.2 * float(u.abs().max()))
    guarded = RecordingRig(rig, limits)
    res = refine(guarded, z, it.drive, mask=mask, limits=limits, max_iter=5)
    assert res.score <= it.score
    assert res.evaluations == len(guarded.drives) and res.history[-1]["evaluations"] > 1
    pre = refine(rig, z, rec(z).detach(), mask=mask, precondition=rec, max_iter=3)
    assert pre.score < it.history[0].score


def test_correction_window_against_a_direct_formula():
    mask = torch.zeros(30, dtype=torch.bool)
    mask[10:20] = True
    w = correction_window(mask, 30, 4)
    assert torch.equal(w[10:20], torch.ones(10, dtype=torch.float64))
    for d in range(1, 8):
        expected = 0.5 + 0.5 * math.cos(math.pi * d / 5) if d <= 4 else 0.0
        assert float(w[10 - d]) == pytest.approx(expected)
        assert float(w[19 + d]) == pytest.approx(expected)


def test_history_plot_and_table(car, tmp_path):
    rig, rec, z, _, mask = car
    res = iterate(rig, rec, z, mask=mask, max_iter=2, target_mffe=0.0)
    assert "| 0 | start |" in res.history.to_markdown()
    pytest.importorskip("matplotlib")
    assert res.history.plot(tmp_path / "h.png").stat().st_size > 0


def test_bad_inputs(car):
    rig, rec, z, u, mask = car
    with pytest.raises(ValueError, match="one per drive channel"):
        iterate(rig, rec, z, gain=[1.0, 1.0])
    with pytest.raises(ValueError, match="gain must be > 0"):
        iterate(rig, rec, z, gain=0.0)
    with pytest.raises(ValueError, match="gain_factor must be in"):
        iterate(rig, rec, z, gain_factor=1.5)
    with pytest.raises(ValueError, match="mask must be a bool tensor"):
        iterate(rig, rec, z, mask=mask[:10])
    with pytest.raises(ValueError, match="u0 has shape"):
        iterate(rig, rec, z, u0=u[..., :100])
    with pytest.raises(TypeError, match="limits must be DriveLimits"):
        iterate(rig, rec, z, limits={"displacement": 1.0})
    with pytest.raises(ValueError, match="The inverse must map"):
        iterate(rig, rec, z, inverse=lambda r: r)


def test_a_diverged_response_is_not_taken(car):
    rig, rec, z, _, mask = car
    calls = []

    def fragile(u):
        calls.append(1)
        out = rig(u)
        return out if len(calls) != 2 else torch.full_like(out, float("nan"))

    lab = FunctionRig(fragile, fs=rig.fs, n_inputs=1, sensors=rig.sensors)
    res = iterate(lab, rec, z, mask=mask, max_iter=3, target_mffe=0.0)
    assert res.history[1].event == "diverged" and res.history[1].response is None
    assert res.history[2].gain == (0.5,) and math.isfinite(res.score)


def test_band_limit_keeps_the_band_and_removes_the_rest():
    from torchrr.iterate import band_limit

    t = torch.arange(500, dtype=torch.float64) / 50.0  # 10 s: whole periods of both
    low, high = torch.sin(2 * torch.pi * 2.0 * t), torch.sin(2 * torch.pi * 20.0 * t)
    x = (low + high).expand(1, 2, -1)
    torch.testing.assert_close(band_limit(x, 50.0, (0.0, 8.0)), low.expand(1, 2, -1))
    torch.testing.assert_close(band_limit(x, 50.0, (10.0, 24.0)), high.expand(1, 2, -1))


def test_band_limited_step_against_the_formula(mimo_rig):
    from torchrr.iterate import band_limit

    u = smooth_noise(2, 2, 400, seed=1)
    rec = ResponseReconstructor(12, Ridge(alpha=1e-2)).fit(u, mimo_rig(u))
    target = mimo_rig(smooth_noise(1, 2, 300, seed=7))
    res = iterate(mimo_rig, rec, target, band=(0.0, 5.0), max_iter=1, target_mffe=0.0)
    with torch.no_grad():
        u0 = rec(target)
        z0 = mimo_rig(u0)
        expected = u0 + rec(z0 + band_limit(target - z0, mimo_rig.fs, (0.0, 5.0))) - rec(z0)
    torch.testing.assert_close(res.history[1].drive, expected)
    with pytest.raises(ValueError, match="low < high"):
        iterate(mimo_rig, rec, target, band=(5.0, 1.0))


@settings(max_examples=10, deadline=None)
@given(st.floats(0.1, 6.0), st.integers(0, 4))
def test_never_worse_than_the_start(car, gain, max_iter):
    rig, rec, z, _, mask = car
    res = iterate(rig, rec, z, mask=mask, gain=gain, max_iter=max_iter, target_mffe=0.0)
    assert res.score <= res.history[0].score
    assert res.history[res.iteration].best and res.mffe == res.history[res.iteration].mffe


def test_model_based_correction_reaches_the_least_squares_drive(car):
    """With the rig's own model, the correction converges to the drive of least squared
    output error, computed here by numpy's lstsq on the rig's impulse responses."""
    rig, rec, z, _, mask = car
    noisy = add_noise(z, 5.0, seed=3)  # two sensors, one drive: not reachable exactly
    plain = iterate(rig, rec, noisy, mask=mask, max_iter=8, target_mffe=0.0)
    proposals = []  # the loop keeps the drive of the lowest largest MFFE; J is another cost
    iterate(
        rig,
        rec,
        noisy,
        mask=mask,
        model=rig,
        model_steps=12,
        max_iter=1,
        target_mffe=0.0,
        callback=lambda step: proposals.append(step.drive),
    )
    u0 = plain.history[0].drive
    # The least-squares drive over the samples the correction may change.
    support = torch.nonzero(correction_window(mask, z.shape[-1], round(0.25 * rig.fs))).flatten()
    with torch.no_grad():
        impulses = rig(torch.eye(z.shape[-1], dtype=z.dtype)[support][:, None, :])
    centred = noisy - noisy[..., mask].mean(-1, keepdim=True)
    scale = centred[..., mask].square().sum(-1)[0].sqrt()  # each sensor's target energy
    a = torch.cat([impulses[:, c, mask].T / scale[c] for c in range(2)]).numpy()
    residual = noisy - rig(u0)
    b = torch.cat([residual[0, c, mask] / scale[c] for c in range(2)]).numpy()
    u_ls = u0.clone()
    u_ls[0, 0, support] += torch.from_numpy(np.linalg.lstsq(a, b, rcond=None)[0])

    def cost(u):
        e = (noisy - rig(u))[0][:, mask]
        return float((e.square().sum(-1) / scale.square()).sum())

    assert cost(proposals[0]) <= 1.01 * cost(u_ls)
    assert cost(plain.drive) > 1.1 * cost(u_ls)  # R's fixed point is not the least squares
    with pytest.raises(TypeError, match="not differentiable"):
        iterate(
            FunctionRig(rig, fs=rig.fs, n_inputs=1, sensors=rig.sensors),
            rec,
            noisy,
            model=FunctionRig(rig, fs=rig.fs, n_inputs=1, sensors=rig.sensors),
        )


def test_model_based_correction_checks_and_reuses_its_step(car):
    rig, rec, z, _, mask = car
    other_rate = QuarterCar(QuarterCarParams().linear(), fs=2 * rig.fs)
    with pytest.raises(ValueError, match="fs=100.0; the rig"):
        iterate(rig, rec, z, mask=mask, model=other_rate)
    with pytest.raises(ValueError, match="model_steps must be"):
        iterate(rig, rec, z, mask=mask, model_steps=0)

    def numpy_inverse(zz):  # a second inverse that passes no gradients
        return torch.from_numpy(rec(zz).detach().numpy())

    with pytest.raises(TypeError, match="passes no gradients"):
        iterate(rig, rec, z, mask=mask, inverse=numpy_inverse, model=rig, max_iter=1)
    # A gain of 3 overshoots: the rise sends the loop back to the same drive, whose
    # correction is then reused, not searched for again.
    model = RecordingRig(rig)
    calls = []
    res = iterate(
        rig,
        rec,
        z,
        mask=mask,
        gain=3.0,
        model=model,
        model_steps=3,
        max_iter=2,
        target_mffe=0.0,
        callback=lambda step: calls.append(len(model.drives)),
    )
    assert res.history[1].event == "rise"
    assert calls[1] == calls[0] > 0
