"""A rig identified from a recorded run: FRF estimates and a stand-in rig.

A lab has no simulator, only a system-identification run: a broadband drive played on the
rig and the responses it recorded. From it,

- :func:`frf_h1` estimates the frequency response functions by the H1 estimator,
  ``H(f) = G_zu(f) G_uu(f)^-1`` from Welch cross-spectral matrices (``scipy.signal.csd``),
  with the multiple coherence of every response channel; :func:`plot_frf` draws magnitude,
  phase and coherence;
- :func:`identify` fits a stand-in rig, :class:`FIRRig`: a multi-input multi-output FIR
  model ``z[t] = sum_k h[k] u[t - k + delay]`` fitted by regularised least squares on the
  recorded samples. It follows the :class:`~torchrr.rig.Rig` protocol and is differentiable,
  so the search, the evaluation and iterative correction run offline on measured data alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal
import torch
import torch.nn.functional as F
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr.params import Params
from torchrr.recording import Recording, signal_data
from torchrr.rig.protocol import check_drive, check_sensor_names

__all__ = ["FRF", "FIRRig", "frf_h1", "identify", "plot_frf"]


class FRF:
    """Frequency response estimate: ``H`` ``(F, o, q)`` and multiple coherence ``(F, o)``.

    Attributes:
        f: frequencies in Hz, ``(F,)``.
        H: complex FRF from each drive to each response, ``(F, o, q)``.
        coherence: multiple coherence of each response with all drives, in [0, 1], ``(F, o)``.
    """

    def __init__(self, f: np.ndarray, H: np.ndarray, coherence: np.ndarray) -> None:
        self.f, self.H, self.coherence = f, H, coherence


def _arrays(u: Any, z: Any, fs: float | None) -> tuple[np.ndarray, np.ndarray, float]:
    """Drive ``(q, m)`` and response ``(o, m)`` numpy arrays of one recording, and the rate."""
    rates = [x.fs for x in (u, z) if isinstance(x, Recording)]
    if fs is None and not rates:
        raise ValueError("Give fs= (the sampling rate in Hz) or Recordings that carry it.")
    fs = float(fs if fs is not None else rates[0])
    for r in rates:
        if abs(r - fs) > 1e-9 * fs:
            raise ValueError(f"The recordings are at {rates} Hz but fs={fs:g} Hz was given.")
    u, z = signal_data(u), signal_data(z)
    _checks.check_signal(u, "u")
    _checks.check_signal(z, "z")
    if u.shape[0] != 1 or z.shape[0] != 1 or u.shape[-1] != z.shape[-1]:
        raise ValueError(
            f"Give one identification recording, drives (1, q, m) and responses (1, o, m), got "
            f"{tuple(u.shape)} and {tuple(z.shape)}."
        )
    return u[0].detach().cpu().double().numpy(), z[0].detach().cpu().double().numpy(), fs


def frf_h1(u: Any, z: Any, *, fs: float | None = None, nperseg: int = 1024) -> FRF:
    """H1 estimate of the FRF matrix and the multiple coherence (Welch, Hann, 50 % overlap).

    ``H(f) = G_zu(f) G_uu(f)^-1`` with ``G_zu[i, j] = csd(u_j, z_i)`` and ``G_uu[j, k] =
    csd(u_k, u_j)``; the multiple coherence of response i is
    ``G_zu[i] G_uu^-1 G_zu[i]^H / G_zz[i, i]``, which is the ordinary coherence for one
    drive. H1 is unbiased by noise on the responses, not by noise on the drives.

    Args:
        u: drives ``(1, q, m)`` (tensor or Recording).
        z: responses ``(1, o, m)``.
        fs: sampling rate in Hz (taken from Recordings when not given).
        nperseg: samples per Welch segment (frequency resolution ``fs / nperseg``).

    Returns:
        An :class:`FRF`.
    """
    u, z, fs = _arrays(u, z, fs)
    nperseg = _checks.check_int(nperseg, "nperseg", minimum=8)
    if nperseg > u.shape[-1]:
        raise ValueError(f"nperseg={nperseg} is longer than the recording ({u.shape[-1]} samples).")
    kw = dict(fs=fs, nperseg=nperseg, window="hann")
    # csd(x, y) averages conj(X) Y. Broadcast [a, b] pairs give (F, q, q) with
    # Suu[k, j] = E[conj(U_k) U_j] and (F, o, q) with Gzu[i, k] = E[conj(U_k) Z_i].
    f, Suu = scipy.signal.csd(u[None, :, :], u[:, None, :], **kw)
    _, Gzu = scipy.signal.csd(u[None, :, :], z[:, None, :], **kw)
    _, Gzz = scipy.signal.welch(z, **kw)  # (o, F)
    Suu, Gzu = Suu.transpose(2, 1, 0), Gzu.transpose(2, 0, 1)
    # Z = H U gives Gzu = H Suu^T, so H^T = Suu^-1 Gzu^T.
    H = np.linalg.solve(Suu, Gzu.transpose(0, 2, 1)).transpose(0, 2, 1)
    explained = np.einsum("foq,foq->fo", H.conj(), Gzu).real  # E|(H U)_i|^2
    coherence = np.clip(explained / np.maximum(Gzz.T, np.finfo(float).tiny), 0.0, 1.0)
    return FRF(f, H, coherence)


def plot_frf(
    frf: FRF,
    path: str | Path,
    *,
    drives: Sequence[str] | None = None,
    sensors: Sequence[str] | None = None,
) -> Path:
    """Magnitude (dB), phase and coherence of every drive-to-response FRF, as a figure file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from torchrr._files import atomic_write

    _, o, q = frf.H.shape
    drives = list(drives or [f"u{j}" for j in range(q)])
    sensors = list(sensors or [f"z{i}" for i in range(o)])
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8))
    for i in range(o):
        for j in range(q):
            label = f"{drives[j]} -> {sensors[i]}"
            axes[0].semilogx(
                frf.f[1:], 20 * np.log10(np.abs(frf.H[1:, i, j]) + 1e-300), label=label
            )
            axes[1].semilogx(frf.f[1:], np.degrees(np.angle(frf.H[1:, i, j])), label=label)
        axes[2].semilogx(frf.f[1:], frf.coherence[1:, i], label=sensors[i])
    axes[0].set_ylabel("|H| [dB]")
    axes[1].set_ylabel("phase [deg]")
    axes[2].set_ylabel("coherence")
    axes[2].set_xlabel("frequency [Hz]")
    axes[0].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
    return path


class FIRRig(Params, nn.Module):
    """A MIMO FIR model of a rig: ``z[t] = sum_k taps[:, :, k] u[t - k + delay]``.

    ``delay`` taps look ahead, which a sampled, anti-aliased rig response may need; the
    drive is taken as zero before its first and after its last sample (the rig at rest).
    Follows the :class:`~torchrr.rig.Rig` protocol and is differentiable.

    Args:
        taps: impulse responses ``(o, q, n_taps)``.
        fs: sampling rate in Hz.
        sensors: names of the ``o`` responses.
        delay: taps ahead of the current sample, ``0 <= delay < n_taps``.

    Shape:
        - Input ``u``: ``(B, q, m)``.
        - Output: ``(B, o, m)``.
    """

    differentiable = True

    def __init__(self, taps: Tensor, *, fs: float, sensors: Sequence[str], delay: int = 0) -> None:
        super().__init__()
        _checks.check_tensor(taps, "taps", ndim=3)
        self.register_buffer("taps", taps)
        self.fs = _checks.check_fs(fs)
        self.sensors = check_sensor_names(sensors)
        if len(self.sensors) != taps.shape[0]:
            raise ValueError(f"taps has {taps.shape[0]} outputs but {len(self.sensors)} sensors.")
        self.n_inputs = taps.shape[1]
        self.delay = _checks.check_int(delay, "delay", minimum=0)
        if self.delay >= taps.shape[-1]:
            raise ValueError(f"delay={delay} must be below the {taps.shape[-1]} taps.")

    def forward(self, u: Tensor) -> Tensor:
        check_drive(u, self.n_inputs)
        n = self.taps.shape[-1]
        # conv1d correlates: flip the taps so that output t sums taps[k] * u[t - k + delay].
        padded = F.pad(u, (n - 1 - self.delay, self.delay))
        return F.conv1d(padded, self.taps.to(u.dtype).flip(-1))

    def extra_repr(self) -> str:
        o, q, n = self.taps.shape
        return f"n_taps={n}, delay={self.delay}, fs={self.fs}, n_inputs={q}, sensors={self.sensors}"


def identify(
    u: Any,
    z: Any,
    *,
    n_taps: int,
    fs: float | None = None,
    sensors: Sequence[str] | None = None,
    delay: int = 0,
    alpha: float = 0.0,
) -> FIRRig:
    """Fit a :class:`FIRRig` to a recorded identification run by (ridge) least squares.

    Every response channel is regressed on the ``n_taps`` lagged samples of every drive
    (the convolution matrix of the drive, zero before the record), with ridge constant
    ``alpha`` in singular-value units (as :class:`torchrr.nn.Ridge`). A linear rig whose
    impulse response decays within ``n_taps - delay`` samples is recovered to the noise.

    Args:
        u: drives ``(1, q, m)`` (tensor or Recording).
        z: responses ``(1, o, m)``.
        n_taps: FIR length.
        fs: sampling rate in Hz (taken from Recordings when not given).
        sensors: response names (a Recording's channel names when not given).
        delay: taps ahead of the current sample.
        alpha: ridge constant ``>= 0``.
    """
    names = sensors or (z.channels if isinstance(z, Recording) else None)
    u, z, fs = _arrays(u, z, fs)
    n_taps = _checks.check_int(n_taps, "n_taps", minimum=1)
    alpha = _checks.check_positive(alpha, "alpha", allow_zero=True)
    q, m = u.shape
    if n_taps * q >= m:
        raise ValueError(
            f"n_taps * drives = {n_taps * q} regressors need more than {m} samples; record a "
            "longer run or use fewer taps."
        )
    padded = np.pad(u, ((0, 0), (n_taps - 1 - delay, delay)))
    # Row t holds u[:, t - k + delay] for k = 0..n_taps-1, drive-major.
    windows = np.lib.stride_tricks.sliding_window_view(padded, n_taps, axis=1)[:, :m, ::-1]
    X = windows.transpose(1, 0, 2).reshape(m, q * n_taps)
    U, s, Vt = np.linalg.svd(X, full_matrices=False)
    keep = s > s[0] * max(X.shape) * np.finfo(float).eps
    d = s[keep] / (s[keep] ** 2 + alpha**2)
    coef = (Vt[keep].T * d) @ (U[:, keep].T @ z.T)  # (q * n_taps, o)
    taps = torch.from_numpy(np.ascontiguousarray(coef.T.reshape(-1, q, n_taps)))
    names = names or tuple(f"z{i}" for i in range(z.shape[0]))
    return FIRRig(taps, fs=fs, sensors=names, delay=delay)
