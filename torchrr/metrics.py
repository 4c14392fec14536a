"""One call for the durability comparison of achieved responses with their targets.

:func:`compare` computes, per channel, the measures of
:mod:`torchrr.functional.durability` beside the output MFFE (eq. 4.2) and returns a
:class:`Comparison`: rows for tables, Markdown, and a figure of target against achieved
(time histories, PSDs, pseudo-damage ratios).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

import torchrr._checks as _checks
import torchrr.functional.durability as D
from torchrr.functional import mffe

__all__ = ["Comparison", "compare", "DEFAULT_EXPONENTS"]

#: Basquin slopes of the default pseudo-damage ratios.
DEFAULT_EXPONENTS: tuple[float, ...] = (3.0, 5.0, 8.0)


@dataclass
class Comparison:
    """Per-channel durability measures of achieved responses against their targets.

    Attributes:
        rows: one mapping per channel: ``channel``, ``mffe`` [%], ``rms_error`` [%],
            ``rms_ratio``, ``peak_ratio``, ``range_ratio``, ``psd_error_db``, ``trac`` and
            ``damage_b<b>`` for each exponent; means over the recordings.
        z_target, z_hat: the compared signals ``(B, o, m)``.
        fs: sampling rate in Hz.
        mask: the compared samples, or ``None``.
        exponents: the Basquin slopes.
        band: the PSD band in Hz, or ``None``.
    """

    rows: list[dict[str, Any]]
    z_target: Tensor
    z_hat: Tensor
    fs: float
    mask: Tensor | None
    exponents: tuple[float, ...]
    band: tuple[float, float] | None

    def column(self, name: str) -> dict[str, float]:
        """One measure for every channel, e.g. ``column("damage_b5")``."""
        return {r["channel"]: r[name] for r in self.rows}

    def to_markdown(self, digits: int = 4) -> str:
        """The rows as a Markdown table."""
        keys = [k for k in self.rows[0] if k != "channel"]
        head = "| channel | " + " | ".join(keys) + " |"
        rule = "|---|" + "---:|" * len(keys)
        body = [
            f"| {r['channel']} | " + " | ".join(f"{r[k]:.{digits}g}" for k in keys) + " |"
            for r in self.rows
        ]
        return "\n".join([head, rule, *body])

    def plot(self, path: str | Path, *, recording: int = 0, title: str | None = None) -> Path:
        """Save a figure: time histories, PSDs and pseudo-damage ratios per channel.

        Needs matplotlib (``pip install torchrr[plot]``); the file is written atomically.
        """
        return plot_comparison(self, Path(path), recording=recording, title=title)


def compare(
    z_target: Tensor,
    z_hat: Tensor,
    fs: float,
    *,
    mask: Tensor | None = None,
    sensors: Sequence[str] | None = None,
    band: tuple[float, float] | None = None,
    exponents: Sequence[float] = DEFAULT_EXPONENTS,
    nperseg: int | None = None,
) -> Comparison:
    """Compare achieved responses with their targets by durability measures.

    Args:
        z_target: target responses.
        z_hat: achieved responses (the rig's response to the drive).
        fs: sampling rate in Hz.
        mask: bool ``(m,)``, the compared (contiguous) samples, e.g. without dead time.
        sensors: channel names; default ``z0, z1, ...``.
        band: PSD band ``(low, high)`` in Hz; default every frequency above 0 Hz.
        exponents: Basquin slopes ``b`` of the pseudo-damage ratios.
        nperseg: Welch segment length; default ``min(256, m)``.

    Returns:
        A :class:`Comparison`.

    Shape:
        - z_target, z_hat: ``(B, o, m)``; mask: ``(m,)``.

    Example:
        >>> z = torch.sin(torch.linspace(0, 60, 1000, dtype=torch.float64)).expand(1, 2, -1)
        >>> table = compare(z, 1.01 * z, fs=100.0, sensors=("a", "b"))
        >>> round(table.rows[0]["damage_b3"], 4)
        1.0303
    """
    fs = _checks.check_fs(fs)
    o = z_target.shape[1] if isinstance(z_target, Tensor) and z_target.ndim == 3 else None
    names = [f"z{i}" for i in range(o or 0)] if sensors is None else list(sensors)
    if o is not None and len(names) != o:
        raise ValueError(f"got {len(names)} sensor names for {o} response channel(s).")
    exponents = tuple(_checks.check_positive(b, "exponent") for b in exponents)
    measures = {
        "mffe": mffe(z_target, z_hat, mask),
        "rms_error": D.rms_error(z_target, z_hat, mask),
        "rms_ratio": D.rms_ratio(z_target, z_hat, mask),
        "peak_ratio": D.peak_ratio(z_target, z_hat, mask),
        "range_ratio": D.range_ratio(z_target, z_hat, mask),
        "psd_error_db": D.psd_error_db(z_target, z_hat, fs, band=band, mask=mask, nperseg=nperseg),
        "trac": D.trac(z_target, z_hat, mask),
    }
    for b in exponents:
        measures[f"damage_b{b:g}"] = D.damage_ratio(z_target, z_hat, b, mask)
    rows = [
        {"channel": name, **{k: float(v[:, c].mean()) for k, v in measures.items()}}
        for c, name in enumerate(names)
    ]
    return Comparison(rows, z_target, z_hat, fs, mask, exponents, band)


def plot_comparison(
    comparison: Comparison, path: Path, *, recording: int = 0, title: str | None = None
) -> Path:
    """The figure of :meth:`Comparison.plot`: one row per channel, three panels each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from torchrr._files import atomic_write

    c = comparison
    z, z_hat = c.z_target[recording], c.z_hat[recording]
    t = torch.arange(z.shape[-1], dtype=torch.float64) / c.fs
    f, p = D.psd(z[None], c.fs)
    _, p_hat = D.psd(z_hat[None], c.fs)
    n = len(c.rows)
    fig, axes = plt.subplots(n, 3, figsize=(13, 2.8 * n), squeeze=False)
    for i, row in enumerate(c.rows):
        ax_t, ax_f, ax_d = axes[i]
        ax_t.plot(t, z[i], "k", lw=1.0, label="target")
        ax_t.plot(t, z_hat[i], lw=0.8, label="achieved")
        ax_t.set_ylabel(row["channel"])
        ax_f.semilogy(f[1:], p[0, i, 1:], "k", lw=1.0)
        ax_f.semilogy(f[1:], p_hat[0, i, 1:], lw=0.8)
        if c.band is not None:
            ax_f.axvspan(*c.band, color="0.92")
        ratios = [row[f"damage_b{b:g}"] for b in c.exponents]
        ax_d.bar([f"b={b:g}" for b in c.exponents], ratios, color="C1")
        ax_d.axhline(1.0, color="k", lw=0.8)
        ax_d.set_ylim(0, max(1.2, 1.1 * max(ratios)))
        ax_d.set_title(f"MFFE {row['mffe']:.2f} %, TRAC {row['trac']:.4f}", fontsize=9)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("frequency [Hz]")
    axes[-1, 2].set_xlabel("pseudo-damage ratio (achieved / target)")
    fig.suptitle(title or "Target against achieved response")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    plt.close(fig)
    return path
