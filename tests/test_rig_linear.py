"""LinearRig and StateSpace against scipy (lsim, solve_ivp, expm)."""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
import torch
from scipy.integrate import solve_ivp

from torchrr.rig import LinearRig, StateSpace


def assert_same_roots(a, b, tol):
    """Equal as multisets: every root of ``a`` pairs with a distinct nearby root of ``b``."""
    assert len(a) == len(b)
    b = list(b)
    for r in a:
        j = int(np.argmin(np.abs(np.array(b) - r)))
        assert abs(b[j] - r) <= tol * max(1.0, abs(r)), (a, b)
        b.pop(j)


def random_system(n=5, q=2, o=3, seed=0):
    rng = np.random.default_rng(seed)
    V = rng.normal(size=(n, n))
    A = V @ np.diag(-rng.uniform(0.5, 20.0, n)) @ np.linalg.inv(V)  # stable
    A += 3.0 * (rng.normal(size=(n, n)) - rng.normal(size=(n, n))).T * 0.1
    assert np.linalg.eigvals(A).real.max() < 0
    return A, rng.normal(size=(n, q)), rng.normal(size=(o, n)), rng.normal(size=(o, q))


def drive(q, m, fs, seed, batch=2):
    rng = np.random.default_rng(seed)
    t = np.arange(m) / fs
    f = rng.uniform(0.2, 5.0, (batch, q, 1))
    return t, np.sin(2 * np.pi * f * t + rng.uniform(0, 6, (batch, q, 1)))


def test_mimo_matches_lsim_and_solve_ivp():
    fs, m = 50.0, 150
    A, B, C, D = random_system()
    rig = LinearRig(A, B, C, D, fs=fs, sensors=("a", "b", "c"))
    assert (rig.n_inputs, rig.sensors, rig.differentiable) == (2, ("a", "b", "c"), True)
    t, u = drive(2, m, fs, seed=1)
    y = rig(torch.from_numpy(u)).numpy()
    assert y.shape == (2, 3, m)
    for b in range(2):
        _, yl, _ = scipy.signal.lsim((A, B, C, D), u[b].T, t)
        np.testing.assert_allclose(y[b], yl.T, rtol=1e-9, atol=1e-9)

        def f(tt, x, b=b):
            ut = np.array([np.interp(tt, t, u[b, j]) for j in range(2)])
            return A @ x + B @ ut

        # One solve per sample interval: the interpolated drive has a kink at every sample,
        # which an adaptive step straddling it resolves only to about 1e-7.
        x = np.zeros((5, m))
        for k in range(m - 1):
            step = solve_ivp(f, (t[k], t[k + 1]), x[:, k], method="DOP853", rtol=1e-11, atol=1e-12)
            x[:, k + 1] = step.y[:, -1]
        np.testing.assert_allclose(y[b], C @ x + D @ u[b], rtol=1e-9, atol=1e-10)


def test_free_response_and_holds_against_expm():
    """A drive that is constant from the first sample: x(t) = int_0^t e^{A s} ds B u0."""
    A, B, C, D = random_system(n=3, q=1, o=2, seed=4)
    fs, m = 20.0, 40
    u = torch.full((1, 1, m), 0.7, dtype=torch.float64)
    y = LinearRig(A, B, C, D, fs=fs)(u)[0].numpy()
    t = np.arange(m) / fs
    n = A.shape[0]
    ref = []
    for tk in t:
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n:] = A * tk, B * tk
        x = scipy.linalg.expm(M)[:n, n:] @ [0.7]
        ref.append(C @ x + D[:, 0] * 0.7)
    np.testing.assert_allclose(y, np.array(ref).T, rtol=1e-10, atol=1e-12)


def test_gradcheck_mimo():
    A, B, C, D = random_system(n=3, q=2, o=2, seed=2)
    rig = LinearRig(A, B, C, D, fs=10.0)
    u = torch.randn(1, 2, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    assert torch.autograd.gradcheck(rig, (u.requires_grad_(),))


def test_batch_consistency_and_float32():
    A, B, C, D = random_system()
    rig = LinearRig(A, B, C, D, fs=50.0)
    _, u = drive(2, 200, 50.0, seed=3, batch=3)
    u = torch.from_numpy(u)
    y = rig(u)
    torch.testing.assert_close(y, torch.cat([rig(u[i : i + 1]) for i in range(3)]))
    y32 = rig(u.float())
    assert y32.dtype == torch.float32
    torch.testing.assert_close(y32.double(), y, rtol=1e-4, atol=1e-4 * float(y.abs().max()))


def test_state_space_roundtrip_and_methods():
    A, B, C, D = random_system(n=4, q=2, o=3, seed=5)
    ss = StateSpace(A, B, C, D, sensors=("x", "y", "z"))
    rig = ss.to_rig(25.0)
    assert rig.fs == 25.0 and rig.sensors == ("x", "y", "z")
    ss2 = rig.linearize()
    torch.testing.assert_close(ss2.A, ss.A)
    np.testing.assert_allclose(
        np.sort_complex(ss.poles().numpy()), np.sort_complex(np.linalg.eigvals(A)), rtol=1e-10
    )
    z = ss.zeros(input=1)
    assert set(z) == {"x", "y", "z"}
    for i, name in enumerate(ss.sensors):
        num, _ = scipy.signal.ss2tf(A, B[:, 1:2], C[i : i + 1], D[i : i + 1, 1:2])
        assert_same_roots(z[name].numpy(), np.roots(num[0]), tol=1e-6)
    H = ss.frequency_response([0.0, 1.0, 3.0]).numpy()
    assert H.shape == (3, 2, 3)
    np.testing.assert_allclose(H[:, :, 0], -C @ np.linalg.solve(A, B) + D, rtol=1e-10)
    assert "n_states=4" in repr(rig) and "StateSpace" in repr(ss)


def test_default_D_and_names():
    rig = LinearRig([[-1.0]], [[1.0]], [[1.0]], fs=10.0)
    assert rig.sensors == ("y0",)
    torch.testing.assert_close(rig.D, torch.zeros(1, 1, dtype=torch.float64))


@pytest.mark.parametrize(
    "mats, match",
    [
        (([[1.0, 0.0]], [[1.0]], [[1.0]], None), "A must be square"),
        (([[-1.0]], [[1.0], [1.0]], [[1.0]], None), r"B must be \(n, q\)"),
        (([[-1.0]], [[1.0]], [[1.0, 2.0]], None), r"C must be \(o, n\)"),
        (([[-1.0]], [[1.0]], [[1.0]], [[1.0, 1.0]]), r"D must be \(o, q\)"),
        (([[np.nan]], [[1.0]], [[1.0]], None), "NaN or Inf"),
        (([-1.0], [[1.0]], [[1.0]], None), "A must be 2-D"),
    ],
)
def test_bad_matrices(mats, match):
    with pytest.raises(ValueError, match=match):
        LinearRig(*mats, fs=10.0)


def test_bad_inputs():
    rig = LinearRig(*random_system(n=2, q=2, o=1), fs=10.0)
    with pytest.raises(ValueError, match="2 channel"):
        rig(torch.zeros(1, 1, 5, dtype=torch.float64))
    with pytest.raises(ValueError, match="3-D"):
        rig(torch.zeros(2, 5, dtype=torch.float64))
    with pytest.raises(ValueError, match="at least 2 samples"):
        rig(torch.zeros(1, 2, 1, dtype=torch.float64))
    with pytest.raises(ValueError, match="fs must be > 0"):
        LinearRig(*random_system(n=2, q=2, o=1), fs=0)
    with pytest.raises(ValueError, match="sensor names"):
        LinearRig(*random_system(n=2, q=2, o=1), fs=1.0, sensors=("a", "b"))
