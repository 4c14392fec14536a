"""Benchmark: ridge-path fits at the dissertation's scale, by route, side by side in one run.

Data: the nonlinear quarter car (Table 2.1 defaults, sensors of eq. 2.6: two response
channels, one drive) at 1 kHz, driven by a 26.3 s APRBS (Table 5.1) for training and a
10 s APRBS for validation. For each window length s (500 and 2000 samples, 4000 with
``--large``; p = 2 s columns, n = m - s + 1 windows, stride 1) it fits a ridge path
(``ReconstructionPath(s, Ridge(decomposition=...)).fit``: windows, z-scores and the one
decomposition) by:

- ``svd``: the library's default, LAPACK SVD of the window matrix X;
- ``gram``: eigh of X'X, with X formed;
- ``structured``: X'X and X'Y from FFT correlations of the signals, then the pivoted Cholesky
  factor of X'X and eigh of its ``r x r`` Gram where that is as accurate as eigh of X'X
  (``torchrr.functional.gram_eigh``), else eigh (``torchrr.functional.window_moments``);
  X is never formed;
- ``exact``: the structured route asked for every component the SVD of X resolves
  (``rtol=0``): where the Gram cannot see them (noise-free responses) it falls back to the
  SVD of the triangular factor R of X = QR, streamed a block of windows at a time
  (``torchrr.functional.window_triangular_factor``), so X is never formed either;
- ``numpy``: the library's windows and z-scores, then ``numpy.linalg.svd`` of X and U'Y;
- sklearn ``RidgeCV`` is left out when scikit-learn is not installed (it is not a
  dependency).

Every fit runs in its own subprocess with one thread (``torch.set_num_threads(1)`` and the
BLAS thread variables set to 1), so that its peak resident memory (``ru_maxrss``) is its own;
the increase over the resident memory before the fit is printed as well. Accuracy: the
30-value ridge path of the svd route (section 7.1 grid) is reconstructed on the validation
record by every route, and ``max|u - u_svd| / max|u_svd|`` is reported at the largest
difference over the constants ``alpha >= 1e-6 s_max`` and at the smallest constant.

Run: ``python benchmarks/scale.py [--large] [--sizes 500 2000] [--noise 0.01] [--routes ...]``;
without the svd route (e.g. ``--large --sizes 4000 --routes structured`` for the peak memory
at p = 8000) there is no reference, and accuracy is not printed.

``--study [CONFIG] [--workers 2] [--reference-workers N]`` times a whole study instead
(default ``configs/max_overlap_nonlinear.yaml``: the chapter-5 nonlinear max-overlap study at
1 kHz, 25 window lengths in [0.1, 4] s, stride 1, ADA, the eq. 5.1 PCR path and the ridge
path), side by side in one run: ``torchrr.experiments.run_case`` with the structured route
(one decomposition per window length for PCR and Ridge, ``--workers`` processes of one
thread each), then the same case with every decomposition made by ``numpy.linalg.svd`` of the
z-scored window matrix (the numpy-SVD route, on ``--reference-workers`` processes, default
``--workers``; ``1`` runs it serially at one thread). It prints both wall times, their ratio,
both chosen cells, the largest difference of the validation cost over all cells and the test
MFFE of both. ``--quick`` runs the config's quick version (a smoke run). The numpy route is
the long part: about 30 minutes at two workers on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch

ROUTES = ("svd", "gram", "structured", "exact", "numpy")


def make_data(path: Path, noise: float) -> None:
    from torchrr.rig import QuarterCar
    from torchrr.signals import aprbs

    rig = QuarterCar(fs=1000.0)
    g = torch.Generator().manual_seed(2)
    out = {}
    for key, duration, seed in (("", 26.3, 0), ("v", 10.0, 1)):
        u = aprbs(duration, 1000.0, seed=seed)
        z = rig(u)
        z = z + noise * z.std(-1, keepdim=True) * torch.randn(z.shape, generator=g, dtype=z.dtype)
        out["u" + key], out["z" + key] = u, z
    torch.save(out, path)


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def fit_route(route: str, size: int, data: dict, grid: list[float] | None):
    """One fit, timed; returns the fitted path and a dict of measurements."""
    from torchrr import ReconstructionPath
    from torchrr.nn.regressors import Ridge

    u, z = data["u"], data["z"]
    info: dict = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        if route == "numpy":
            path = ReconstructionPath(size, Ridge())
            Xs, Ys = path._scaled_training_windows(u, z)
            uu, s, vh = np.linalg.svd(Xs.numpy(), full_matrices=False)
            rank = int((s > s[0] * max(Xs.shape) * np.finfo(s.dtype).eps).sum())
            loadings = uu[:, :rank].T @ Ys.numpy()
            path.path.load_state_dict(
                {
                    "singular_values_": torch.from_numpy(s[:rank].copy()),
                    "weights_": torch.from_numpy(vh[:rank].T.copy()),
                    "loadings_": torch.from_numpy(loadings),
                }
            )
        elif route == "exact":
            ridge = Ridge(decomposition="structured", rtol=0.0)
            path = ReconstructionPath(size, ridge).fit(u, z)
        else:
            path = ReconstructionPath(size, Ridge(decomposition=route)).fit(u, z)
        info["fit_s"] = time.perf_counter() - t0
    info["warnings"] = [str(w.message)[:120] for w in caught]
    info["rank"] = int(path.path.singular_values_.numel())
    return path, info


def structured_breakdown(size: int, data: dict) -> dict:
    """Time of the window moments alone, of eigh on their Gram, and of the decomposition the
    structured route takes (``gram_eigh``: the pivoted Cholesky factor where it is accurate)."""
    from torchrr.functional import gram_eigh, window_moments

    t0 = time.perf_counter()
    mom = window_moments(list(data["z"]), list(data["u"]), size)
    t1 = time.perf_counter()
    torch.linalg.eigh(mom.gram)
    t2 = time.perf_counter()
    floor = min(mom.gram.shape[0], mom.n) * torch.finfo(mom.gram.dtype).eps
    evals, _ = gram_eigh(mom.gram, floor, floor)
    return {
        "moments_s": t1 - t0,
        "eigh_s": t2 - t1,
        "gram_eigh_s": time.perf_counter() - t2,
        "pivoted_rank": int(evals.numel()),
    }


def child(route: str, size: int, data_file: str, out_file: str, grid_file: str) -> None:
    torch.set_num_threads(1)
    data = torch.load(data_file, weights_only=True)
    before = _rss_mib()
    grid = json.loads(Path(grid_file).read_text()) if Path(grid_file).exists() else None
    path, info = fit_route(route, size, data, grid)
    info["peak_rss_mib"] = _rss_mib()
    info["rss_increase_mib"] = info["peak_rss_mib"] - before
    if grid is None:  # the svd route runs first and fixes the grid for all
        grid = path.default_grid()
        Path(grid_file).write_text(json.dumps(grid))
        info["s_max"] = float(path.path.singular_values_[0])
    if route == "structured":
        info.update(structured_breakdown(size, data))
    drives = path.reconstruct_path(data["zv"], grid)
    torch.save(drives, out_file)
    Path(out_file + ".json").write_text(json.dumps(info))


def run_child(route: str, size: int, tmp: Path) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    out = tmp / f"{route}_{size}.pt"
    cmd = [sys.executable, __file__, "--child", route, str(size), str(tmp / "data.pt"), str(out)]
    cmd.append(str(tmp / f"grid_{size}.json"))
    subprocess.run(cmd, check=True, env=env)
    info = json.loads(Path(str(out) + ".json").read_text())
    info["drives"] = torch.load(out, weights_only=True)
    return info


LEVELS = (1e-2, 1e-4, 1e-6)


def accuracy(drives: torch.Tensor, ref: torch.Tensor, grid: list[float], s_max: float):
    """Largest relative difference over the constants alpha >= level * s_max, per level, and
    at the smallest constant."""
    errs = [float((a - b).abs().max() / b.abs().max()) for a, b in zip(drives, ref)]
    worst = [max(e for e, a in zip(errs, grid) if a >= lv * s_max) for lv in LEVELS]
    return worst, errs[0]


def _numpy_svd_flipped(a: torch.Tensor):
    """``svd_flipped`` by ``numpy.linalg.svd``: the same signs and rank rule."""
    from torchrr.nn.regressors import base

    u, s, vh = (torch.from_numpy(x) for x in np.linalg.svd(a.numpy(), full_matrices=False))
    signs = base._flip_signs(u)
    u, vh = u * signs, vh * signs[:, None]
    rank = int((s > base.matrix_rank_tol(s, tuple(a.shape))).sum())
    return u[:, :rank], s[:rank], vh[:rank].mT, rank


def _run_route(run: dict, decomposition: str, workers: int) -> tuple[dict, float]:
    from concurrent.futures import ProcessPoolExecutor

    from torchrr.experiments import run_case
    from torchrr.nn.regressors import base

    run = dict(run, grid=dict(run["grid"], decomposition=decomposition))
    real = base.svd_flipped
    if decomposition == "svd":  # patched before the pool forks: the workers inherit it
        base.svd_flipped = _numpy_svd_flipped
    try:
        t0 = time.perf_counter()
        if workers == 1:
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                res = run_case(run)
            finally:
                torch.set_num_threads(threads)
        else:
            with ProcessPoolExecutor(workers) as pool:
                res = run_case(run, executor=pool)
        return res, time.perf_counter() - t0
    finally:
        base.svd_flipped = real


def _cell(best: dict) -> str:
    return f"T_w {best['window_length_s']:.4g} s, {best['regressor']} {best['value']:.6g}"


def study(config: str, workers: int, reference_workers: int, quick: bool) -> None:
    """The whole study by the structured route and by the numpy-SVD route, side by side."""
    from torchrr.experiments import load_config

    cfg = load_config(config, quick=quick)
    (name, run), *more = cfg["runs"].items()
    if more:
        raise SystemExit(f"--study takes a one-case config; {config} has {len(more) + 1} cases.")
    print(f"torch {torch.__version__}, numpy {np.__version__}, float64")
    print(f"device: cpu ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)")
    print(f"study: {cfg['name']} / {name}{' (quick)' if quick else ''}, grid {run['grid']}")
    ours, t_ours = _run_route(run, "structured", workers)
    timings = ours["timings"]
    print(f"structured route, {workers} worker(s): {t_ours:.1f} s; timings {timings}", flush=True)
    ref, t_ref = _run_route(run, "svd", reference_workers)
    print(f"numpy-SVD route timings {ref['timings']}", flush=True)
    print(f"numpy-SVD route, {reference_workers} worker(s): {t_ref:.1f} s")
    print(f"ratio (numpy-SVD / structured): {t_ref / t_ours:.1f}x")
    print(f"chosen: structured {_cell(ours['best'])}; numpy-SVD {_cell(ref['best'])}")

    # The eq. 5.1 latent grid and the section 7.1 alpha grid follow each decomposition's
    # retained rank and singular values: without a shared ``rtol`` the routes' grids differ,
    # so compare cell by cell where they agree and the best cell per configuration always.
    def by_config(table):
        out = {}
        for r in table:
            out.setdefault((r["window_size"], r["stride"], r["merge"], r["regressor"]), []).append(
                r
            )
        return out

    mine, theirs = by_config(ours["table"]), by_config(ref["table"])
    best_diffs, cell_diffs, same_grid = [], [], 0
    for k, rows in mine.items():
        other = theirs.get(k, [])
        costs = [r["cost"] for r in rows if np.isfinite(r["cost"])]
        other_costs = [r["cost"] for r in other if np.isfinite(r["cost"])]
        if costs and other_costs:
            best_diffs.append(abs(min(costs) - min(other_costs)))
        values = [r["value"] for r in rows]
        if len(other) == len(rows) and np.allclose(values, [r["value"] for r in other], rtol=1e-6):
            same_grid += 1
            cell_diffs += [abs(a["cost"] - b["cost"]) for a, b in zip(rows, other, strict=True)]
    print(
        f"validation cost: chosen cell {ours['best']['cost']:.6f} vs {ref['best']['cost']:.6f} "
        f"%; best cell per configuration, largest difference over {len(best_diffs)} "
        f"configurations {max(best_diffs):.2e} points"
    )
    finite = [d for d in cell_diffs if np.isfinite(d)]
    print(
        f"grids equal in {same_grid} of {len(mine)} configurations; largest cost difference "
        f"over their {len(finite)} cells: {max(finite) if finite else float('nan'):.2e} points"
    )
    print(
        f"L_max at the chosen window: {ours['best']['max_components']} (structured) vs "
        f"{ref['best']['max_components']} (numpy-SVD)"
    )
    for label, res in (("structured", ours), ("numpy-SVD", ref)):
        for split in ("val", "test"):
            mffe = res["mffe"][split]
            print(
                f"{split} MFFE [%], {label}: " + ", ".join(f"{k} {v:.4f}" for k, v in mffe.items())
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--large", action="store_true", help="also s = 4000 (p = 8000)")
    parser.add_argument("--sizes", type=int, nargs="*", default=None)
    parser.add_argument(
        "--noise", type=float, default=0.0, help="sensor noise, relative to each channel's std"
    )
    parser.add_argument("--routes", nargs="*", choices=ROUTES, default=list(ROUTES))
    parser.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    parser.add_argument(
        "--study",
        nargs="?",
        const=str(Path(__file__).parents[1] / "configs" / "max_overlap_nonlinear.yaml"),
        default=None,
        help="time a whole one-case study by both routes (default: the 1 kHz max-overlap one)",
    )
    parser.add_argument("--workers", type=int, default=2, help="--study: worker processes")
    parser.add_argument("--reference-workers", type=int, default=None)
    parser.add_argument("--quick", action="store_true", help="--study: the quick version")
    args = parser.parse_args()
    if args.study:
        study(args.study, args.workers, args.reference_workers or args.workers, args.quick)
        return
    if args.child:
        route, size, data_file, out_file, grid_file = args.child
        child(route, int(size), data_file, out_file, grid_file)
        return
    sizes = args.sizes or ([500, 2000, 4000] if args.large else [500, 2000])
    try:
        import sklearn  # noqa: F401

        sk = "installed, not timed here"
    except ImportError:
        sk = "not installed: RidgeCV left out"
    print(f"torch {torch.__version__}, numpy {np.__version__}, one thread per fit, float64")
    print(f"device: cpu ({platform.processor() or platform.machine()}, {os.cpu_count()} cores)")
    print(f"scikit-learn: {sk}")
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        t0 = time.perf_counter()
        make_data(tmp / "data.pt", args.noise)
        data = torch.load(tmp / "data.pt", weights_only=True)
        m, mv = data["u"].shape[-1], data["uv"].shape[-1]
        print(
            f"data: nonlinear quarter car at 1 kHz, training {m} samples, validation {mv}, "
            f"sensor noise {args.noise:g} ({time.perf_counter() - t0:.1f} s to simulate)"
        )
        print(
            "err: max|u - u_svd| / max|u_svd| over the 30-value ridge path, worst over "
            "alpha >= 1e-2, 1e-4, 1e-6 s_max, and at the smallest alpha\n"
        )
        head = f"{'s':>5} {'p':>5} {'n':>6} {'route':>10} {'fit [s]':>8} {'x svd':>6} "
        head += f"{'rank':>5} {'peak RSS':>9} {'+RSS':>7} {'err 1e-2':>8} {'1e-4':>7} "
        head += f"{'1e-6':>7} {'a_min':>7}"
        print(head)
        for size in sizes:
            routes = [r for r in ROUTES if r in args.routes]  # svd first: it fixes the grid
            res = {r: run_child(r, size, tmp) for r in routes}
            ref = res.get("svd", res[routes[0]])
            grid = json.loads((tmp / f"grid_{size}.json").read_text())
            for r in routes:
                info = res[r]
                worst, low = [float("nan")] * 3, float("nan")
                if "svd" in res:
                    worst, low = accuracy(info["drives"], ref["drives"], grid, ref["s_max"])
                print(
                    f"{size:>5} {2 * size:>5} {m - size + 1:>6} {r:>10} {info['fit_s']:>8.2f} "
                    f"{ref['fit_s'] / info['fit_s']:>6.1f} {info['rank']:>5} "
                    f"{info['peak_rss_mib']:>7.0f}Mi {info['rss_increase_mib']:>5.0f}Mi "
                    f"{worst[0]:>8.1e} {worst[1]:>7.1e} {worst[2]:>7.1e} {low:>7.1e}"
                )
                for w in info["warnings"]:
                    print(f"{'':>12} warning: {w}")
            if "structured" in res:
                st = res["structured"]
                print(
                    f"{'':>12} structured: window moments {st['moments_s']:.2f} s, eigh "
                    f"{st['eigh_s']:.2f} s, gram_eigh {st['gram_eigh_s']:.2f} s (rank "
                    f"{st['pivoted_rank']} of {2 * size}; "
                    f"{st['eigh_s'] / st['gram_eigh_s']:.1f}x; timed again, apart)\n"
                )


if __name__ == "__main__":
    main()
