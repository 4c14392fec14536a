"""Well-posedness checks of the forward problem (dissertation section 2.2)."""

from __future__ import annotations

import torch
from torch import Tensor

from torchrr._checks import check_choice, check_fs, check_int, check_positive
from torchrr.rig.params import QuarterCarParams
from torchrr.rig.protocol import check_drive, check_rig
from torchrr.rig.quarter_car import SENSORS, QuarterCar

__all__ = ["convergence_ratio", "perturbation_error"]


def convergence_ratio(
    u: Tensor,
    *,
    fs: float,
    params: QuarterCarParams | None = None,
    substeps: int = 1,
    sensor: str = "spring_defl",
) -> Tensor:
    """Error-norm ratio of eq. 2.8 for the RK4 quarter car over halved step sizes.

    The drive is simulated with step sizes ``h1 = 1 / (fs * substeps)``, ``h1 / 2`` and
    ``h1 / 4``, giving responses ``z1, z2, z3``; the ratio is
    ``||z2 - z1||_2 / ||z3 - z2||_2``. A fourth-order solver on a well-posed problem gives
    about 16. The dissertation uses ``h1 = 5e-4`` s, e.g. ``fs=500, substeps=4``.

    Args:
        u: drives (road displacement).
        fs: sampling rate in Hz.
        params: the car; Table 2.1 defaults when ``None``.
        substeps: RK4 steps per sample of the coarsest run.
        sensor: the response compared (eq. 2.8 uses the spring deflection).

    Shape:
        - Input ``u``: ``(B, 1, m)``.
        - Output: ``(B,)``, one ratio per drive.
    """
    check_drive(u, 1)
    check_fs(fs)
    s1 = check_int(substeps, "substeps", minimum=1)
    check_choice(sensor, "sensor", SENSORS)
    z = [
        QuarterCar(params, sensors=(sensor,), fs=fs, substeps=s1 * 2**i, method="rk4")(u)[:, 0]
        for i in range(3)
    ]
    return torch.linalg.vector_norm(z[1] - z[0], dim=-1) / torch.linalg.vector_norm(
        z[2] - z[1], dim=-1
    )


def perturbation_error(
    rig,
    u: Tensor,
    *,
    amplitude: float = 1e-4,
    duration: float = 1e-3,
    sensor: str | None = "spring_defl",
) -> Tensor:
    """Perturbation error of eq. 2.9: ``||z_perturbed - z_unperturbed||_2``.

    The drive is perturbed by ``amplitude`` on the samples with ``t < duration`` (at least
    the first sample; section 2.2 uses 1e-4 m for 1 ms at t = 0). A small error means small
    input changes give bounded response changes. Works with any :class:`Rig`.

    Args:
        rig: the rig, e.g. ``QuarterCar(fs=..., sensors=("spring_defl",))``.
        u: drives.
        amplitude: perturbation added to every drive channel.
        duration: length of the perturbation in s.
        sensor: the response compared; ``None`` compares all of the rig's sensors.

    Shape:
        - Input ``u``: ``(B, q, m)``.
        - Output: ``(B,)``.
    """
    check_rig(rig)
    check_drive(u, rig.n_inputs)
    amplitude = check_positive(amplitude, "amplitude")
    duration = check_positive(duration, "duration")
    if sensor is not None:
        ch = [rig.sensors.index(check_choice(sensor, "sensor", rig.sensors))]
    else:
        ch = list(range(len(rig.sensors)))
    n = max(1, min(u.shape[-1], int(round(duration * rig.fs))))
    bump = torch.zeros_like(u)
    bump[..., :n] = amplitude
    z0 = rig(u)[:, ch]
    z1 = rig(u + bump)[:, ch]
    return torch.linalg.vector_norm((z1 - z0).flatten(1), dim=-1)
