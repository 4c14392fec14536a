"""Identification from a recorded run (H1 FRF, FIR stand-in rig) and the file-exchange rig."""

from __future__ import annotations

import sys
import textwrap
import threading
import time

import numpy as np
import pytest
import scipy.signal
import torch

from torchrr import io
from torchrr.hil import FileExchangeRig, align_lag
from torchrr.recording import Recording
from torchrr.rig import check_rig
from torchrr.sysid import FIRRig, frf_h1, identify

F64 = torch.float64


def mimo_filters(u: np.ndarray) -> np.ndarray:
    """Two outputs of two inputs through known IIR filters (the reference FRFs)."""
    b1, a1 = scipy.signal.butter(2, 0.2)
    b2, a2 = [0.5, 0.3], [1.0, -0.4]
    z0 = scipy.signal.lfilter(b1, a1, u[0]) + scipy.signal.lfilter(b2, a2, u[1])
    z1 = scipy.signal.lfilter(b2, a2, u[0]) - 2.0 * u[1]
    return np.stack([z0, z1])


def test_h1_frf_matches_the_filters_frequency_response():
    u = np.random.default_rng(0).standard_normal((2, 40000))
    z = mimo_filters(u)
    frf = frf_h1(torch.from_numpy(u)[None], torch.from_numpy(z)[None], fs=1.0, nperseg=256)
    w = 2 * np.pi * frf.f
    _, h11 = scipy.signal.freqz(*scipy.signal.butter(2, 0.2), worN=w)
    _, h12 = scipy.signal.freqz([0.5, 0.3], [1.0, -0.4], worN=w)
    ref = np.stack([np.stack([h11, h12], -1), np.stack([h12, -2.0 * np.ones_like(h12)], -1)], 1)
    assert frf.H.shape == (129, 2, 2) and frf.coherence.shape == (129, 2)
    assert np.abs(frf.H - ref).max() < 0.03  # Welch estimation error at 40000 samples
    assert frf.coherence.min() > 0.98  # noise-free and linear


def test_h1_siso_is_csd_over_welch_and_noise_lowers_coherence():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(8000)
    z = scipy.signal.lfilter([0.3, 0.2], [1.0, -0.5], u)
    frf = frf_h1(torch.from_numpy(u)[None, None], torch.from_numpy(z)[None, None], fs=50.0)
    f, puz = scipy.signal.csd(u, z, fs=50.0, nperseg=1024)
    _, puu = scipy.signal.welch(u, fs=50.0, nperseg=1024)
    np.testing.assert_allclose(frf.H[:, 0, 0], puz / puu, rtol=1e-10)
    z_noisy = z + rng.standard_normal(z.size)
    _, coh = scipy.signal.coherence(u, z_noisy, fs=50.0, nperseg=1024)
    noisy = frf_h1(torch.from_numpy(u)[None, None], torch.from_numpy(z_noisy)[None, None], fs=50.0)
    np.testing.assert_allclose(noisy.coherence[:, 0], coh, rtol=1e-8, atol=1e-12)
    assert noisy.coherence.mean() < frf.coherence.mean()


def test_identify_recovers_an_fir_system_and_follows_the_rig_protocol():
    rng = np.random.default_rng(2)
    h = rng.standard_normal((2, 2, 12))
    u = rng.standard_normal((2, 3000))
    z = np.stack([sum(np.convolve(u[j], h[i, j])[:3000] for j in range(2)) for i in range(2)])
    rig = identify(torch.from_numpy(u)[None], torch.from_numpy(z)[None], n_taps=16, fs=10.0)
    check_rig(rig)
    np.testing.assert_allclose(rig.taps[..., :12].numpy(), h, atol=1e-9)
    np.testing.assert_allclose(rig.taps[..., 12:].numpy(), 0.0, atol=1e-9)
    u_new = torch.from_numpy(rng.standard_normal((3, 2, 500)))
    z_new = rig(u_new)
    ref = [sum(np.convolve(u_new[b, j].numpy(), h[0, j])[:500] for j in range(2)) for b in range(3)]
    np.testing.assert_allclose(z_new[:, 0].numpy(), np.stack(ref), atol=1e-8)
    # Differentiable: gradients reach the drive.
    u_new.requires_grad_(True)
    rig(u_new).square().sum().backward()
    assert u_new.grad is not None and torch.isfinite(u_new.grad).all()


def test_identified_rig_reproduces_a_linear_rig(mimo_rig):
    g = torch.Generator().manual_seed(3)
    u = torch.randn(1, 2, 6000, dtype=F64, generator=g)
    z = Recording(mimo_rig(u), mimo_rig.fs, mimo_rig.sensors)
    fir = identify(Recording(u, mimo_rig.fs, ("f1", "f2")), z, n_taps=200, delay=2)
    assert fir.sensors == mimo_rig.sensors and fir.fs == mimo_rig.fs
    u_test = torch.randn(1, 2, 1500, dtype=F64, generator=g)
    z_true, z_fir = mimo_rig(u_test), fir(u_test)
    rel = (z_true - z_fir).norm(dim=-1) / z_true.norm(dim=-1)
    assert float(rel.max()) < 0.03


def test_identify_refuses_bad_input():
    u = torch.zeros(1, 1, 100, dtype=F64)
    with pytest.raises(ValueError, match="fs="):
        identify(u, u, n_taps=4)
    with pytest.raises(ValueError, match="need more than 100 samples"):
        identify(u, u, n_taps=100, fs=1.0)
    with pytest.raises(ValueError, match="one identification recording"):
        frf_h1(torch.zeros(2, 1, 100, dtype=F64), torch.zeros(2, 1, 100, dtype=F64), fs=1.0)
    with pytest.raises(ValueError, match="delay"):
        FIRRig(torch.zeros(1, 1, 4, dtype=F64), fs=1.0, sensors=("a",), delay=4)


# -- file exchange --------------------------------------------------------------------------

CONTROLLER = """
import sys
import torch
from torchrr import io
from torchrr.recording import Recording
from torchrr.rig import LinearRig

drive, response, lag = sys.argv[1], sys.argv[2], int(sys.argv[3])
u = io.load(drive).data
A = torch.tensor([[0.0, 1.0], [-400.0, -8.0]], dtype=torch.float64)
rig = LinearRig(A, [[0.0], [1.0]], [[1.0, 0.0], [0.0, 1.0]], None, fs=100.0)
z = rig(u)
pre = torch.zeros(1, 3, lag, dtype=torch.float64)  # recording starts before the drive
data = torch.cat([pre, torch.cat([u, z], 1)], -1)
io.save(response, Recording(data, 100.0, ("command", "disp", "vel")), datatype="float")
"""


def controller_rig():
    from torchrr.rig import LinearRig

    A = torch.tensor([[0.0, 1.0], [-400.0, -8.0]], dtype=F64)
    return LinearRig(A, [[0.0], [1.0]], [[1.0, 0.0], [0.0, 1.0]], None, fs=100.0)


def test_file_exchange_with_a_command_aligns_and_trims(tmp_path):
    script = tmp_path / "controller.py"
    script.write_text(textwrap.dedent(CONTROLLER))
    rig = FileExchangeRig(
        tmp_path / "exchange",
        fs=100.0,
        n_inputs=1,
        sensors=("disp", "vel"),
        command=[sys.executable, str(script), "{drive}", "{response}", "7"],
        reference="command",
        max_lag=20,
        timeout=60.0,
        poll=0.05,
    )
    check_rig(rig)
    u = torch.sin(torch.linspace(0, 20, 300, dtype=F64))[None, None].repeat(2, 1, 1)
    u[1] *= 0.5
    z = rig(u)
    assert rig.lags == [7, 7]
    expected = controller_rig()(u.float().double())  # the drive file holds int16 counts
    torch.testing.assert_close(z, expected, rtol=1e-3, atol=1e-6)
    assert sorted(p.name for p in (tmp_path / "exchange").iterdir()) == [
        "run_0001.drv",
        "run_0001.rsp",
        "run_0002.drv",
        "run_0002.rsp",
    ]


def test_file_exchange_waits_for_the_response_file(tmp_path):
    rig = FileExchangeRig(
        tmp_path, fs=100.0, n_inputs=1, sensors=("disp", "vel"), poll=0.05, timeout=20.0
    )
    u = torch.randn(1, 1, 200, dtype=F64)

    def controller():
        drive = tmp_path / "run_0001.drv"
        while not drive.exists():
            time.sleep(0.02)
        time.sleep(0.1)
        played = io.load(drive)
        z = controller_rig()(played.data)
        io.save(tmp_path / "run_0001.rsp", Recording(z, 100.0, ("disp", "vel")), datatype="float")

    thread = threading.Thread(target=controller)
    thread.start()
    z = rig(u)
    thread.join()
    assert z.shape == (1, 2, 200) and rig.lags == [0]


def test_file_exchange_timeout_dry_run_and_refusals(tmp_path):
    u = torch.randn(1, 1, 50, dtype=F64)
    rig = FileExchangeRig(tmp_path, fs=100.0, n_inputs=1, sensors=("a",), timeout=0.2, poll=0.05)
    with pytest.raises(TimeoutError, match="run_0001.rsp"):
        rig(u)
    dry = FileExchangeRig(tmp_path / "dry", fs=100.0, n_inputs=1, sensors=("a",), dry_run=True)
    with pytest.warns(UserWarning, match="nothing played"):
        z = dry(u.repeat(2, 1, 1))
    assert torch.isnan(z).all() and len(list((tmp_path / "dry").glob("*.drv"))) == 2
    with pytest.raises(TypeError, match="no shell"):
        FileExchangeRig(tmp_path, fs=1.0, n_inputs=1, sensors=("a",), command="play drive.drv")
    with pytest.raises(ValueError, match="unknown file suffix"):
        FileExchangeRig(tmp_path, fs=1.0, n_inputs=1, sensors=("a",), drive_suffix=".wav")

    def refuse(drive):
        raise ValueError("peak above the actuator's stroke")

    checked = FileExchangeRig(tmp_path / "c", fs=100.0, n_inputs=1, sensors=("a",), check=refuse)
    with pytest.raises(ValueError, match="stroke"):
        checked(u)
    assert not (tmp_path / "c").exists() or not any((tmp_path / "c").iterdir())


def test_align_lag_finds_the_pre_trigger():
    rng = np.random.default_rng(4)
    drive = rng.standard_normal(400)
    recorded = np.concatenate([np.zeros(13), drive, np.zeros(5)])
    assert align_lag(drive, recorded, 18) == 13
