"""Continuous-time linear state-space models and their exact sampled simulation."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import scipy.linalg
import torch
from torch import Tensor, nn

from torchrr._checks import check_fs, check_tensor
from torchrr.rig.protocol import RigDivergedError, check_cost, check_drive, check_sensor_names

__all__ = ["FFT_MAX_LOG_GROWTH", "StateSpace", "LinearRig", "foh_matrices", "foh_simulate"]


def _as_matrix(x: Any, name: str) -> Tensor:
    t = x.detach() if isinstance(x, Tensor) else torch.as_tensor(np.asarray(x))
    # Integer and half-precision matrices convert to float64 exactly; complex ones are refused.
    if not (t.is_floating_point() or t.is_complex()) or t.dtype in (torch.float16, torch.bfloat16):
        t = t.to(torch.float64)
    check_tensor(t, name, ndim=2)
    return t.to(torch.float64)


def _check_abcd(A: Any, B: Any, C: Any, D: Any) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    A, B, C = _as_matrix(A, "A"), _as_matrix(B, "B"), _as_matrix(C, "C")
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square (n, n), got shape {tuple(A.shape)}.")
    if B.shape[0] != n:
        raise ValueError(f"B must be (n, q) = ({n}, q), got shape {tuple(B.shape)}.")
    if C.shape[1] != n:
        raise ValueError(f"C must be (o, n) = (o, {n}), got shape {tuple(C.shape)}.")
    o, q = C.shape[0], B.shape[1]
    D = torch.zeros(o, q, dtype=torch.float64) if D is None else _as_matrix(D, "D")
    if D.shape != (o, q):
        raise ValueError(f"D must be (o, q) = ({o}, {q}), got shape {tuple(D.shape)}.")
    return A, B, C, D


class StateSpace:
    """A continuous-time model ``x' = A x + B u``, ``y = C x + D u``.

    Returned by ``rig.linearize()``. The matrices are float64 tensors.

    Args:
        A: ``(n, n)`` state matrix.
        B: ``(n, q)`` input matrix.
        C: ``(o, n)`` output matrix.
        D: ``(o, q)`` feed-through matrix (zeros when ``None``).
        sensors: names of the ``o`` outputs.
    """

    def __init__(
        self, A: Any, B: Any, C: Any, D: Any = None, *, sensors: Iterable[str] | None = None
    ) -> None:
        self.A, self.B, self.C, self.D = _check_abcd(A, B, C, D)
        o = self.C.shape[0]
        self.sensors = (
            tuple(f"y{i}" for i in range(o)) if sensors is None else check_sensor_names(sensors)
        )
        if len(self.sensors) != o:
            raise ValueError(f"got {len(self.sensors)} sensor names for C with {o} rows.")

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        return self.B.shape[1]

    def poles(self) -> Tensor:
        """Eigenvalues of ``A`` (eq. 2.10 for the linear quarter car).

        Shape:
            - Output: ``(n,)`` complex128.
        """
        return torch.linalg.eigvals(self.A)

    def zeros(self, input: int = 0) -> dict[str, Tensor]:
        """Invariant zeros of each single-output channel from drive ``input`` (eq. 2.11).

        They are the finite generalised eigenvalues of the Rosenbrock pencil
        ``[[A, b], [c, d]] - s [[I, 0], [0, 0]]`` of each sensor.

        Returns:
            A dict from sensor name to its zeros (complex128), sorted by real then imaginary
            part.
        """
        A = self.A.numpy()
        n = A.shape[0]
        out: dict[str, Tensor] = {}
        for i, name in enumerate(self.sensors):
            top = np.hstack([A, self.B.numpy()[:, input : input + 1]])
            bot = np.hstack(
                [self.C.numpy()[i : i + 1], self.D.numpy()[i : i + 1, input : input + 1]]
            )
            pencil = np.vstack([top, bot])
            E = np.zeros_like(pencil)
            E[:n, :n] = np.eye(n)
            w = scipy.linalg.eigvals(pencil, E)
            w = w[np.isfinite(w)]
            # Infinite eigenvalues can come back as huge finite numbers in rounding.
            w = w[np.abs(w) < 1e10 * max(1.0, np.abs(A).max())]
            # Rounded real parts make the order of conjugate pairs reproducible.
            w = w[np.lexsort((w.imag, np.round(w.real, 8)))]
            out[name] = torch.from_numpy(w.astype(np.complex128))
        return out

    def frequency_response(self, freqs_hz: Any) -> Tensor:
        """Complex frequency response ``C (j w I - A)^-1 B + D`` at ``freqs_hz``.

        Shape:
            - Input ``freqs_hz``: ``(F,)`` in Hz.
            - Output: ``(o, q, F)`` complex128.
        """
        f = torch.as_tensor(freqs_hz, dtype=torch.float64).reshape(-1)
        s = 2j * torch.pi * f.to(torch.complex128)
        n = self.n_states
        eye = torch.eye(n, dtype=torch.complex128)
        A, B = self.A.to(torch.complex128), self.B.to(torch.complex128)
        X = torch.linalg.solve(s[:, None, None] * eye - A, B.expand(len(f), -1, -1))
        H = self.C.to(torch.complex128) @ X + self.D.to(torch.complex128)
        return H.permute(1, 2, 0)

    def to_rig(self, fs: float) -> LinearRig:
        """A :class:`LinearRig` simulating this model exactly at ``fs``."""
        return LinearRig(self.A, self.B, self.C, self.D, fs=fs, sensors=self.sensors)

    def __repr__(self) -> str:
        return (
            f"StateSpace(n_states={self.n_states}, n_inputs={self.n_inputs}, "
            f"sensors={self.sensors})"
        )


def _powers_rows(C: Tensor, Phi: Tensor, m: int) -> Tensor:
    """``C @ Phi^j`` for ``j = 0..m-1`` by doubling, shape ``(m, o, n)``."""
    G = C[None]
    P = Phi
    while G.shape[0] < m:
        G = torch.cat([G, G @ P], dim=0)
        P = P @ P
    return G[:m]


#: Largest growth of the impulse response over a record, ``max Re(pole) * duration``, that
#: the FFT convolution accepts (a factor 2). Its rounding error is relative to the largest
#: kernel sample, so a kernel that grows by ``G`` loses ``log10(G)`` digits in the early
#: samples (and overflows to NaN for long records); beyond this bound the exact discrete
#: recursion is used instead, which is accurate relative to each sample.
FFT_MAX_LOG_GROWTH = math.log(2.0)


def foh_matrices(A: Tensor, B: Tensor, T: float) -> tuple[Tensor, Tensor, Tensor]:
    """Exact first-order-hold discretisation ``(Phi, G0, G1)`` for the sample period ``T``.

    ``x_{k+1} = Phi x_k + G0 u_k + G1 (u_{k+1} - u_k)`` for ``u`` linear between samples,
    from one matrix exponential of ``[[A T, B T, 0], [0, 0, I], [0, 0, 0]]``.

    Shape:
        - A: ``(n, n)``; B: ``(n, q)``.
        - output: ``Phi (n, n)``, ``G0 (n, q)``, ``G1 (n, q)``.
    """
    n, q = B.shape
    M = torch.zeros(n + 2 * q, n + 2 * q, dtype=A.dtype, device=A.device)
    M[:n, :n] = A * T
    M[:n, n : n + q] = B * T
    M[n : n + q, n + q :] = torch.eye(q, dtype=A.dtype, device=A.device)
    E = torch.linalg.matrix_exp(M)
    return E[:n, :n], E[:n, n : n + q], E[:n, n + q :]


def foh_simulate(A: Tensor, B: Tensor, C: Tensor, D: Tensor, u: Tensor, fs: float) -> Tensor:
    """Exact response of a continuous-time model to a piecewise-linear drive, from rest.

    The model is discretised exactly under a first-order hold (``u`` linear between
    samples, :func:`foh_matrices`). For a model whose impulse response cannot grow by more
    than a factor 2 over the record (stable and marginally stable ones, see
    :data:`FFT_MAX_LOG_GROWTH`), the sampled response is a causal convolution with the
    discrete kernel, evaluated by FFT, which vectorises over time. An unstable model is
    simulated by the discrete recursion itself, in float64, which is exact up to rounding
    relative to each sample. Both are differentiable with respect to ``u`` and the matrices.

    Args:
        A, B, C, D: float64 model matrices on ``u``'s device.
        u: the drive; the computation follows its dtype (the recursion runs in float64).
        fs: sampling rate in Hz.

    Returns:
        The response; an empty batch gives an empty response.

    Raises:
        RuntimeError: when the response of an unstable model overflows the dtype (it grows
            as ``exp(max Re(pole) * t)``): the message gives the sample and the pole.

    Shape:
        - Input ``u``: ``(B, q, m)``.
        - Output: ``(B, o, m)``.
    """
    m = u.shape[-1]
    if u.shape[0] == 0:
        return u.new_zeros(0, C.shape[0], m)
    Phi, G0, G1 = foh_matrices(A, B, 1.0 / fs)
    max_re = float(torch.linalg.eigvals(A).real.max())
    if max_re * (m - 1) / fs > FFT_MAX_LOG_GROWTH:
        y = _foh_recursion(Phi, G0, G1, C, D, u)
        _check_finite_response(y, max_re, fs)
        return y
    return _foh_convolution(Phi, G0, G1, C, D, u)


def _foh_convolution(
    Phi: Tensor, G0: Tensor, G1: Tensor, C: Tensor, D: Tensor, u: Tensor
) -> Tensor:
    """The FOH response as a convolution with the discrete kernel, by FFT."""
    m = u.shape[-1]
    # x_{k+1} = Phi x_k + G0 u_k + G1 (u_{k+1} - u_k). With w_k = x_k - G1 u_k the update
    # is a plain convolution, w_{k+1} = Phi w_k + W u_k, from w_0 = -G1 u_0.
    W = Phi @ G1 + G0 - G1
    CP = _powers_rows(C, Phi, m)  # (m, o, n)
    H = torch.cat([(D + C @ G1)[None], CP[:-1] @ W], dim=0)  # (m, o, q)
    free = -(CP @ G1)  # (m, o, q), response to w_0
    dt = u.dtype
    H = H.to(dt).permute(1, 2, 0)
    nfft = 2 * m
    Hf = torch.fft.rfft(H, n=nfft)
    Uf = torch.fft.rfft(u, n=nfft)
    y = torch.fft.irfft(torch.einsum("oqf,bqf->bof", Hf, Uf), n=nfft)[..., :m]
    return y + torch.einsum("koq,bq->bok", free.to(dt), u[..., 0])


def _foh_recursion(Phi: Tensor, G0: Tensor, G1: Tensor, C: Tensor, D: Tensor, u: Tensor) -> Tensor:
    """The FOH response by the recursion ``x_{k+1} = Phi x_k + G0 u_k + G1 du_k``, float64."""
    u64 = u.to(torch.float64)
    # Drive terms of every step at once; the loop is one small matrix product per sample.
    steps = torch.einsum("nq,bqk->kbn", G0, u64[..., :-1]) + torch.einsum(
        "nq,bqk->kbn", G1, u64.diff(dim=-1)
    )
    x = u64.new_zeros(u.shape[0], Phi.shape[0])
    states = [x]
    phi_t = Phi.mT
    for step in steps:
        x = torch.addmm(step, x, phi_t)
        states.append(x)
    X = torch.stack(states, dim=-1)  # (B, n, m)
    y = torch.einsum("on,bnm->bom", C, X) + torch.einsum("oq,bqm->bom", D, u64)
    return y.to(u.dtype)


def _check_finite_response(y: Tensor, max_re: float, fs: float) -> None:
    """Raise when the response of an unstable model overflowed."""
    finite = torch.isfinite(y).flatten(0, 1).all(0)
    if bool(finite.all()):
        return
    k = int(torch.nonzero(~finite)[0])
    raise RigDivergedError(
        f"The response of the linear model became non-finite at sample {k} (t = {k / fs:.6g} "
        f"s): the model is unstable, with a pole of real part {max_re:.6g} 1/s, so its "
        f"response grows as exp({max_re:.6g} t) and overflows {y.dtype}. Simulate a shorter "
        "record or stabilise the model"
        + (" (or drive it in float64)." if y.dtype != torch.float64 else ".")
    )


class LinearRig(nn.Module):
    """A rig simulating any continuous-time MIMO state-space model exactly.

    ``x' = A x + B u``, ``y = C x + D u`` with ``u`` read as piecewise linear between samples
    (first-order hold) and ``x(0) = 0``. The result is exact up to rounding at any ``fs``,
    for unstable models too (see :func:`foh_simulate`); when an unstable model's growing
    response overflows, forward raises ``RuntimeError`` instead of returning ``inf``/NaN.

    Args:
        A: ``(n, n)`` state matrix.
        B: ``(n, q)`` input matrix.
        C: ``(o, n)`` output matrix.
        D: ``(o, q)`` feed-through (zeros when ``None``).
        fs: sampling rate in Hz.
        sensors: names of the ``o`` outputs (``y0``, ``y1``, ... when ``None``).
        default_cost: sensors a search minimises by default; ``None``: all of them.

    Shape:
        - Input ``u``: ``(B, q, m)`` with ``m >= 2``.
        - Output: ``(B, o, m)``, in ``u``'s dtype and on its device.

    Raises:
        RigDivergedError: when the response is not finite (see
            :class:`~torchrr.rig.RigDivergedError`).

    Example:
        >>> rig = LinearRig([[-1.0]], [[1.0]], [[1.0]], None, fs=100.0)
        >>> rig(torch.ones(2, 1, 10, dtype=torch.float64)).shape
        torch.Size([2, 1, 10])
    """

    differentiable = True

    def __init__(
        self,
        A: Any,
        B: Any,
        C: Any,
        D: Any = None,
        *,
        fs: float,
        sensors: Sequence[str] | None = None,
        default_cost: Sequence[str] | None = None,
    ) -> None:
        super().__init__()
        A, B, C, D = _check_abcd(A, B, C, D)
        self.register_buffer("A", A)
        self.register_buffer("B", B)
        self.register_buffer("C", C)
        self.register_buffer("D", D)
        self.fs = check_fs(fs)
        self.n_inputs = B.shape[1]
        o = C.shape[0]
        self.sensors = (
            tuple(f"y{i}" for i in range(o)) if sensors is None else check_sensor_names(sensors)
        )
        if len(self.sensors) != o:
            raise ValueError(f"got {len(self.sensors)} sensor names for C with {o} rows.")
        self.default_cost = None if default_cost is None else check_cost(self, default_cost)

    def forward(self, u: Tensor) -> Tensor:
        check_drive(u, self.n_inputs)
        dev = u.device
        mats = [x.to(device=dev) for x in (self.A, self.B, self.C, self.D)]
        y = foh_simulate(*mats, u, self.fs)
        if not bool(torch.isfinite(y).all()):
            items = torch.nonzero(~torch.isfinite(y).flatten(1).all(1)).flatten().tolist()
            raise RigDivergedError(
                f"LinearRig response became non-finite (batch item(s) {items}, fs={self.fs}, "
                f"{u.shape[-1]} samples): the drive is too large for the dtype {u.dtype} or "
                "the model is unstable (a pole with positive real part, see linearize().poles())."
            )
        return y

    def linearize(self) -> StateSpace:
        """The model itself as a :class:`StateSpace`."""
        return StateSpace(self.A, self.B, self.C, self.D, sensors=self.sensors)

    def extra_repr(self) -> str:
        return (
            f"n_states={self.A.shape[0]}, n_inputs={self.n_inputs}, fs={self.fs}, "
            f"sensors={self.sensors}"
        )
