"""The integrated displacements' latent count: the isolating experiment of Table 5.18's
noise-free *Displacement: ADA* row in docs/results.md.

Twice-integrated accelerations decay steeply in frequency, so the singular values of a
displacement window matrix spread far, and the unsprung displacement needs the smallest.
The structured route's cutoff (``rtol = 1e-5``) keeps 592 of 824 components at 250 Hz and
1275 of 5754 at 1 kHz in the refit on training and validation, and the final models use
all of them. SBTR's map at ``L`` latent variables uses only the first ``L`` components of
X and of Y (eq. 3.35), so one fit that keeps more components gives the cutoff's cell and
every larger latent count: the cell is refit as the runner does
(``examples/road_band.py``) without the cutoff, and scored along ``L`` on all three
records.

Blocks: ``at_250hz`` (the 250 Hz side run's cell, 3.30 s: with the cutoff, by the
structured route without it, and by the SVD of the window matrix, which resolves every
component), ``at_1khz`` (the 1 kHz side run's cell, 5.75 s: by the structured route
without the cutoff, which keeps down to its resolution ``sqrt(min(n, p) eps)`` of about
``1.6e-6 s_max``; the SVD of this window matrix does not fit the machine's memory) and
``at_1khz_exact`` (the same cell with every component the SVD of X resolves, ``rtol = 0``:
the structured route's fallback, the SVD of the window matrix's triangular factor streamed
from the signals, which fits in memory where the SVD of the window matrix does not) and
``dissertation_cell`` (Table 5.19's cell at 1 kHz, 0.10 s, by the SVD).

Run: ``python examples/integration_cutoff.py`` (about an hour on 2 cores and 12 GB, most of
it the 1 kHz cell's predictions along L), or name a block.
"""

from __future__ import annotations

import resource
import sys
import time

from _blocks import percents, run_blocks
from road_band import Cell, fit_cell

from torchrr.functional import mffe
from torchrr.nn import SBTR

CONFIG = "configs/integration.yaml"
CASE = "Displacement: ADA"
SETS = ("train", "val", "test")
CUTOFF = SBTR(decomposition="structured", rtol=1e-5)
UNCUT = SBTR(decomposition="structured")
EXACT = SBTR(decomposition="structured", rtol=0.0)
# The cells the side runs chose with the cutoff (docs/results.md, integration): window
# samples and the latent count validation chose (606 of 606, 1314 of 1314), which the refit
# clamps to its own L_max under the cutoff (592 and 1275).
CELL_250HZ = Cell(CONFIG, CASE, 250.0, 6.0, 824, CUTOFF, 592)
CELL_1KHZ = Cell(CONFIG, CASE, 1000.0, 6.0, 5754, UNCUT, 1275)
# Table 5.19's cell: T_w = 0.10 s, L = 85 of 85.
DISSERTATION_CELL = Cell(CONFIG, CASE, 1000.0, 6.0, 100, SBTR(), 85)


def latent_scores(cell: Cell, label: str, fractions: tuple[float, ...]) -> dict[tuple, list]:
    """Output MFFE [%] of ``cell``'s fit along the latent count: ``cell.value`` (unless
    above the fit's ``L_max``) and ``fractions`` of ``L_max``.

    Returns:
        ``{(latent variables, set): [per output]}``.
    """
    fitted = fit_cell(cell)
    top = fitted.path.max_components
    values = {max(1, round(f * top)) for f in fractions} | {min(int(cell.value), top)}
    out = {}
    for value in sorted(values):
        model = fitted.path.reconstructor(value)
        for name in SETS:
            data = fitted.sets[name]
            z_hat = fitted.systems.lab(model(data["z"]))
            out[value, name] = mffe(data["z"], z_hat, mask=data["mask"])[0].tolist()
        text = " | ".join(f"{name} {percents(out[value, name])}" for name in SETS)
        print(f"{fitted.name}, {label}, L = {value} of {top}: {text}", flush=True)
    return out


def at_250hz() -> dict[str, dict]:
    """:data:`CELL_250HZ` with the cutoff (the side run's final model), by the structured
    route without it, and by the SVD."""
    along = (0.85, 0.9, 0.95, 1.0)
    return {
        "cutoff": latent_scores(CELL_250HZ, "rtol 1e-5", (1.0,)),
        "structured, no cutoff": latent_scores(
            CELL_250HZ._replace(regressor=UNCUT), "structured, no cutoff", along
        ),
        "SVD": latent_scores(CELL_250HZ._replace(regressor=SBTR()), "SVD", along),
    }


def at_1khz() -> dict[tuple, list]:
    """:data:`CELL_1KHZ` by the structured route without the cutoff (about 28 minutes and
    12 GB)."""
    fractions = (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    return latent_scores(CELL_1KHZ, "structured, no cutoff", fractions)


def at_1khz_exact() -> dict[tuple, list]:
    """:data:`CELL_1KHZ` with every component the SVD of X resolves (``rtol = 0``): the
    structured route falls back to the SVD of the window matrix's triangular factor, streamed
    from the signals (``torchrr.functional.window_triangular_factor``), which fits in memory
    where the SVD of the window matrix itself does not."""
    t0 = time.perf_counter()
    out = latent_scores(CELL_1KHZ._replace(regressor=EXACT), "streamed QR, rtol 0", (0.5, 1.0))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux
    print(f"at_1khz_exact: {time.perf_counter() - t0:.0f} s, peak resident memory {peak:.1f} GiB")
    return out


def dissertation_cell() -> dict[tuple, list]:
    """:data:`DISSERTATION_CELL` at 1 kHz by the SVD, at its L and with every component."""
    return latent_scores(DISSERTATION_CELL, "SVD, Table 5.19's cell", (1.0,))


BLOCKS = {
    "at_250hz": at_250hz,
    "at_1khz": at_1khz,
    "at_1khz_exact": at_1khz_exact,
    "dissertation_cell": dissertation_cell,
}


def main(names: list[str]) -> None:
    run_blocks(BLOCKS, names)


if __name__ == "__main__":
    main(sys.argv[1:])
