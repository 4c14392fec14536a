"""A linear half car on two actuators: the multi-input example rig.

Four degrees of freedom, ``q = [z, theta, z_uf, z_ur]``: body heave (up) and pitch (nose
up), and the front and rear wheel hops. The two drives are the actuator displacements under
the front and rear tyres, as for the quarter car of chapter 2 (eqs. 2.1-2.4), of which each
axle is a linear copy joined through the body's pitch inertia:

- front and rear suspension forces ``F_f = -k_f d_f - c_f d_f'`` with deflections
  ``d_f = z + a theta - z_uf`` and ``d_r = z - b theta - z_ur``;
- ``m_b z'' = F_f + F_r``, ``I theta'' = a F_f - b F_r``;
- ``m_uf z_uf'' = -F_f + k_t (u_f - z_uf)`` and likewise at the rear.

The defaults are those of a mid-size passenger car's half (body 580 kg, pitch inertia
1100 kg m^2, a = 1.2 m and b = 1.4 m from the centre of mass, springs 20 and 22 kN/m,
dampers 1.5 kN s/m, wheels 40 and 35 kg, tyres 190 kN/m): body modes near 1-1.5 Hz and
wheel hop near 11-12 Hz, the frequency bands of the quarter car of Table 2.1.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, fields

import torch
from torch import Tensor

from torchrr._checks import check_choice, check_positive
from torchrr.rig.protocol import check_sensor_names
from torchrr.rig.state_space import LinearRig

__all__ = ["HALF_CAR_SENSORS", "HalfCarParams", "half_car"]

#: Sensors of the half car, in the order of its output matrix.
HALF_CAR_SENSORS: tuple[str, ...] = (
    "body_acc",
    "pitch_acc",
    "front_defl",
    "rear_defl",
    "front_wheel_acc",
    "rear_wheel_acc",
)


@dataclass(frozen=True)
class HalfCarParams:
    """Half-car parameters in SI units (see the module docstring for the defaults)."""

    body_mass: float = 580.0
    pitch_inertia: float = 1100.0
    front_distance: float = 1.2
    rear_distance: float = 1.4
    front_stiffness: float = 20_000.0
    rear_stiffness: float = 22_000.0
    front_damping: float = 1_500.0
    rear_damping: float = 1_500.0
    front_wheel_mass: float = 40.0
    rear_wheel_mass: float = 35.0
    tyre_stiffness: float = 190_000.0

    def __post_init__(self) -> None:
        for f in fields(self):
            check_positive(getattr(self, f.name), f.name)


def _matrices(p: HalfCarParams) -> tuple[Tensor, ...]:
    """``M q'' + C q' + K q = Bu u`` for ``q = [z, theta, z_uf, z_ur]``."""
    f64 = torch.float64
    front = torch.tensor([1.0, p.front_distance, -1.0, 0.0], dtype=f64)  # d_f = front @ q
    rear = torch.tensor([1.0, -p.rear_distance, 0.0, -1.0], dtype=f64)
    K = p.front_stiffness * torch.outer(front, front) + p.rear_stiffness * torch.outer(rear, rear)
    C = p.front_damping * torch.outer(front, front) + p.rear_damping * torch.outer(rear, rear)
    K[2, 2] += p.tyre_stiffness
    K[3, 3] += p.tyre_stiffness
    M = torch.diag(
        torch.tensor(
            [p.body_mass, p.pitch_inertia, p.front_wheel_mass, p.rear_wheel_mass], dtype=f64
        )
    )
    Bu = torch.zeros(4, 2, dtype=f64)
    Bu[2, 0] = Bu[3, 1] = p.tyre_stiffness
    return M, C, K, Bu, front, rear


def half_car(
    params: HalfCarParams | None = None,
    *,
    fs: float,
    sensors: Iterable[str] = ("body_acc", "pitch_acc", "front_defl", "rear_defl"),
) -> LinearRig:
    """The half car as a :class:`~torchrr.rig.LinearRig` (exact first-order hold).

    Args:
        params: parameters; default :class:`HalfCarParams`.
        fs: sampling rate in Hz.
        sensors: any of :data:`HALF_CAR_SENSORS`.

    Shape:
        - Input ``u``: ``(B, 2, m)``, front and rear actuator displacements in m.
        - Output: ``(B, len(sensors), m)``.
    """
    params = HalfCarParams() if params is None else params
    sensors = check_sensor_names(sensors)
    for s in sensors:
        check_choice(s, "sensor", HALF_CAR_SENSORS)
    M, Cd, K, Bu, front, rear = _matrices(params)
    M_inv = torch.linalg.inv(M)
    Z, I = torch.zeros(4, 4, dtype=torch.float64), torch.eye(4, dtype=torch.float64)
    A = torch.cat([torch.cat([Z, I], 1), torch.cat([-M_inv @ K, -M_inv @ Cd], 1)], 0)
    B = torch.cat([torch.zeros(4, 2, dtype=torch.float64), M_inv @ Bu], 0)
    zeros = torch.zeros(4, dtype=torch.float64)
    rows = {
        "body_acc": (A[4], B[4]),
        "pitch_acc": (A[5], B[5]),
        "front_defl": (torch.cat([front, zeros]), torch.zeros(2, dtype=torch.float64)),
        "rear_defl": (torch.cat([rear, zeros]), torch.zeros(2, dtype=torch.float64)),
        "front_wheel_acc": (A[6], B[6]),
        "rear_wheel_acc": (A[7], B[7]),
    }
    C = torch.stack([rows[s][0] for s in sensors])
    D = torch.stack([rows[s][1] for s in sensors])
    return LinearRig(A, B, C, D, fs=fs, sensors=sensors)
