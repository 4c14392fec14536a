"""The map protocol: what the pipeline asks of the map between the scalers.

A map is any ``nn.Module`` from standardized response windows ``(..., o*s)`` to standardized
drive windows ``(..., q*s)``. Three optional parts decide how the pipeline treats it; this
module is the only place that looks for them:

- ``fit(X, Y) -> self``: a **closed-form** map, fitted by
  :meth:`torchrr.ResponseReconstructor.fit`. Without it the map is **trainable**
  (e.g. with :class:`torchrr.lightning.ReconstructionModule`).
- ``path() -> path``: a regularisation path of the map (one decomposition, many values of
  the hyper-parameter named by the class attribute ``regularisation``), used by
  :class:`torchrr.ReconstructionPath` and the search. A path has ``fit(X, Y)``,
  ``predict(X, grid) -> (G, ..., r)``, ``regressor(value)`` and ``default_grid()``, and
  optionally ``max_components_`` (the latent variables available after ``fit``, which
  bounds explicit latent grids). A path that also exposes the factors of
  :class:`torchrr.nn.regressors.RegularisationPath` gets the FFT route to ADA.
- ``target``: ``"window"`` (default: predicts whole windows, merged by the window spec's
  merge) or ``"centre"`` (predicts the drive sample at each window's centre, section 7.5;
  such maps are fitted on windows ``(n, o, s)`` with the lag axis apart).

Fitted tensors are buffers that start as ``None``; :class:`FittedModule` (re-exported here)
lets a fresh, unfitted instance load a fitted ``state_dict``. See ``docs/extending.md`` for a
worked example of a user's map.
"""

from __future__ import annotations

from typing import Any

from torch import nn

from torchrr.functional.spec import TARGETS
from torchrr.nn.regressors.base import FittedModule

__all__ = [
    "FittedModule",
    "check_map",
    "has_path",
    "is_closed_form",
    "map_regularisation",
    "map_target",
    "path_max_components",
]


def check_map(map: Any) -> nn.Module:
    """Check that ``map`` is an ``nn.Module`` with a valid target layout."""
    if not isinstance(map, nn.Module):
        raise TypeError(
            f"map must be an nn.Module from (..., o*s) to (..., q*s), got {type(map).__name__}."
        )
    map_target(map)
    return map


def map_target(map: Any) -> str:
    """The map's target layout, ``"window"`` unless it declares ``target = "centre"``."""
    target = getattr(map, "target", "window")
    if target not in TARGETS:
        raise ValueError(
            f"{type(map).__name__}.target must be one of {', '.join(TARGETS)}, got {target!r}."
        )
    return target


def is_closed_form(map: Any) -> bool:
    """True for maps with a closed-form ``fit(X, Y)``."""
    return callable(getattr(map, "fit", None))


def map_regularisation(map: Any) -> str | None:
    """The name of the hyper-parameter a search sweeps, or ``None`` (nothing to sweep)."""
    return getattr(map, "regularisation", None)


def has_path(map: Any) -> bool:
    """True for maps that offer a regularisation ``path()``."""
    return callable(getattr(map, "path", None)) and map_regularisation(map) is not None


def path_max_components(path: Any) -> int | None:
    """A fitted path's ``max_components_``, or ``None`` when it does not declare one."""
    value = getattr(path, "max_components_", None)
    return None if value is None else int(value)
