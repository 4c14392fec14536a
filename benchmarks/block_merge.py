"""Block merges along a regularisation path: whole windows against the kept columns.

A block merge (first, middle, last, average, sigmoid; eqs. 5.6-5.13) keeps ``stride``
samples of each window and, for average and sigmoid, blends them with the next window's:
it reads at most ``2 * stride`` of a window's ``s`` columns
(``torchrr.functional.block_columns``). Both routes below share one fitted SBTR path:

(a) the window-matrix route: ``X_val = zscore(unfold(z_val))``, every grid value's whole
    predicted windows ``(X_val W) diag(f) L``, unscaled, then ``merge`` (eight grid values at
    a time, as ``ReconstructionPath`` evaluated block merges before);
(b) ``ReconstructionPath.reconstruct_path``: only the kept columns, their maps
    ``W diag(f) L[:, kept]`` applied to the raw signal as filters
    (``torchrr.functional.window_scores``), merged by ``merge_block_columns``.

Sizes follow the nonlinear case at 350 Hz (section 7.1): two response channels, one drive,
windows of s = 1925 samples (5.5 s), 7000 training windows; the validation record is 26.3 s
(9205 samples). The largest tensor each route forms is printed beside its time. Accuracy is
the largest, over the grid, of ``max|a - b| / max|b|``.

Then a search of Table 5.11's kind, the five block merges and ADA with SBTR on the linear
quarter car at 250 Hz (26.3 s of training APRBS, windows of 2, 4 and 6 s, stride 1, the
structured route): one ``grid_search`` over all six merges, which decomposes each window once
and gives that fit to every merge (``ReconstructionPath.fit_like``), against six searches of
one merge each, which decompose each window six times. Their tables must agree exactly.

Usage: ``python benchmarks/block_merge.py [--small]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import scipy.signal
import torch

from torchrr import ReconstructionPath
from torchrr.functional import merge, unfold
from torchrr.nn import SBTR
from torchrr.rig import QuarterCar, QuarterCarParams
from torchrr.selection import grid_search
from torchrr.signals import aprbs, pad


def smooth_drive(b: int, m: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    white = torch.randn(b, 1, m, generator=g, dtype=torch.float64).numpy()
    sos = scipy.signal.butter(4, 0.2, output="sos")
    return torch.from_numpy(scipy.signal.sosfilt(sos, white, axis=-1).copy())


def responses(u: torch.Tensor, seed: int) -> torch.Tensor:
    """Two resonant filters of the drive plus 1 % sensor noise."""
    out = []
    for f0 in (0.02, 0.1):
        b, a = scipy.signal.iirpeak(f0, 5.0)
        out.append(torch.from_numpy(scipy.signal.lfilter(b, a, u.numpy(), axis=-1)))
    z = torch.cat(out, 1)
    g = torch.Generator().manual_seed(seed)
    return z + 0.01 * z.std() * torch.randn(z.shape, generator=g, dtype=z.dtype)


def whole_windows(path: ReconstructionPath, z: torch.Tensor, grid: list) -> torch.Tensor:
    """(a): whole predicted windows, eight grid values at a time, then merge."""
    X = path.x_scaler(unfold(z, path.spec.size, path.spec.stride))
    out = []
    for start in range(0, len(grid), 8):
        Y = path.y_scaler.inverse(path.path.predict(X, grid[start : start + 8]))
        G, B, n, r = Y.shape
        merged = merge(Y.reshape(G * B, n, r), path.spec, channels=1, length=z.shape[-1])
        out.append(merged.reshape(G, B, 1, -1))
    return torch.cat(out, 0)


def timed(fn, repeats: int) -> tuple[float, torch.Tensor]:
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", help="s = 400, for a quick look")
    args = parser.parse_args()
    size, n_train, m_val = (400, 2000, 2400) if args.small else (1925, 7000, 9205)
    torch.manual_seed(0)
    u = smooth_drive(1, n_train + size - 1, 0)
    z = responses(u, 1)
    z_val = responses(smooth_drive(1, m_val, 2), 3)
    print(f"torch {torch.__version__}, {platform.machine()}, threads {torch.get_num_threads()}")
    print(f"device: cpu ({os.cpu_count()} cores); s = {size}, {n_train} training windows")
    header = "merge, stride | grid | whole windows [s] (largest) | kept columns [s] (largest)"
    print(header + " | ratio | accuracy")
    for merge_name, stride in (("middle", 1), ("average", 1), ("sigmoid", 40), ("first", 200)):
        path = ReconstructionPath(size, SBTR(), stride=stride, merge=merge_name).fit(u, z)
        grid = path.default_grid()
        n_val = (m_val - size) // stride + 1
        big_a = 8 * n_val * size  # eight grid values of whole windows
        big_b = max(path.path.loadings_.shape[0], len(grid)) * n_val  # scores or filters
        ta, a = timed(lambda p=path, g=grid: whole_windows(p, z_val, g), 1)
        tb, b = timed(lambda p=path, g=grid: p.reconstruct_path(z_val, g), 2)
        err = max(float((bi - ai).abs().max() / ai.abs().max()) for ai, bi in zip(a, b))
        print(
            f"{merge_name}, {stride} | {len(grid)} | {ta:.2f} ({8 * big_a / 2**20:.0f} MiB) | "
            f"{tb:.2f} ({8 * big_b / 2**20:.0f} MiB) | {ta / tb:.1f}x | {err:.1e}",
            flush=True,
        )
    merge_search(args.small)


def merge_search(small: bool) -> None:
    """One search over six merges (one SBTR decomposition per window) against six searches."""
    fs = 50.0 if small else 250.0
    rig = QuarterCar(QuarterCarParams().linear(), sensors=("sprung_acc", "spring_defl"), fs=fs)
    u_train = aprbs(26.3, fs, seed=0, antialias=True)
    u_val, mask = pad(aprbs(15.9, fs, seed=1, antialias=True), 6.0, fs)
    kw = dict(
        train=(u_train, rig(u_train)),
        val=(u_val, rig(u_val)),
        val_mask=mask,
        window_sizes=[round(t * fs) for t in (2.0, 4.0, 6.0)],
        regressors=(SBTR(decomposition="structured", rtol=1e-5),),
        refit=False,
        verbose=False,
    )
    merges = ("first", "middle", "last", "average", "sigmoid", "ada")
    t0 = time.perf_counter()
    shared = grid_search(rig, merges=merges, **kw)
    t_shared = time.perf_counter() - t0
    t0 = time.perf_counter()
    alone = [grid_search(rig, merges=(m,), **kw) for m in merges]
    t_alone = time.perf_counter() - t0
    cost = {(r["window_size"], r["merge"], r["value"]): r["cost"] for r in shared.table}
    same = all(
        cost[(r["window_size"], r["merge"], r["value"])] == r["cost"]
        for a in alone
        for r in a.table
    )
    print(
        f"search over {len(merges)} merges, SBTR at {fs:g} Hz, windows {kw['window_sizes']}: "
        f"one search {t_shared:.1f} s, one search per merge {t_alone:.1f} s, "
        f"{t_alone / t_shared:.1f}x; tables identical: {same}",
        flush=True,
    )


if __name__ == "__main__":
    main()
