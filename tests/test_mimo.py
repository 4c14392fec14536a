"""MIMO end to end: a half car on two actuators, from files to drive files."""

from __future__ import annotations

import pytest
import torch

import torchrr
from torchrr import io
from torchrr.recording import Recording
from torchrr.rig import HalfCarParams, half_car
from torchrr.signals import aprbs, iso8608, pad

FS = 50.0


def test_half_car_statics_and_modes():
    rig = half_car(fs=FS, sensors=("front_defl", "rear_defl", "body_acc", "front_wheel_acc"))
    # A constant drive ends with no suspension force: deflections and accelerations vanish.
    u = torch.stack([torch.full((600,), 0.02), torch.full((600,), -0.01)])[None].double()
    z = rig(u)
    assert float(z[..., -1].abs().max()) < 1e-6
    # Body modes near 1-1.5 Hz and wheel hop near 11-12 Hz (module docstring).
    freqs = sorted({round(float(f), 1) for f in torch.linalg.eigvals(rig.A).abs() / 6.283185})
    assert freqs[0] > 1.0 and freqs[1] < 1.5 and 11.0 < freqs[2] < freqs[3] < 12.5
    with pytest.raises(ValueError, match="valid names"):
        half_car(fs=FS, sensors=("roll_acc",))
    with pytest.raises(ValueError, match="body_mass"):
        HalfCarParams(body_mass=-1.0)


def drives(duration: float, seed: int) -> torch.Tensor:
    """Independent APRBS on the two actuators."""
    return torch.cat([aprbs(duration, FS, seed=seed), aprbs(duration, FS, seed=seed + 50)], 1)


def test_mimo_from_files_to_drive_files(tmp_path):
    rig = half_car(fs=FS)
    (u_tr, _), (u_val, m_val) = (pad(drives(d, s), 1.0, FS) for d, s in ((40.0, 0), (20.0, 1)))
    front = iso8608(12.0, FS, road_class="C", speed=15.0, band=(0.3, 1.6), seed=2)
    lag = round((1.2 + 1.4) / 15.0 * FS)  # the rear wheel meets the road a wheelbase later
    rear = torch.cat([torch.zeros(1, 1, lag, dtype=front.dtype), front[..., :-lag]], -1)
    u_te, m_te = pad(torch.cat([front, rear], 1), 1.0, FS)
    drive_names, sensors = ("front_actuator", "rear_actuator"), rig.sensors
    for name, u in (("train", u_tr), ("val", u_val), ("test", u_te)):
        io.save(tmp_path / f"{name}_drive.mat", Recording(u, FS, drive_names, ("m", "m")))
        io.save(tmp_path / f"{name}_response.h5", Recording(rig(u), FS, sensors))

    # The lab: everything from files, checked against the rig.
    rec = {k: io.load(tmp_path / f"{k}_response.h5").check_responses(rig) for k in ("train", "val")}
    drv = {k: io.load(tmp_path / f"{k}_drive.mat").check_drives(rig) for k in ("train", "val")}
    found = torchrr.grid_search(
        rig,
        train=(drv["train"].data, rec["train"].data),
        val=(drv["val"].data, rec["val"].data),
        val_mask=m_val,
        window_sizes=[25, 50],
        regressors=["ridge"],
        verbose=False,
    )
    target = io.load(tmp_path / "test_response.h5").check_responses(rig)
    u_hat = found.model(target.data)
    path = io.save(tmp_path / "test.drv", Recording(u_hat, FS, drive_names, ("m", "m")))
    played = io.load(path).check_drives(rig)  # int16 counts, as a controller plays them
    assert played.channels == drive_names
    scores = torchrr.evaluate(rig, found.model, u_te, target.data, mask=m_te)
    # The drive file plays what the model reconstructed, to half an int16 count.
    replayed = torchrr.evaluate(rig, lambda z: played.data, u_te, target.data, mask=m_te)
    assert max(scores["output"].values()) < 5.0, scores["output"]
    for s in sensors:
        assert replayed["output"][s] == pytest.approx(scores["output"][s], abs=0.05)
