"""Excitation and test signals: APRBS, ISO 8608 roads, sweeps and steps, dead-time
padding, measurement noise and resampling (dissertation sections 2.1.1, 4.1 and 5.6.1).

Every generator returns batch-first drives of shape ``(batch, 1, m)`` with
``m = round(duration * fs)`` samples at ``t_k = k / fs``, float64 unless ``dtype`` says
otherwise. Random generators take a ``torch.Generator`` or a ``seed``; the same seed gives
the same signal.
"""

from .aprbs import aprbs
from .basic import SWEEP_METHODS, step, sweep
from .deadtime import pad
from .integrate import cumulative_rectangle, cumulative_trapezoid, integrate
from .noise import add_noise
from .resample import rational_ratio, resample, resample_to_length
from .road import ISO8608_CLASSES, N0, iso8608, iso8608_psd

#: Drive generators by name, as signal specs (``{"kind": ..., ...}``) name them.
GENERATORS = {"aprbs": aprbs, "iso8608": iso8608, "sweep": sweep, "step": step}

__all__ = [
    "GENERATORS",
    "ISO8608_CLASSES",
    "N0",
    "SWEEP_METHODS",
    "add_noise",
    "cumulative_rectangle",
    "cumulative_trapezoid",
    "integrate",
    "aprbs",
    "iso8608",
    "iso8608_psd",
    "pad",
    "rational_ratio",
    "resample",
    "resample_to_length",
    "step",
    "sweep",
]
