"""Helpers shared by the signal generators: random state, time grids and output dtype."""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from torchrr._checks import check_dtype as check_supported_dtype
from torchrr._checks import check_int


def make_generator(generator: torch.Generator | None, seed: int | None) -> torch.Generator:
    """Resolve the ``generator`` / ``seed`` pair into one ``torch.Generator``.

    Precedence: an explicit ``generator`` is used (and advanced) as given; otherwise a
    fresh generator seeded with ``seed``; with neither, torch's global default generator,
    so ``torch.manual_seed`` makes the call reproducible. Giving both is ambiguous and
    raises ``ValueError``.
    """
    if generator is not None and seed is not None:
        raise ValueError("Pass either generator or seed, not both; got a generator and a seed.")
    if generator is not None:
        if not isinstance(generator, torch.Generator):
            raise TypeError(f"generator must be a torch.Generator, got {type(generator).__name__}.")
        return generator
    if seed is not None:
        seed = check_int(seed, "seed", minimum=0)
        return torch.Generator().manual_seed(seed)
    return torch.default_generator


def numpy_rng(generator: torch.Generator) -> np.random.Generator:
    """A numpy generator seeded from ``generator``, for the scipy routines that need one."""
    draw = torch.randint(0, 2**62, (1,), generator=generator, device=generator.device)
    return np.random.default_rng(int(draw.item()))


def check_dtype(dtype: torch.dtype) -> torch.dtype:
    """Generators produce float32 or float64 signals only (what the pipeline accepts)."""
    return check_supported_dtype(dtype, "dtype")


def time_grid(m: int, fs: float) -> Tensor:
    """Sample instants ``t_k = k / fs`` for ``k = 0 .. m-1``, float64."""
    return torch.arange(m, dtype=torch.float64) / fs


def finish(u: Tensor | np.ndarray, dtype: torch.dtype, device: torch.device | str | None) -> Tensor:
    """Cast a float64 ``(B, m)`` result to ``(B, 1, m)`` in the requested dtype and device.

    Signals are built in float64 and cast once at the end, so a float32 signal is the
    float64 one rounded, not a different draw.
    """
    if isinstance(u, np.ndarray):
        u = torch.from_numpy(np.ascontiguousarray(u))
    return u.to(dtype=dtype, device=device).unsqueeze(1).contiguous()
