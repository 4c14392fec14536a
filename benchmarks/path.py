"""Regularisation path vs. refitting per grid value, at the dissertation's sizes.

Sizes follow the nonlinear case at 350 Hz (section 7.1): two response channels and one
drive, windows of s = 1925 samples (5.5 s), n = 7000 windows, so X is 7000 x 3850 and Y is
7000 x 1925. The signals are random smooth drives pushed through two resonant filters plus
1 % sensor noise, windowed with ``torch.nn.functional.unfold`` (Hankel structure) and
z-scored per column (eqs. 3.50-3.52); predictions are unscaled before ADA.

(a) the dissertation's loop: for each grid value build beta from the truncated SVD
    (eq. 3.19) or the ridge filter (eq. 3.23), predict X_val @ beta, unscale, and ADA-merge
    with fold(Y) / fold(ones);
(b) the path from the raw validation signal, as ``ReconstructionPath`` computes it: the scores
    ``X_val @ weights_`` from FFT cross-correlations of z_val
    (``torchrr.functional.window_scores``) instead of the window matrix, then the low-rank
    ADA of the whole grid (``torchrr.functional.ada_path``). For reference, the window-matrix
    route (scores ``X_val @ weights_``, then ``ada_path``) is timed once as well.
(c) at stride 1, the path as an FIR filter of the record inside and the low-rank ADA at its
    two ends (``torchrr.functional.ada_path_fir``), on the validation record and on one five
    times as long, against (b) on the same record.

Both share the decomposition, which is timed on its own (torch SVD of X, numpy SVD on
request, and the Gram-matrix route ``decomposition="gram"``: eigendecomposition of X'X).
Accuracy is the largest, over the grid, of ``max|a - b| / max|b|``.

Usage: ``python benchmarks/path.py [--small] [--subset K] [--numpy-svd]``.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import platform
import time

import numpy as np
import scipy.signal
import torch
import torch.nn.functional as tF

from torchrr.functional import (
    WindowSpec,
    ada_fir_taps,
    ada_path,
    ada_path_fir,
    ada_path_fir_is_cheaper,
    window_scores,
)
from torchrr.nn.regressors import PCR, Ridge


def merged_from_signal(path, zv, grid, *, size, x_mean, x_std, **kw):
    """(b): scores from the raw signal, then the low-rank ADA of every grid value."""
    scores = window_scores(zv, path.weights_, size=size, mean=x_mean, std=x_std)
    return ada_path(scores, path.loadings_, path.filters(grid), WindowSpec(size), **kw)


def merged_fir(path, zv, grid, *, size, channels, x_mean, x_std, y_scale, y_offset, length):
    """(c): the stride-1 path as an FIR filter inside, the low-rank ADA at the two ends."""
    taps, const, level = ada_fir_taps(
        path.weights_,
        path.loadings_,
        path.filters(grid),
        size=size,
        in_channels=zv.shape[1],
        out_channels=channels,
        x_mean=x_mean,
        x_std=x_std,
        y_scale=y_scale,
        y_offset=y_offset,
    )
    kw = dict(size=size, channels=channels, x_mean=x_mean, x_std=x_std, y_scale=y_scale)

    def edges(part):
        return merged_from_signal(path, part, grid, length=part.shape[-1], y_offset=y_offset, **kw)

    return ada_path_fir(zv, taps, const, level, edges=edges)


def merged_from_windows(path, xv, grid, *, size, **kw):
    """The window-matrix route: scores X_val @ weights_, then the low-rank ADA."""
    scores = (path.weights_.mT @ xv.mT).mT
    return ada_path(scores, path.loadings_, path.filters(grid), WindowSpec(size), **kw)


def simulate(n: int, size: int, fs: float, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Drive u (1, 1, m) and responses z (1, 2, m) with m = n + size - 1 samples."""
    rng = np.random.default_rng(seed)
    m = n + size - 1
    b, a = scipy.signal.butter(4, 15.0, fs=fs)
    u = scipy.signal.lfilter(b, a, rng.standard_normal(m + 500))[500:]
    z = []
    for f0, zeta in [(1.5, 0.3), (10.0, 0.1)]:  # body and wheel-hop like resonances
        w0 = 2 * math.pi * f0
        num, den = scipy.signal.bilinear([w0**2], [1, 2 * zeta * w0, w0**2], fs=fs)
        zc = scipy.signal.lfilter(num, den, u)
        z.append(zc + 0.01 * zc.std() * rng.standard_normal(m))
    return torch.from_numpy(u[None, None].copy()), torch.from_numpy(np.stack(z)[None])


def windows(x: torch.Tensor, size: int) -> torch.Tensor:
    """(B, C, m) -> (B, n, C*size), channel-major, stride 1."""
    return tF.unfold(x[..., None], (size, 1)).transpose(1, 2)


def ada(y: torch.Tensor, size: int, length: int) -> torch.Tensor:
    def fold(t: torch.Tensor) -> torch.Tensor:
        return tF.fold(t.transpose(1, 2), (length, 1), (size, 1))[..., 0]

    return fold(y) / fold(torch.ones_like(y))


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def rel_diff(a: torch.Tensor, b: torch.Tensor) -> float:
    return max(float((ai - bi).abs().max() / bi.abs().max()) for ai, bi in zip(a, b))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", help="quick run at n=700, s=100")
    parser.add_argument(
        "--subset",
        type=int,
        default=None,
        help="time (a) on this many grid values and extrapolate (default: all for --small, "
        "8 otherwise)",
    )
    parser.add_argument("--numpy-svd", action="store_true", help="also time numpy's SVD")
    args = parser.parse_args()

    fs = 350.0
    n, size = (700, 100) if args.small else (7000, 1925)
    u, z = simulate(n, size, fs, seed=0)
    uv, zv = simulate(n, size, fs, seed=1)
    length = u.shape[-1]
    x, y = windows(z, size)[0], windows(u, size)[0]
    mx, sx, my, sy = x.mean(0), x.std(0), y.mean(0), y.std(0)
    x, y = (x - mx) / sx, (y - my) / sy
    xv = ((windows(zv, size) - mx) / sx).contiguous()
    zlong = simulate(5 * n, size, fs, seed=2)[1].contiguous()
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, float64")
    print(f"device: cpu ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)")
    print(f"X {tuple(x.shape)}, Y {tuple(y.shape)}, validation windows {tuple(xv.shape)}")

    # --- decomposition ---------------------------------------------------------------
    print("\n== decomposition of X ==")
    ridge, t_svd = timed(lambda: Ridge().path().fit(x, y))
    # PCR and Ridge share the SVD of X: the PCR path's buffers are V S^-1 and U'Y.
    pcr = PCR().path()
    pcr.load_state_dict(
        {
            "singular_values_": ridge.singular_values_,
            "weights_": ridge.weights_ / ridge.singular_values_,
            "loadings_": ridge.loadings_,
        }
    )
    paths = {"PCR": pcr, "Ridge": ridge}
    ss = paths["PCR"].singular_values_
    rank = ss.numel()
    print(f"torch SVD of X (RidgePath.fit, + U'Y):  {t_svd:8.2f} s   rank {rank}")
    if args.numpy_svd or args.small:
        _, t_np = timed(lambda: np.linalg.svd(x.numpy(), full_matrices=False))
        print(f"numpy SVD (thin):                       {t_np:8.2f} s")
    else:
        print("numpy SVD: skipped (about 4x torch's on 2 cores; pass --numpy-svd)")
    gram, t_gram = timed(lambda: x.mT @ x)
    _, t_eig = timed(functools.partial(torch.linalg.eigh, gram))
    del gram, _
    ridge_gram, t_gram_fit = timed(lambda: Ridge(decomposition="gram").path().fit(x, y))
    rank_gram = ridge_gram.max_components_
    print(
        f"Gram X'X + eigh:                        {t_gram + t_eig:8.2f} s   "
        f"({t_gram:.2f} + {t_eig:.2f}); ratio SVD / Gram {t_svd / (t_gram + t_eig):.1f}x"
    )
    print(
        f"RidgePath(decomposition='gram').fit:    {t_gram_fit:8.2f} s   (+ U = XV/s, U'Y); "
        f"ratio SVD / Gram {t_svd / t_gram_fit:.1f}x; retained rank {rank_gram} of {rank}"
    )
    s_gram = ridge_gram.singular_values_
    err = (s_gram - ss[:rank_gram]).abs() / ss[:rank_gram]
    print(
        f"  Gram singular values rel. error: top half {float(err[: rank_gram // 2].max()):.1e}, "
        f"at the smallest kept {float(err[-1]):.1e} (s_max/s_min = {float(ss[0] / ss[-1]):.1e}, "
        f"kept down to s_max/{float(ss[0] / s_gram[-1]):.1e})"
    )
    del ridge_gram

    scale, offset = sy, my
    kw = dict(size=size, channels=1, length=length, y_scale=scale, y_offset=offset)
    kw_signal = dict(kw, x_mean=mx, x_std=sx)
    zv = zv.contiguous()

    for name in ("PCR", "Ridge"):
        path = paths[name]
        grid = path.default_grid()
        print(f"\n== {name}: grid of {len(grid)} values ({grid[0]:.4g} .. {grid[-1]:.4g}) ==")
        merged, t_path = timed(
            lambda path=path, grid=grid: merged_from_signal(path, zv, grid, **kw_signal)
        )
        merged_x, t_path_x = timed(
            lambda path=path, grid=grid: merged_from_windows(path, xv, grid, **kw)
        )

        k = len(grid) if (args.small and args.subset is None) else (args.subset or 8)
        k = min(k, len(grid))
        pick = sorted({round(i * (len(grid) - 1) / max(1, k - 1)) for i in range(k)})
        # (a) reuses the path's SVD factors: V, s and U'Y (the decomposition is shared).
        vv = paths["Ridge"].weights_
        uty = paths["Ridge"].loadings_

        def loop(pick=pick, grid=grid, name=name, vv=vv, uty=uty):
            out = []
            for i in pick:
                g = grid[i]
                if name == "PCR":
                    beta = (vv[:, :g] / ss[:g]) @ uty[:g]  # eq. 3.19
                else:
                    beta = (vv * (ss / (ss**2 + g**2))) @ uty  # eqs. 3.22-3.23
                out.append(ada(xv @ beta * scale + offset, size, length))
            return torch.stack(out)

        ref, t_loop = timed(loop)
        # (b) again after (a): on a shared machine the load drifts, so (b) is the mean of
        # one run before and one after (a).
        _, t_path2 = timed(
            lambda path=path, grid=grid: merged_from_signal(path, zv, grid, **kw_signal)
        )
        t_path = 0.5 * (t_path + t_path2)
        t_loop_all = t_loop * len(grid) / len(pick)
        note = (
            ""
            if len(pick) == len(grid)
            else (
                f"  [timed on {len(pick)} of {len(grid)} values, "
                f"extrapolated x{len(grid) / len(pick):.1f}]"
            )
        )
        print(f"(a) refit per value, X@beta, fold:      {t_loop_all:8.2f} s{note}")
        print(
            f"(b) path from the signal, grid:         {t_path:8.2f} s  "
            f"[mean of runs before/after (a): {2 * t_path - t_path2:.2f}, {t_path2:.2f}]"
        )
        print(
            f"    (window-matrix scores + ADA:        {t_path_x:8.2f} s, "
            f"{t_loop_all / t_path_x:.1f}x; vs (b) {rel_diff(merged, merged_x):.1e})"
        )
        print(
            f"speed-up (a)/(b):                       {t_loop_all / t_path:8.1f}x   "
            f"(each plus one SVD: {(t_loop_all + t_svd) / (t_path + t_svd):.1f}x)"
        )
        print(
            f"largest relative difference:            {rel_diff(merged[pick], ref):8.1e}"
            f"   (over the {len(pick)} compared values)"
        )
        # (c) the FIR route, on the validation record and on one five times as long.
        for label, record in (("validation record", zv), ("5x longer record", zlong)):
            kw_rec = dict(kw_signal, length=record.shape[-1])
            low, t_low = timed(
                lambda path=path, grid=grid, r=record, k=kw_rec: merged_from_signal(
                    path, r, grid, **k
                )
            )
            fir, t_fir = timed(
                lambda path=path, grid=grid, r=record, k=kw_rec: merged_fir(path, r, grid, **k)
            )
            chosen = "FIR" if ada_path_fir_is_cheaper(record.shape[-1], size) else "low-rank"
            print(
                f"(c) FIR route, {label} (m={record.shape[-1]}): {t_fir:6.2f} s against "
                f"{t_low:.2f} s low-rank, {t_low / t_fir:.1f}x; difference "
                f"{rel_diff(fir, low):.1e}; ReconstructionPath picks {chosen}"
            )


if __name__ == "__main__":
    main()
