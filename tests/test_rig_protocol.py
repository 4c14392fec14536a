import numpy as np
import pytest
import torch

from torchrr.rig import FunctionRig, LinearRig, QuarterCar, Rig, check_rig


def test_builtin_rigs_follow_protocol():
    rigs = [
        QuarterCar(fs=100.0),
        LinearRig([[-1.0]], [[1.0]], [[1.0]], fs=100.0),
        FunctionRig(lambda u: u, fs=100.0, n_inputs=1, sensors=("y",)),
    ]
    for rig in rigs:
        assert isinstance(rig, Rig)
        assert check_rig(rig, n_inputs=1) is rig
    assert [r.differentiable for r in rigs] == [True, True, False]


def test_function_rig_numpy_and_torch():
    def lab(u):  # a numpy "lab": two sensors, gain and square
        assert isinstance(u, np.ndarray) and u.dtype == np.float64
        return np.concatenate([2 * u[:, :1], u[:, 1:] ** 2], axis=1)

    rig = FunctionRig(lab, fs=50.0, n_inputs=2, sensors=["gain", "square"], numpy=True)
    u = torch.randn(3, 2, 20)
    z = rig(u)
    assert z.shape == (3, 2, 20) and z.dtype == torch.float32
    torch.testing.assert_close(z[:, 0], 2 * u[:, 0])
    assert rig.sensors == ("gain", "square") and "differentiable=False" in repr(rig)
    rig_t = FunctionRig(torch.tanh, fs=50.0, n_inputs=2, sensors=("a", "b"), differentiable=True)
    assert rig_t.differentiable
    torch.testing.assert_close(rig_t(u), torch.tanh(u))


def test_function_rig_validates_output():
    rig = FunctionRig(lambda u: u[:, :, :-1], fs=10.0, n_inputs=1, sensors=("y",))
    with pytest.raises(ValueError, match=r"returned shape \(2, 1, 9\), expected"):
        rig(torch.zeros(2, 1, 10))
    rig = FunctionRig(lambda u: [1.0], fs=10.0, n_inputs=1, sensors=("y",))
    with pytest.raises(TypeError, match="tensor or numpy array"):
        rig(torch.zeros(2, 1, 10))
    rig = FunctionRig(lambda u: u, fs=10.0, n_inputs=1, sensors=("y",))
    with pytest.raises(ValueError, match="1 channel"):
        rig(torch.zeros(2, 3, 10))
    with pytest.raises(ValueError, match="NaN or Inf"):
        rig(torch.full((1, 1, 10), float("nan")))


def test_function_rig_bad_config():
    with pytest.raises(TypeError, match="fn must be callable"):
        FunctionRig(3, fs=10.0, n_inputs=1, sensors=("y",))
    with pytest.raises(ValueError, match="fs must be > 0"):
        FunctionRig(abs, fs=-1.0, n_inputs=1, sensors=("y",))
    with pytest.raises(ValueError, match="n_inputs must be >= 1"):
        FunctionRig(abs, fs=1.0, n_inputs=0, sensors=("y",))
    with pytest.raises(ValueError, match="unique"):
        FunctionRig(abs, fs=1.0, n_inputs=1, sensors=("y", "y"))
    with pytest.raises(TypeError, match="contain strings"):
        FunctionRig(abs, fs=1.0, n_inputs=1, sensors=(1,))


class _Bare:
    def __call__(self, u):
        return u


def test_check_rig_errors():
    with pytest.raises(TypeError, match="must be callable"):
        check_rig(object())
    with pytest.raises(TypeError, match="lacks attribute.*fs, n_inputs, sensors"):
        check_rig(_Bare())
    bare = _Bare()
    bare.fs, bare.n_inputs, bare.sensors = 0.0, 1, ("y",)
    with pytest.raises(ValueError, match="rig.fs must be > 0"):
        check_rig(bare)
    bare.fs, bare.sensors = 10.0, ["y"]
    with pytest.raises(TypeError, match="tuple"):
        check_rig(bare)
    bare.sensors, bare.n_inputs = ("y",), 1.5
    with pytest.raises(TypeError, match="n_inputs must be an integer"):
        check_rig(bare)
    bare.n_inputs = 1
    assert isinstance(bare, Rig) and check_rig(bare) is bare
    with pytest.raises(ValueError, match="takes 1 drive channel"):
        check_rig(bare, n_inputs=2)
