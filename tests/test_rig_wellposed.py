import numpy as np
import pytest
import torch

from torchrr.rig import (
    LinearRig,
    QuarterCar,
    QuarterCarParams,
    convergence_ratio,
    perturbation_error,
)


def _aprbs(duration, fs, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration * fs))) / fs
    n = int(np.ceil(duration / 0.2)) + 1
    lev = np.r_[0.0, rng.uniform(-0.1, 0.1, n)]
    k = np.minimum((t // 0.2).astype(int), n - 1)
    ramp = np.maximum(np.abs(lev[k + 1] - lev[k]) / 10.0, 1e-12)
    u = lev[k] + (lev[k + 1] - lev[k]) * np.clip((t - 0.2 * k) / ramp, 0.0, 1.0)
    return torch.from_numpy(u)[None, None]


def test_convergence_ratio_eq_2_8_close_to_16():
    # h1 = 5e-4 s, h2 = h1 / 2, h3 = h1 / 4 as in section 2.2.
    u = torch.cat([_aprbs(2.0, 500.0, seed=s) for s in range(2)])
    r = convergence_ratio(u, fs=500.0, substeps=4)
    assert r.shape == (2,)
    assert torch.all((r > 15.0) & (r < 17.0)), r


def test_convergence_ratio_bad_input():
    with pytest.raises(ValueError, match="Unknown sensor"):
        convergence_ratio(_aprbs(0.1, 100.0, 0), fs=100.0, sensor="tyre_force")
    with pytest.raises(ValueError, match="3-D"):
        convergence_ratio(torch.zeros(10, dtype=torch.float64), fs=100.0)


def test_perturbation_error_eq_2_9():
    u = _aprbs(2.0, 500.0, seed=3)
    rig = QuarterCar(sensors=("sprung_acc", "spring_defl"), fs=500.0)
    e = perturbation_error(rig, u)
    assert e.shape == (1,) and 0 < float(e) < 1e-3
    # Small perturbations of a well-posed problem give errors about linear in their size.
    e2 = perturbation_error(rig, u, amplitude=2e-4)
    assert float(e2 / e) == pytest.approx(2.0, rel=0.05)
    # Linear rig: exactly linear in the amplitude, and the zero drive gives the impulse response.
    lin = QuarterCar(QuarterCarParams().linear(), sensors=("spring_defl",), fs=500.0)
    z = torch.zeros(1, 1, 1000, dtype=torch.float64)
    a, b = perturbation_error(lin, z, amplitude=1e-4), perturbation_error(lin, z, amplitude=3e-4)
    assert float(b / a) == pytest.approx(3.0, rel=1e-9)
    bump = z.clone()
    bump[..., 0] = 1e-4
    assert float(a) == pytest.approx(float(lin(bump).norm()), rel=1e-12)


def test_perturbation_error_any_rig_and_errors():
    rig = LinearRig([[-1.0]], [[1.0]], [[1.0]], fs=100.0)
    e = perturbation_error(rig, torch.zeros(2, 1, 50, dtype=torch.float64), sensor=None)
    assert e.shape == (2,) and torch.all(e > 0)
    with pytest.raises(ValueError, match="valid names are: y0"):
        perturbation_error(rig, torch.zeros(1, 1, 50, dtype=torch.float64))
    with pytest.raises(ValueError, match="amplitude must be > 0"):
        perturbation_error(rig, torch.zeros(1, 1, 50), amplitude=0.0, sensor=None)
