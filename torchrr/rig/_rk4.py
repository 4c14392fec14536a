"""Fixed-step RK4 for systems with one cubic nonlinearity, with its exact discrete adjoint.

The model is ``x' = A x + B u(t) + e (c . x)^3`` (the quarter car of eqs. 2.1-2.2 has this
form with ``c . x`` the spring deflection of eq. 2.4). Everything in an RK4 step is linear
except the four cubes, so one step is

    d_i = a_i . [x, g] + beta_i(u)        g_i = d_i^3        (stages i = 1..4)
    x_new = M [x, g] + rho(u)

with constant coefficients. They are found once, by running the RK4 formulas on
coefficient vectors. The time loop then costs about ten small numpy calls per step, which
matters because a loop over a (B, 4) state is bound by per-call overhead, not by
arithmetic. The backward pass is the exact adjoint of the same discrete map, so gradients
are those of the computed trajectory, and no autograd graph over the steps is stored
(each sample interval is recomputed from its stored start state).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

_CHECK_EVERY = 256  # sample intervals between divergence checks (at most)
_CHUNK_ELEMENTS = 1 << 22  # drive terms computed at once (32 MiB of float64), bounds memory


class LureRK4:
    """Precomputed RK4 step coefficients for ``x' = A x + B u + e (c . x)^3``.

    Args:
        A: ``(n, n)``; B: ``(n, q)``; e: ``(n,)``; c: ``(n,)`` float64 arrays.
        T: sample period in s.
        substeps: RK4 steps per sample interval, ``h = T / substeps``.
    """

    def __init__(self, A, B, e, c, T: float, substeps: int) -> None:
        A, B, e, c = (np.asarray(v, dtype=np.float64) for v in (A, B, e, c))
        n, q = B.shape
        S = substeps
        h = T / S
        nu = 3 * q  # u at t, t + h/2, t + h
        nv = n + nu + 4  # basis: x, u stages, g_1..g_4
        ucol = [slice(n + j * q, n + (j + 1) * q) for j in range(3)]
        gcol = [n + nu + i for i in range(4)]

        def slope(X: np.ndarray, j: int, i: int) -> np.ndarray:
            K = A @ X
            K[:, ucol[j]] += B
            K[:, gcol[i]] += e
            return K

        X1 = np.zeros((n, nv))
        X1[:, :n] = np.eye(n)
        K1 = slope(X1, 0, 0)
        X2 = X1 + h / 2 * K1
        K2 = slope(X2, 1, 1)
        X3 = X1 + h / 2 * K2
        K3 = slope(X3, 1, 2)
        X4 = X1 + h * K3
        K4 = slope(X4, 2, 3)
        Xn = X1 + h / 6 * (K1 + 2 * K2 + 2 * K3 + K4)
        Dst = np.stack([c @ X for X in (X1, X2, X3, X4)])  # (4, nv)

        xg = np.r_[np.arange(n), gcol]
        self.n, self.q, self.S = n, q, S
        # Augmented step vector z = [x (n), g (4), beta (4), rho (n)].
        nz = n + 4 + 4 + n
        a = np.zeros((4, nz))
        a[:, : n + 4] = Dst[:, xg]
        a[np.arange(4), n + 4 + np.arange(4)] = 1.0
        Mz = np.zeros((n, nz))
        Mz[:, : n + 4] = Xn[:, xg]
        Mz[:, n + 8 :] = np.eye(n)
        self.a, self.M = a, Mz
        # beta and rho of substep s from [u_k, u_{k+1} - u_k]: u at the three stage times is
        # u_k + (u_{k+1} - u_k) tau_j with tau = (s, s + 1/2, s + 1) / S.
        bu = np.stack([Dst[:, ucol[j]] for j in range(3)], axis=1)  # (4, 3, q)
        ru = np.stack([Xn[:, ucol[j]] for j in range(3)], axis=1)  # (n, 3, q)
        coef = np.concatenate([bu, ru], axis=0)  # (4 + n, 3, q)
        Q = np.zeros((S, 4 + n, 2 * q))
        for s in range(S):
            tau = (s + np.array([0.0, 0.5, 1.0])) / S
            Q[s, :, :q] = coef.sum(axis=1)
            Q[s, :, q:] = np.einsum("rjq,j->rq", coef, tau)
        self.Q = Q.reshape(S * (4 + n), 2 * q)


def _drive_terms(u: np.ndarray) -> np.ndarray:
    """``[u_k, u_{k+1} - u_k]`` per sample interval, shape ``(m - 1, 2q, B)``."""
    uk = u[:, :, :-1]
    du = np.diff(u, axis=-1)
    return np.ascontiguousarray(np.concatenate([uk, du], axis=1).transpose(2, 1, 0))


def _forward(rk: LureRK4, u: np.ndarray) -> tuple[np.ndarray, int | None]:
    """States at the sample instants, ``(m, n, B)``, and the first non-finite sample."""
    n, S = rk.n, rk.S
    Bsz, _, m = u.shape
    UD = _drive_terms(u)
    X = np.zeros((m, n, Bsz))
    # A ring of step buffers z = [x, g, beta, rho]: substep j reads buffer j % P and writes
    # its new state into buffer (j + 1) % P, so no state is copied between steps.
    P = max(S, 2)
    Z = np.zeros((P, 2 * n + 8, Bsz))
    d = np.empty((4, Bsz))
    tmp = np.empty(Bsz)
    a_rows = [rk.a[i] for i in range(4)]
    Mz, Q = rk.M, rk.Q
    # Views bound once: indexing inside the loop would cost as much as the arithmetic.
    zs = [Z[j] for j in range(P)]
    gz = [[Z[j, n + i] for i in range(4)] for j in range(P)]
    xs = [Z[j, :n] for j in range(P)]
    di = [d[i] for i in range(4)]
    Wv = {b0: Z[b0 : b0 + S, n + 4 :] for b0 in {0, S % P}}
    dot, mul = np.dot, np.multiply
    bad = None
    # Sample intervals per chunk: up to _CHECK_EVERY, fewer when the substeps are many.
    every = max(1, min(_CHECK_EVERY, _CHUNK_ELEMENTS // (S * (4 + n) * max(Bsz, 1))))
    with np.errstate(over="ignore", invalid="ignore"):
        for c0 in range(0, m - 1, every):
            c1 = min(c0 + every, m - 1)
            # beta and rho of every substep of the chunk in one call.
            Wc = np.matmul(Q, UD[c0:c1]).reshape(c1 - c0, S, 4 + n, Bsz)
            for k in range(c0, c1):
                b0 = (k * S) % P
                Wv[b0][...] = Wc[k - c0]
                for j in range(b0, b0 + S):
                    z, g = zs[j], gz[j]
                    for i in range(4):
                        dot(a_rows[i], z, out=di[i])
                        mul(di[i], di[i], out=tmp)
                        mul(tmp, di[i], out=g[i])
                    dot(Mz, z, out=xs[(j + 1) % P])
                X[k + 1] = xs[(b0 + S) % P]
            if not np.isfinite(X[c1]).all():
                bad = int(np.argmax(~np.isfinite(X[: c1 + 1]).all(axis=(1, 2))))
                break
    return X, bad


def _backward(rk: LureRK4, u: np.ndarray, X: np.ndarray, gX: np.ndarray) -> np.ndarray:
    """Exact adjoint of :func:`_forward`: gradient of ``sum(gX * X)`` w.r.t. ``u``."""
    n, S, q = rk.n, rk.S, rk.q
    Bsz, _, m = u.shape
    UD = _drive_terms(u)
    a, Mz, Q = rk.a, rk.M, rk.Q
    QT = np.ascontiguousarray(Q.T)
    MT = np.ascontiguousarray(Mz.T)  # (nz, n)
    nz = MT.shape[0]
    a_cols = [np.ascontiguousarray(a[i][:, None]) for i in range(4)]
    a_rows = [a[i] for i in range(4)]
    Z = np.zeros((S + 1, nz, Bsz))
    D = np.empty((S, 4, Bsz))
    J = np.empty((S, 4, Bsz))
    LW = np.empty((S, 4 + n, Bsz))  # adjoints of beta and rho of each substep
    LWflat = LW.reshape(S * (4 + n), Bsz)
    gUD = np.empty_like(UD)
    lzs = [np.empty((nz, Bsz)), np.empty((nz, Bsz))]
    outer = np.empty((nz, Bsz))
    tmp = np.empty(Bsz)
    zs = [Z[s] for s in range(S + 1)]
    xs = [Z[s, :n] for s in range(S + 1)]
    gz = [[Z[s, n + i] for i in range(4)] for s in range(S)]
    dv = [[D[s, i] for i in range(4)] for s in range(S)]
    jv = [[J[s, i] for i in range(4)] for s in range(S)]
    lwv = [[LW[s, i] for i in range(4)] for s in range(S)]
    lwr = [LW[s, 4:] for s in range(S)]
    W = Z[:S, n + 4 :]
    dot, mul, add = np.dot, np.multiply, np.add
    lam = np.zeros((n, Bsz))
    flip = 0
    for k in range(m - 2, -1, -1):
        lam += gX[k + 1]
        # Recompute the interval from its stored start state, exactly as in the forward.
        W[...] = (Q @ UD[k]).reshape(S, 4 + n, Bsz)
        xs[0][...] = X[k]
        for s in range(S):
            z, g, d = zs[s], gz[s], dv[s]
            for i in range(4):
                dot(a_rows[i], z, out=d[i])
                mul(d[i], d[i], out=tmp)
                mul(tmp, d[i], out=g[i])
            dot(Mz, z, out=xs[s + 1])
        mul(D, D, out=J)
        J *= 3.0  # d(d^3)/dd
        for s in range(S - 1, -1, -1):
            lwr[s][...] = lam
            lz = lzs[flip]
            flip ^= 1
            dot(MT, lam, out=lz)
            for i in range(3, -1, -1):
                ld = lwv[s][i]
                mul(lz[n + i], jv[s][i], out=ld)
                mul(a_cols[i], ld, out=outer)
                add(lz, outer, out=lz)
            lam = lz[:n]
        dot(QT, LWflat, out=gUD[k])
    # Back from [u_k, u_{k+1} - u_k] to u.
    g_uk, g_du = gUD[:, :q], gUD[:, q:]  # (m - 1, q, B)
    gu = np.zeros((m, q, Bsz))
    gu[:-1] += g_uk - g_du
    gu[1:] += g_du
    return gu.transpose(2, 1, 0)


class _RK4Trajectory(torch.autograd.Function):
    """Autograd wrapper: ``u (B, q, m)`` float64 -> states ``(B, n, m)`` at the samples."""

    @staticmethod
    def forward(ctx, u: Tensor, rk: LureRK4, on_diverge) -> Tensor:  # type: ignore[override]
        un = u.detach().cpu().numpy()
        X, bad = _forward(rk, un)
        if bad is not None:
            on_diverge(bad, X)
        ctx.rk = rk
        # A permuted view, no copy; saved as an output so in-place edits are caught.
        out = torch.from_numpy(X).permute(2, 1, 0).to(u.device)
        ctx.save_for_backward(u, out)
        return out

    @staticmethod
    def backward(ctx, gout: Tensor):  # type: ignore[override]
        u, out = ctx.saved_tensors
        X = out.detach().cpu().numpy().transpose(2, 1, 0)
        gX = np.ascontiguousarray(gout.detach().cpu().numpy().transpose(2, 1, 0))
        gu = _backward(ctx.rk, u.detach().cpu().numpy(), X, gX)
        return torch.from_numpy(np.ascontiguousarray(gu)).to(u.device), None, None


def rk4_states(rk: LureRK4, u: Tensor, on_diverge) -> Tensor:
    """States ``(B, n, m)`` at the sample instants for a float64 drive ``u (B, q, m)``.

    ``on_diverge(k, X)`` is called with the first sample index whose state is not finite.
    """
    return _RK4Trajectory.apply(u, rk, on_diverge)
