"""The rig protocol: anything that maps drives ``(B, q, m)`` to responses ``(B, o, m)``."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, Protocol, runtime_checkable

import numpy as np
import torch
from torch import Tensor, nn

from torchrr._checks import check_choice, check_fs, check_int, check_signal

__all__ = [
    "Rig",
    "RigDivergedError",
    "check_rig",
    "FunctionRig",
    "check_cost",
    "rig_default_cost",
]


class RigDivergedError(RuntimeError):
    """A drive made the rig diverge: its response is not finite, or it cannot be followed.

    The library's rigs raise it when a simulated response becomes non-finite
    (:class:`~torchrr.rig.QuarterCar`, :class:`~torchrr.rig.LinearRig`). A user's rig should
    raise it (or return non-finite responses) for a drive that it cannot follow, such as one
    beyond its stroke. :func:`torchrr.scoring.score_drives` scores such a drive ``inf``:
    the candidate that produced it is infinitely bad, and the search goes on without a
    warning. Any other exception from a rig is a rig fault (see ``error_score`` of
    :func:`torchrr.selection.grid_search`). It subclasses ``RuntimeError``, which rigs
    raised before it existed.
    """


@runtime_checkable
class Rig(Protocol):
    """A test rig: a callable from drives to responses at a known sampling rate.

    Attributes:
        fs: sampling rate in Hz of both drives and responses.
        n_inputs: number of drive channels q.
        sensors: names of the o response channels, in output order.
        default_cost: optional; the sensors whose mean output MFFE a search minimises when
            no cost is given (every sensor when the rig does not declare it).

    Shape:
        - Input ``u``: ``(B, q, m)``.
        - Output: ``(B, o, m)`` with ``o = len(sensors)``.

    Raises:
        RigDivergedError: when a drive makes the rig diverge (or exceeds what it can
            follow); searches and evaluations score that drive ``inf``. Returning
            non-finite responses means the same. Raise nothing else for a bad drive: any
            other exception is treated as a fault of the rig itself (a lost connection, a
            bug), which a search reports by a :class:`~torchrr.selection.RigErrorWarning`
            or re-raises (``error_score``), and which :func:`~torchrr.scoring.evaluate`
            always re-raises.
    """

    fs: float
    n_inputs: int
    sensors: tuple[str, ...]

    def __call__(self, u: Tensor) -> Tensor: ...


def check_sensor_names(sensors: Any, name: str = "sensors") -> tuple[str, ...]:
    """Normalise a sensor list to a non-empty tuple of unique strings."""
    if isinstance(sensors, str):
        sensors = (sensors,)
    if not isinstance(sensors, Iterable):
        raise TypeError(f"{name} must be a sequence of strings, got {type(sensors).__name__}.")
    sensors = tuple(sensors)
    if len(sensors) == 0:
        raise ValueError(f"{name} must not be empty.")
    for s in sensors:
        if not isinstance(s, str):
            raise TypeError(f"{name} must contain strings, got {type(s).__name__} ({s!r}).")
    if len(set(sensors)) != len(sensors):
        raise ValueError(f"{name} must be unique, got {sensors}.")
    return sensors


def rig_default_cost(rig: Any) -> tuple[str, ...]:
    """The sensors a rig declares as its default cost, or all of its sensors."""
    declared = getattr(rig, "default_cost", None)
    return tuple(rig.sensors) if declared is None else tuple(declared)


def check_cost(rig: Any, cost: str | Iterable[str] | None = None) -> tuple[str, ...]:
    """The cost sensors: ``cost`` (one name or several) or the rig's default, validated.

    Raises:
        ValueError: for an empty cost or a name that is not one of the rig's sensors.
    """
    chosen = (
        rig_default_cost(rig) if cost is None else (cost,) if isinstance(cost, str) else tuple(cost)
    )
    if not chosen:
        raise ValueError(f"cost must name at least one sensor of {tuple(rig.sensors)}.")
    for s in chosen:
        check_choice(s, "cost sensor", rig.sensors)
    return chosen


def check_drive(u: Any, n_inputs: int, name: str = "u") -> Tensor:
    """Check a drive ``(B, q, m)``: float32/float64, finite, ``q == n_inputs`` and ``m >= 2``."""
    check_signal(u, name, channels=n_inputs)
    if u.shape[-1] < 2:
        raise ValueError(
            f"{name} must have at least 2 samples (one sample step) in dim 2, got shape "
            f"{tuple(u.shape)}."
        )
    return u


def check_rig(rig: Any, n_inputs: int | None = None) -> Any:
    """Check that ``rig`` follows the :class:`Rig` protocol.

    Args:
        rig: the object to check.
        n_inputs: when given, the number of drive channels the caller will feed.

    Returns:
        ``rig`` unchanged.

    Raises:
        TypeError: when ``rig`` is not callable or an attribute has the wrong type.
        ValueError: when an attribute has an invalid value or ``n_inputs`` differs.
    """
    if not callable(rig):
        raise TypeError(
            f"rig must be callable (B, q, m) -> (B, o, m), got {type(rig).__name__}. "
            "Wrap a plain function with FunctionRig(fn, fs=..., n_inputs=..., sensors=...)."
        )
    missing = [a for a in ("fs", "n_inputs", "sensors") if not hasattr(rig, a)]
    if missing:
        raise TypeError(
            f"rig {type(rig).__name__} lacks attribute(s) {', '.join(missing)}; a rig needs fs, "
            "n_inputs and sensors. Wrap it with FunctionRig(fn, fs=..., n_inputs=..., sensors=...)."
        )
    check_fs(rig.fs, "rig.fs")
    check_int(rig.n_inputs, "rig.n_inputs", minimum=1)
    if not isinstance(rig.sensors, tuple):
        raise TypeError(f"rig.sensors must be a tuple of str, got {type(rig.sensors).__name__}.")
    check_sensor_names(rig.sensors, "rig.sensors")
    if n_inputs is not None and int(rig.n_inputs) != n_inputs:
        raise ValueError(
            f"rig takes {rig.n_inputs} drive channel(s) but {n_inputs} were requested; "
            "use a map with matching q."
        )
    return rig


class FunctionRig(nn.Module):
    """Wrap a user's callable (another simulator, a real lab rig) as a :class:`Rig`.

    The wrapped callable gets the drive and must return responses of shape
    ``(B, len(sensors), m)``; a numpy array is converted back to a tensor with the drive's
    dtype and device. The output shape is validated on every call.

    Args:
        fn: the callable ``u -> z``.
        fs: sampling rate in Hz.
        n_inputs: number of drive channels q.
        sensors: names of the response channels.
        numpy: pass ``u`` to ``fn`` as a float64 numpy array instead of a tensor.
        differentiable: declare that ``fn`` is differentiable in torch. Default ``False``:
            gradient-based losses through the rig must refuse such a rig.
        default_cost: sensors a search minimises by default; ``None``: all of them.

    Shape:
        - Input ``u``: ``(B, q, m)``.
        - Output: ``(B, o, m)``.

    Example:
        >>> rig = FunctionRig(lambda u: 2 * u, fs=100.0, n_inputs=1, sensors=("y",))
        >>> rig(torch.zeros(3, 1, 50, dtype=torch.float64)).shape
        torch.Size([3, 1, 50])
    """

    def __init__(
        self,
        fn: Callable[[Any], Any],
        *,
        fs: float,
        n_inputs: int,
        sensors: Iterable[str],
        numpy: bool = False,
        differentiable: bool = False,
        default_cost: Iterable[str] | None = None,
    ) -> None:
        super().__init__()
        if not callable(fn):
            raise TypeError(f"fn must be callable, got {type(fn).__name__}.")
        self.fn = fn
        self.fs = check_fs(fs)
        self.n_inputs = check_int(n_inputs, "n_inputs", minimum=1)
        self.sensors = check_sensor_names(sensors)
        self.numpy = bool(numpy)
        self.differentiable = bool(differentiable)
        self.default_cost = None if default_cost is None else check_sensor_names(default_cost)
        if self.default_cost is not None:
            check_cost(self, self.default_cost)

    def forward(self, u: Tensor) -> Tensor:
        check_drive(u, self.n_inputs)
        arg = u.detach().cpu().numpy().astype(np.float64) if self.numpy else u
        z = self.fn(arg)
        if isinstance(z, np.ndarray):
            z = torch.from_numpy(np.ascontiguousarray(z)).to(dtype=u.dtype, device=u.device)
        if not isinstance(z, Tensor):
            raise TypeError(
                f"the wrapped function must return a tensor or numpy array, got {type(z).__name__}."
            )
        expected = (u.shape[0], len(self.sensors), u.shape[-1])
        if tuple(z.shape) != expected:
            raise ValueError(
                f"the wrapped function returned shape {tuple(z.shape)}, expected (B, o, m) = "
                f"{expected} for sensors {self.sensors}."
            )
        return z

    def extra_repr(self) -> str:
        return (
            f"fs={self.fs}, n_inputs={self.n_inputs}, sensors={self.sensors}, "
            f"differentiable={self.differentiable}"
        )
