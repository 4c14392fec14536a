"""Input validation shared by every layer.

User input is never checked with ``assert``: each helper raises ``ValueError`` or
``TypeError`` with what was expected, what was got, and how to fix it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import torch
from torch import Tensor


def skip_value_checks() -> bool:
    """True while tracing or compiling: a NaN check there is data-dependent control flow.

    Shape and dtype checks stay (they are static under compilation); only checks of the
    values are skipped, and they have run in eager mode on the same code path.
    """
    if torch.jit.is_tracing():
        return True
    return bool(torch.compiler.is_compiling())


#: The dtypes that signals, windows and fitted tensors may have. Half precision (float16,
#: bfloat16) lacks the SVD, solves and FFTs the pipeline needs (or, where kernels exist, its
#: ~3 significant digits are below the tolerance of the closed-form algebra), and complex
#: tensors are not signals of a rig; both would fail deep inside a kernel or return wrong
#: numbers, so they are refused where data enter.
SUPPORTED_DTYPES: tuple[torch.dtype, ...] = (torch.float32, torch.float64)


def check_dtype(dtype: Any, name: str) -> torch.dtype:
    """Check that ``dtype`` is float32 or float64 (see :data:`SUPPORTED_DTYPES`)."""
    if dtype not in SUPPORTED_DTYPES:
        raise TypeError(
            f"{name} must be floating point, float32 or float64, got {dtype}. Half precision "
            "(float16, bfloat16) and complex tensors are not supported: convert with .double() or "
            ".float() (for complex data, pass the real part or real and imaginary parts as "
            "separate channels)."
        )
    return dtype


def check_tensor(x: Any, name: str, *, ndim: int | None = None, finite: bool = True) -> Tensor:
    """Check that ``x`` is a float32/float64 tensor of ``ndim`` dimensions with finite values.

    Returns ``x`` unchanged so that calls can be chained.

    Raises:
        TypeError: for a non-tensor, or a dtype other than float32 and float64 (half
            precision, complex and integer tensors, see :data:`SUPPORTED_DTYPES`).
        ValueError: for a wrong number of dimensions, or NaN/Inf when ``finite``.
    """
    if not isinstance(x, Tensor):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(x).__name__}.")
    if ndim is not None and x.ndim != ndim:
        raise ValueError(
            f"{name} must be {ndim}-D, got shape {tuple(x.shape)} ({x.ndim}-D)."
            + (
                " Signals are batch-first (B, C, m): use x[None] to add a batch."
                if ndim == 3
                else ""
            )
        )
    check_dtype(x.dtype, name)
    if finite and not skip_value_checks() and not bool(torch.isfinite(x).all()):
        raise ValueError(f"{name} contains NaN or Inf; clean or mask the signal first.")
    return x


def check_signal(x: Any, name: str, *, channels: int | None = None) -> Tensor:
    """Check a batch-first signal ``(B, C, m)``, optionally with ``channels`` channels."""
    check_tensor(x, name, ndim=3)
    if channels is not None and x.shape[1] != channels:
        raise ValueError(
            f"{name} must have {channels} channel(s) in dim 1, got shape {tuple(x.shape)}."
        )
    return x


def check_batch(x: Tensor, name: str) -> Tensor:
    """Check that a batch-first signal ``(B, C, m)`` holds at least one recording."""
    if x.shape[0] == 0:
        raise ValueError(
            f"{name} has no recordings (shape {tuple(x.shape)}, B = 0); give at least one "
            "recording in dim 0."
        )
    return x


def check_signal_pair(z: Any, z_hat: Any, names: tuple[str, str] = ("z", "z_hat")) -> None:
    """Check two signals ``(B, C, m)`` of the same shape, dtype and device (a target and
    what was achieved)."""
    check_signal(z, names[0])
    check_signal(z_hat, names[1])
    if z.shape != z_hat.shape:
        raise ValueError(
            f"{names[0]} and {names[1]} must have the same shape (B, C, m), got "
            f"{tuple(z.shape)} and {tuple(z_hat.shape)}."
        )
    check_same_dtype_device((names[0], z), (names[1], z_hat))


def check_same_dtype_device(*named: tuple[str, Tensor]) -> None:
    """Fail clearly instead of silently mixing dtypes or devices."""
    first_name, first = named[0]
    for name, t in named[1:]:
        if t.dtype != first.dtype:
            raise TypeError(
                f"{name} has dtype {t.dtype} but {first_name} has {first.dtype}; convert one."
            )
        if t.device != first.device:
            raise ValueError(
                f"{name} is on {t.device} but {first_name} is on {first.device}; move one."
            )


def check_positive(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """Check a real number ``> 0`` (or ``>= 0``) and return it as ``float``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}.")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}.")
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {value}.")
    return value


def check_int(
    value: Any, name: str, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """Check an integer within ``[minimum, maximum]`` and return it."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int,))
        and not (isinstance(value, Tensor) and value.ndim == 0 and not value.is_floating_point())
    ):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}.")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}.")
    if maximum is not None and value > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {value}.")
    return value


def check_choice(value: Any, name: str, choices: Iterable[str]) -> str:
    """Check that ``value`` is one of ``choices``; the message lists the valid names."""
    choices = list(choices)
    if value not in choices:
        raise ValueError(f"Unknown {name} {value!r}; valid names are: {', '.join(choices)}.")
    return value


def check_fs(fs: Any, name: str = "fs") -> float:
    """Check a sampling rate in Hz."""
    return check_positive(fs, name)


def check_nonempty(seq: Sequence[Any], name: str) -> Sequence[Any]:
    """Check that a grid or list is not empty."""
    if len(seq) == 0:
        raise ValueError(f"{name} must not be empty.")
    return seq


def check_fitted(module: Any, *buffers: str) -> None:
    """Raise ``RuntimeError`` when a fitted buffer is missing."""
    for b in buffers:
        if getattr(module, b, None) is None:
            raise RuntimeError(
                f"{type(module).__name__} is not fitted yet: call .fit(...) before using it."
            )


def check_real(value: Any, name: str) -> float:
    """Check a finite real number (of any sign) and return it as ``float``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}.")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}.")
    return value


def check_duration(duration: Any, fs: float, name: str = "duration") -> int:
    """Check a signal duration in seconds and return its sample count ``round(duration * fs)``.

    At least two samples (one sample step) are required.
    """
    duration = check_positive(duration, name)
    m = round(duration * fs)
    if m < 2:
        raise ValueError(
            f"{name}={duration} s at fs={fs} Hz gives {m} sample(s); at least 2 (one sample "
            f"step, {2 / fs:g} s) are needed. Increase {name} or fs."
        )
    return m


def check_error_score(value: Any) -> float | str:
    """Check a search's ``error_score``: ``"raise"`` or a number that is not NaN."""
    if value == "raise":
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(
            f"error_score must be 'raise' or a number (e.g. math.inf), got "
            f"{type(value).__name__} ({value!r})."
        )
    if math.isnan(value):
        raise ValueError(
            "error_score must be 'raise' or a number that is not NaN (a NaN cost cannot be "
            "ranked); use math.inf to rank failed cells last."
        )
    return float(value)
