"""Drive limits: levels against numpy, every policy, the guarded rig, evaluate and search."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from torchrr.limits import DriveLimitError, DriveLimits, LimitedRig, drive_levels
from torchrr.rig import FunctionRig
from torchrr.scoring import evaluate

FS = 50.0


def drive(seed=0, B=2, q=2, m=300, amp=1.0):
    g = torch.Generator().manual_seed(seed)
    t = torch.arange(m, dtype=torch.float64) / FS
    f = torch.rand(B, q, 1, dtype=torch.float64, generator=g) * 2 + 0.5
    return amp * torch.sin(2 * torch.pi * f * t) * (1 + 0.5 * torch.sin(t))


def test_levels_against_numpy():
    u = drive()
    a = u.numpy()
    levels = drive_levels(u, FS)
    np.testing.assert_allclose(levels["displacement"], np.abs(a).max(-1))
    np.testing.assert_allclose(levels["velocity"], np.abs(np.diff(a, axis=-1) * FS).max(-1))
    np.testing.assert_allclose(
        levels["acceleration"], np.abs(np.diff(a, n=2, axis=-1) * FS**2).max(-1)
    )
    np.testing.assert_allclose(levels["rms"], np.sqrt((a**2).mean(-1)))


def test_within_limits_is_unchanged():
    u = drive()
    v, action = DriveLimits(displacement=10.0).enforce(u, FS)
    assert v is u and action.status == "ok" and not action.limited


def test_scale_meets_every_bound_per_channel():
    u = drive()
    lim = DriveLimits(displacement=[0.5, 2.0], velocity=5.0, policy="scale")
    v, action = lim.enforce(u, FS)
    assert action.status == "scaled" and "displacement" in action.violated
    assert bool(lim.within(v, FS).all())
    ratio = v / u.where(u != 0, torch.ones_like(u))
    # One gain per (recording, channel): the drive's shape is kept.
    assert torch.allclose(ratio[..., 10:], ratio[..., 10:11].expand_as(ratio[..., 10:]))


def test_clip_bounds_displacement_smoothly_and_keeps_the_rest():
    m = 400
    u = drive(B=1, q=1, m=m)
    lim = DriveLimits(displacement=0.8, policy="clip", taper=0.2)
    v, action = lim.enforce(u, FS)
    assert action.status == "clipped" and bool(v.abs().max() <= 0.8)
    gain = (v / u)[u.abs() > 1e-6]
    assert float(gain.max()) <= 1.0 + 1e-12
    # Far (more than two tapers) from any exceedance the drive is untouched.
    over = (u.abs() > 0.8)[0, 0].numpy()
    dist = np.array([np.abs(np.flatnonzero(over) - i).min() for i in range(m)])
    far = torch.from_numpy(dist > 2 * round(0.2 * FS) + 1)
    assert torch.equal(v[0, 0, far], u[0, 0, far])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.05, 1.0), st.sampled_from(["scale", "clip"]))
def test_enforced_drives_never_break_the_limits(seed, bound, policy):
    u = drive(seed, B=1, q=2, m=120) * torch.rand(1, generator=torch.Generator().manual_seed(seed))
    lim = DriveLimits(
        displacement=bound, velocity=20 * bound, acceleration=400 * bound, policy=policy
    )
    v, _ = lim.enforce(u, FS)
    levels = drive_levels(v, FS)
    assert bool((levels["displacement"] <= bound).all())
    assert bool((levels["velocity"] <= 20 * bound).all())
    assert bool((levels["acceleration"] <= 400 * bound).all())


def test_refuse_and_the_guarded_rig():
    calls = []
    rig = FunctionRig(lambda u: calls.append(u) or u, fs=FS, n_inputs=2, sensors=("a", "b"))
    guarded = LimitedRig(rig, DriveLimits(displacement=0.5, policy="refuse"))
    with pytest.raises(DriveLimitError, match="policy is 'refuse'"):
        guarded(drive())
    assert calls == [] and guarded.actions[-1].status == "refused"
    guarded(0.1 * drive())
    assert len(calls) == 1 and guarded.actions[-1].status == "ok"


def test_scale_into_is_differentiable_and_within():
    u = drive(B=1, q=1).requires_grad_()
    lim = DriveLimits(displacement=0.5, rms=0.2)
    v = lim.scale_into(u, FS)
    assert bool(lim.within(v.detach(), FS).all())
    v.square().sum().backward()
    assert torch.isfinite(u.grad).all()
    zero = torch.zeros(1, 1, 50, dtype=torch.float64, requires_grad=True)
    lim.scale_into(zero, FS).sum().backward()
    assert torch.isfinite(zero.grad).all()


def test_evaluate_plays_only_limited_drives(mimo_rig):
    from tests.conftest import smooth_noise
    from torchrr import ResponseReconstructor
    from torchrr.nn import Ridge

    u = smooth_noise(2, 2, 400, seed=3)
    z = mimo_rig(u)
    rec = ResponseReconstructor(20, Ridge(alpha=1e-6)).fit(u, z)
    seen = []
    rig = FunctionRig(
        lambda d: seen.append(d) or mimo_rig(d),
        fs=mimo_rig.fs,
        n_inputs=2,
        sensors=mimo_rig.sensors,
    )
    lim = DriveLimits(displacement=1.0, policy="scale")
    out = evaluate(rig, rec, u, z, limits=lim)
    assert all(bool(lim.within(d, rig.fs).all()) for d in seen)
    assert [a.status for a in out["limits"]] == ["scaled", "scaled"]
    refused = evaluate(rig, rec, u, z, limits=DriveLimits(displacement=1.0, policy="refuse"))
    assert all(v == float("inf") for v in refused["output"].values())


def test_grid_search_flags_limited_cells(mimo_rig):
    from tests.conftest import smooth_noise
    from torchrr import grid_search

    u, v = smooth_noise(1, 2, 400, seed=1), smooth_noise(1, 2, 300, seed=2)

    def search(alphas, limits, **kw):
        return grid_search(
            mimo_rig,
            train=(u, mimo_rig(u)),
            val=(v, mimo_rig(v)),
            window_sizes=[20],
            alpha_grid=alphas,
            verbose=False,
            limits=limits,
            **kw,
        )

    found = search([1e-6, 1e-2], DriveLimits(displacement=1.0, policy="scale"), refit=False)
    assert {r["limits"] for r in found.table} == {"scaled"}
    found = search([1e-6], DriveLimits(displacement=10.0), refit=False)
    assert found.table[0]["limits"] == "ok"
    with pytest.raises(RuntimeError, match=r"limits refused the validation drives of 2 cell"):
        search([1e-6, 1e-2], DriveLimits(displacement=1.0, policy="refuse"))


def test_bad_limits():
    with pytest.raises(ValueError, match="at least one bound"):
        DriveLimits()
    with pytest.raises(ValueError, match="displacement must be > 0"):
        DriveLimits(displacement=-1.0)
    with pytest.raises(ValueError, match="valid names are: refuse, scale, clip"):
        DriveLimits(displacement=1.0, policy="ignore")
    with pytest.raises(ValueError, match="one per channel"):
        DriveLimits(displacement=[1.0, 2.0, 3.0]).enforce(drive(), FS)
    with pytest.raises(ValueError, match="at least 3 samples"):
        drive_levels(torch.zeros(1, 1, 2, dtype=torch.float64), FS)
    with pytest.raises(TypeError, match="limits must be DriveLimits"):
        LimitedRig(None, {"displacement": 1.0})


def test_choose_counts_each_cell_once():
    from torchrr.selection import choose

    inf = float("inf")
    table = [
        {"cost": inf, "limits": "refused", "rig_error": "boom"},  # both on one cell
        {"cost": inf, "limits": "ok", "rig_error": None},
    ]
    with pytest.raises(RuntimeError) as err:
        choose(table)
    message = str(err.value)
    assert "refused the validation drives of 1 cell" in message
    assert "raised on 1 cell" in message
    assert "the other 1 made it diverge" in message
