"""Simulated test rigs and the rig protocol (dissertation chapter 2).

A rig maps drives ``(B, q, m)`` to responses ``(B, o, m)`` at a known ``fs``:

- :class:`QuarterCar`, the nonlinear quarter car of eqs. 2.1-2.4;
- :class:`LinearRig`, any continuous-time MIMO state-space model, simulated exactly;
- :class:`FunctionRig`, a wrapper around a user's callable (another simulator, a lab rig).

:func:`check_rig` validates the :class:`Rig` protocol; a rig raises
:class:`RigDivergedError` for a drive that makes it diverge; :func:`convergence_ratio` and
:func:`perturbation_error` are the well-posedness checks of section 2.2.
"""

from torchrr.rig.half_car import HALF_CAR_SENSORS, HalfCarParams, half_car
from torchrr.rig.params import QuarterCarParams
from torchrr.rig.protocol import (
    FunctionRig,
    Rig,
    RigDivergedError,
    check_cost,
    check_rig,
    rig_default_cost,
)
from torchrr.rig.quarter_car import (
    MAX_STEP_RATE,
    MAX_SUBSTEPS,
    SENSORS,
    STEP_RATE,
    QuarterCar,
    default_substeps,
    section_5_1_cost,
)
from torchrr.rig.state_space import LinearRig, StateSpace
from torchrr.rig.wellposed import convergence_ratio, perturbation_error

__all__ = [
    "HALF_CAR_SENSORS",
    "HalfCarParams",
    "half_car",
    "QuarterCarParams",
    "QuarterCar",
    "StateSpace",
    "LinearRig",
    "FunctionRig",
    "Rig",
    "RigDivergedError",
    "check_cost",
    "check_rig",
    "rig_default_cost",
    "section_5_1_cost",
    "convergence_ratio",
    "perturbation_error",
    "SENSORS",
    "STEP_RATE",
    "MAX_STEP_RATE",
    "MAX_SUBSTEPS",
    "default_substeps",
]
