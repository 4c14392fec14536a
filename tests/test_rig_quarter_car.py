"""QuarterCar against independent references (scipy solve_ivp, lsim, numpy roots)."""

import numpy as np
import pytest
import scipy.signal
import torch
from scipy.integrate import solve_ivp

from torchrr.rig import SENSORS, QuarterCar, QuarterCarParams, default_substeps


def aprbs_like(duration, fs, seed, hold=0.2, rate=10.0, amp=0.1):
    """Random levels in +-amp held for ``hold`` s, with ramps limited to ``rate`` m/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration * fs))) / fs
    n = int(np.ceil(duration / hold)) + 1
    lev = np.r_[0.0, rng.uniform(-amp, amp, n)]
    k = np.minimum((t // hold).astype(int), n - 1)
    prev, nxt = lev[k], lev[k + 1]
    ramp = np.maximum(np.abs(nxt - prev) / rate, 1e-12)
    return t, prev + (nxt - prev) * np.clip((t - k * hold) / ramp, 0.0, 1.0)


def road_like(duration, fs, seed, peak=0.05):
    """Random-phase sines with amplitude ~ 1/f (a displacement PSD ~ f^-2), faded in."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration * fs))) / fs
    f = np.linspace(0.5, 10.0, 40)
    u = (np.sin(2 * np.pi * f[:, None] * t + rng.uniform(0, 2 * np.pi, (40, 1))) / f[:, None]).sum(
        0
    )
    u *= np.clip(t / 0.5, 0.0, 1.0)  # start from rest
    return t, peak * u / np.abs(u).max()


def reference(p, t, u, **kw):
    """All 7 sensors from solve_ivp on eqs. 2.1-2.2 with the same piecewise-linear drive."""
    MA, MR = p.sprung_mass, p.unsprung_mass
    kA, kR, bA, kNL = p.spring_stiffness, p.tyre_stiffness, p.damping, p.cubic_stiffness

    def f(tt, x):
        d = x[0] - x[1]
        fa = -bA * (x[2] - x[3]) - kNL * d**3 - kA * d
        return [x[2], x[3], fa / MA, (-fa - kR * (x[1] - np.interp(tt, t, u))) / MR]

    opts = dict(method="DOP853", rtol=1e-10, atol=1e-12) | kw
    x = solve_ivp(f, (t[0], t[-1]), np.zeros(4), t_eval=t, **opts).y
    d = x[0] - x[1]
    fa = -bA * (x[2] - x[3]) - kNL * d**3 - kA * d
    out = {
        "sprung_disp": x[0],
        "unsprung_disp": x[1],
        "spring_defl": d,
        "sprung_vel": x[2],
        "unsprung_vel": x[3],
        "sprung_acc": fa / MA,
        "unsprung_acc": (-fa - kR * (x[1] - u)) / MR,
    }
    return np.stack([out[s] for s in SENSORS])


def rel_l2(z, ref):
    return np.linalg.norm(z - ref, axis=-1) / np.linalg.norm(ref, axis=-1)


@pytest.mark.parametrize("fs", [350.0, 1000.0])
@pytest.mark.parametrize("drive", [aprbs_like, road_like])
def test_rk4_matches_dop853_nonlinear(fs, drive):
    t, u = drive(2.0 if drive is aprbs_like else 1.5, fs, seed=int(fs))
    p = QuarterCarParams()
    rig = QuarterCar(p, sensors=SENSORS, fs=fs)
    assert not rig.uses_exact and rig.substeps == default_substeps(fs)
    z = rig(torch.from_numpy(u)[None, None])[0].numpy()
    err = rel_l2(z, reference(p, t, u))
    assert err.max() <= 1e-6, dict(zip(SENSORS, err, strict=True))


def test_default_substeps_choice():
    assert QuarterCar(fs=350.0).substeps == 8
    assert QuarterCar(fs=1000.0).substeps == 3
    assert QuarterCar(fs=5000.0).substeps == 1
    assert QuarterCar(fs=350.0, substeps=2).substeps == 2


def test_exact_path_matches_scipy_and_rk4_on_linear_car():
    fs = 200.0
    t, u = aprbs_like(3.0, fs, seed=3)
    p = QuarterCarParams().linear()
    ut = torch.from_numpy(u)[None, None]
    exact = QuarterCar(p, sensors=SENSORS, fs=fs)
    assert exact.uses_exact
    z_exact = exact(ut)[0].numpy()
    z_rk4 = QuarterCar(p, sensors=SENSORS, fs=fs, substeps=16, method="rk4")(ut)[0].numpy()
    assert rel_l2(z_exact, reference(p, t, u)).max() < 1e-8
    assert rel_l2(z_rk4, z_exact).max() < 1e-7
    # lsim (expm with linear interpolation) on the textbook state-space model.
    ss = exact.linearize()
    _, y, _ = scipy.signal.lsim((ss.A.numpy(), ss.B.numpy(), ss.C.numpy(), ss.D.numpy()), u, t)
    assert rel_l2(z_exact, y.T).max() < 1e-9


def test_shapes_attributes_and_batch_consistency():
    rig = QuarterCar(fs=200.0)
    assert rig.sensors == ("sprung_acc", "spring_defl")
    assert rig.n_inputs == 1 and rig.fs == 200.0 and rig.differentiable is True
    assert "fs=200.0" in repr(rig) and "substeps=14" in repr(rig)
    u = torch.from_numpy(np.stack([aprbs_like(1.0, 200.0, seed=s)[1] for s in range(3)]))[:, None]
    z = rig(u)
    assert z.shape == (3, 2, 200) and z.dtype == torch.float64
    single = torch.cat([rig(u[i : i + 1]) for i in range(3)])
    torch.testing.assert_close(z, single, rtol=1e-9, atol=1e-12)  # BLAS rounding only
    assert QuarterCar(fs=200.0, sensors="unsprung_acc")(u).shape == (3, 1, 200)


def test_sensor_selection_order():
    u = torch.from_numpy(aprbs_like(1.0, 200.0, seed=1)[1])[None, None]
    full = QuarterCar(sensors=SENSORS, fs=200.0)(u)
    pick = QuarterCar(sensors=("spring_defl", "sprung_disp"), fs=200.0)(u)
    torch.testing.assert_close(pick, full[:, [2, 0]])


@pytest.mark.parametrize("linear", [False, True])
def test_gradcheck(linear):
    p = QuarterCarParams().linear() if linear else QuarterCarParams()
    sensors = ("spring_defl", "sprung_acc", "unsprung_acc") if linear else SENSORS
    rig = QuarterCar(p, sensors=sensors, fs=100.0, substeps=2)
    g = torch.Generator().manual_seed(0)
    u = (0.05 * torch.randn(2, 1, 8, generator=g, dtype=torch.float64)).requires_grad_()
    assert torch.autograd.gradcheck(rig, (u,))


def test_float32_follows_input():
    fs = 200.0
    u = torch.from_numpy(aprbs_like(2.0, fs, seed=5)[1])[None, None]
    for p in (QuarterCarParams(), QuarterCarParams().linear()):
        rig = QuarterCar(p, sensors=SENSORS, fs=fs)
        z64 = rig(u)
        u32 = u.float().requires_grad_()
        z32 = rig(u32)
        assert z32.dtype == torch.float32
        z32.sum().backward()
        assert u32.grad.dtype == torch.float32
        err = (torch.linalg.vector_norm(z32.double() - z64, dim=-1) / z64.norm(dim=-1)).max()
        assert err < 1e-4  # float32 rounding of the drive and, on the exact path, of the FFT


def test_divergence_raises_with_sample_and_params():
    with pytest.warns(RuntimeWarning):
        p = QuarterCarParams(cubic_stiffness=-1e7)
    u = torch.full((1, 1, 400), 0.1, dtype=torch.float64)
    u[..., 0] = 0.0
    with pytest.raises(RuntimeError, match=r"non-finite at sample \d+.*cubic_stiffness=-1"):
        QuarterCar(p, fs=200.0, substeps=1)(u)


@pytest.mark.parametrize(
    "u, exc, match",
    [
        (torch.zeros(1, 10, dtype=torch.float64), ValueError, "must be 3-D"),
        (torch.zeros(1, 2, 10, dtype=torch.float64), ValueError, "1 channel"),
        (torch.zeros(1, 1, 1, dtype=torch.float64), ValueError, "at least 2 samples"),
        (torch.full((1, 1, 10), float("nan"), dtype=torch.float64), ValueError, "NaN or Inf"),
        (torch.full((1, 1, 10), float("inf"), dtype=torch.float64), ValueError, "NaN or Inf"),
        (torch.zeros(1, 1, 10, dtype=torch.int64), TypeError, "floating"),
        (np.zeros((1, 1, 10)), TypeError, "torch.Tensor"),
    ],
)
def test_bad_drive(u, exc, match):
    with pytest.raises(exc, match=match):
        QuarterCar(fs=100.0)(u)


def test_bad_config():
    with pytest.raises(ValueError, match="fs must be > 0"):
        QuarterCar(fs=0.0)
    with pytest.raises(ValueError, match="fs must be > 0"):
        QuarterCar(fs=-5.0)
    with pytest.raises(ValueError, match="valid names are: sprung_disp, unsprung_disp"):
        QuarterCar(fs=100.0, sensors=("sprung_acc", "body_acc"))
    with pytest.raises(ValueError, match="must not be empty"):
        QuarterCar(fs=100.0, sensors=())
    with pytest.raises(ValueError, match="substeps must be >= 1"):
        QuarterCar(fs=100.0, substeps=0)
    with pytest.raises(ValueError, match="needs a linear car"):
        QuarterCar(fs=100.0, method="exact")
    with pytest.raises(ValueError, match="Unknown method"):
        QuarterCar(fs=100.0, method="euler")
    with pytest.raises(TypeError, match="QuarterCarParams"):
        QuarterCar({"sprung_mass": 70.0}, fs=100.0)


# --- linearisation (eqs. 2.10 and 2.11) ---


def test_poles_eq_2_10():
    ss = QuarterCar(fs=100.0).linearize()
    poles = np.sort_complex(ss.poles().numpy())
    expected = np.sort_complex(np.array([-20.8172 + 77.8931j, -20.8172 - 77.8931j,
                                         -3.5876 + 3.2512j, -3.5876 - 3.2512j]))  # fmt: skip
    np.testing.assert_allclose(poles.real, expected.real, atol=5e-5)
    np.testing.assert_allclose(poles.imag, expected.imag, atol=5e-5)


def test_linearize_nonlinear_is_linear_car_about_rest():
    a = QuarterCar(fs=100.0, sensors=SENSORS).linearize()
    b = QuarterCar(QuarterCarParams().linear(), fs=100.0, sensors=SENSORS).linearize()
    for x, y in zip((a.A, a.B, a.C, a.D), (b.A, b.B, b.C, b.D), strict=True):
        torch.testing.assert_close(x, y)
    # Against a finite-difference Jacobian of eqs. 2.1-2.2 at rest.
    p = QuarterCarParams()

    def f(x, u):
        d = x[0] - x[1]
        fa = -p.damping * (x[2] - x[3]) - p.cubic_stiffness * d**3 - p.spring_stiffness * d
        return np.array(
            [x[2], x[3], fa / p.sprung_mass,
             (-fa - p.tyre_stiffness * (x[1] - u)) / p.unsprung_mass]
        )  # fmt: skip

    eps = 1e-7
    J = np.stack([(f(eps * e, 0.0) - f(-eps * e, 0.0)) / (2 * eps) for e in np.eye(4)], axis=1)
    np.testing.assert_allclose(a.A.numpy(), J, rtol=1e-6, atol=1e-6)


def test_zeros_eq_2_11():
    ss = QuarterCar(fs=100.0, sensors=("spring_defl", "sprung_disp", "unsprung_disp")).linearize()
    z = {k: v.numpy() for k, v in ss.zeros().items()}
    np.testing.assert_allclose(z["sprung_disp"], [-3.2], atol=1e-9)
    zr = np.sort_complex(z["unsprung_disp"])
    np.testing.assert_allclose(zr, [-3.5714 - 3.1784j, -3.5714 + 3.1784j], atol=5e-5)
    assert len(z["spring_defl"]) == 2 and np.abs(z["spring_defl"]).max() < 1e-6
    # Independent: numerator roots of the transfer functions.
    A, B, C, D = (x.numpy() for x in (ss.A, ss.B, ss.C, ss.D))
    for i, name in enumerate(ss.sensors):
        num, _ = scipy.signal.ss2tf(A, B, C[i : i + 1], D[i : i + 1])
        num = num[0]
        num = num[np.argmax(np.abs(num) > 1e-9 * np.abs(num).max()) :]
        roots = np.sort_complex(np.roots(num))
        np.testing.assert_allclose(np.sort_complex(z[name]), roots, atol=1e-6)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
def test_frequency_response_matches_scipy():
    ss = QuarterCar(fs=100.0, sensors=SENSORS).linearize()
    f = np.logspace(-1, 2, 30)
    H = ss.frequency_response(f).numpy()
    assert H.shape == (7, 1, 30)
    A, B, C, D = (x.numpy() for x in (ss.A, ss.B, ss.C, ss.D))
    for i in range(7):
        _, h = scipy.signal.freqresp((A, B, C[i : i + 1], D[i : i + 1]), w=2 * np.pi * f)
        np.testing.assert_allclose(H[i, 0], h, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("linear", [True, False])
def test_variable_step_matches_solve_ivp_and_keeps_its_error(linear):
    """method='rk45' integrates like scipy's RK45 at Simulink's default tolerance: its error
    against a tight reference is that of solve_ivp on eqs. 2.1-2.2 (another state basis,
    so another step sequence: equal in size, not sample by sample), and it vanishes at
    tight tolerances."""
    fs = 250.0
    t, u = aprbs_like(3.0, fs, seed=1)
    p = QuarterCarParams().linear() if linear else QuarterCarParams()
    rig = QuarterCar(p, sensors=SENSORS, fs=fs, method="rk45")
    assert not rig.differentiable and QuarterCar(p, fs=fs).differentiable
    z = rig(torch.from_numpy(np.stack([u, 0.5 * u]))[:, None])
    exact = reference(p, t, u)
    ours = rel_l2(z[0].numpy(), exact)
    theirs = rel_l2(reference(p, t, u, method="RK45", rtol=1e-3, atol=1e-6), exact)
    assert (ours > 1e-4).all()
    assert (ours < 3 * theirs).all() and (theirs < 3 * ours).all()
    tight = QuarterCar(p, sensors=SENSORS, fs=fs, method="rk45", rtol=1e-10, atol=1e-13)
    assert rel_l2(tight(torch.from_numpy(u)[None, None])[0].numpy(), exact).max() < 1e-6
    # Batch items are integrated independently.
    alone = rig(torch.from_numpy(0.5 * u)[None, None])
    torch.testing.assert_close(z[1:], alone, rtol=0, atol=0)


def test_variable_step_bounded_step_sees_a_pulse_after_rest_and_has_no_gradient():
    fs = 250.0
    u = torch.zeros(1, 1, 500, dtype=torch.float64)
    u[..., 300] = 0.01  # one sample after 1.2 s of rest
    exact = QuarterCar(QuarterCarParams().linear(), fs=fs)(u)
    bounded = QuarterCar(QuarterCarParams().linear(), fs=fs, method="rk45", max_step=1 / fs)
    err = rel_l2(bounded(u)[0].numpy(), exact[0].numpy())
    assert err.max() < 1e-2
    # Unbounded, the step grown at rest may pass over the pulse: documented, not hidden.
    loose = QuarterCar(QuarterCarParams().linear(), fs=fs, method="rk45")(u)
    assert rel_l2(loose[0].numpy(), exact[0].numpy()).max() > err.max()
    drive = u.clone().requires_grad_(True)
    assert not bounded(drive).requires_grad
    with pytest.raises(ValueError, match="does not use them"):
        QuarterCar(fs=fs, method="rk4", rtol=1e-6)
