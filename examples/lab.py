"""A simulated lab for the file workflow of ``docs/tutorial_lab.md``.

The "lab" is a linear quarter car (Table 2.1 with k_NL = 0) at 100 Hz behind files: it
records runs as a controller would (RPC III drive and response files, 1 % sensor noise,
eq. 5.25), and plays drive files it is given.

Usage::

    python examples/lab.py record OUT       # sysid, train and val runs, and a road target
    python examples/lab.py play DRIVE RESPONSE
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from torchrr import io
from torchrr.recording import Recording
from torchrr.rig import QuarterCar, QuarterCarParams
from torchrr.signals import add_noise, aprbs, iso8608, pad

FS = 100.0
SENSORS = ("sprung_acc", "spring_defl")
UNITS = ("m/s^2", "m")
LAB = QuarterCar(QuarterCarParams().linear(), sensors=SENSORS, fs=FS)


def measure(u: torch.Tensor, seed: int) -> Recording:
    """The lab's recording of its response to ``u``: 1 % noise on every sensor."""
    with torch.no_grad():
        z = add_noise(LAB(u), 1.0, seed=seed)
    return Recording(z, FS, SENSORS, UNITS)


def record(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    g = torch.Generator().manual_seed(7)
    noise = torch.randn(1, 1, 6000, dtype=torch.float64, generator=g) * 0.01  # sysid run
    runs = {
        "sysid": noise,
        "train": pad(aprbs(26.3, FS, seed=0), 1.0, FS)[0],
        "val": pad(aprbs(15.9, FS, seed=1), 1.0, FS)[0],
        "road": pad(
            iso8608(10.0, FS, road_class="C", speed=10.0, band=(0.01, 5.0), seed=2), 1.0, FS
        )[0],
    }
    for k, (name, u) in enumerate(runs.items()):
        if name != "road":  # of the road the lab has the vehicle's responses only
            io.save(out / f"{name}.drv", Recording(u, FS, ("actuator",), ("m",)), overwrite=True)
        io.save(out / f"{name}.rsp", measure(u, seed=100 + k), overwrite=True)
    print(f"recorded {', '.join(runs)} in {out}")


def play(drive: Path, response: Path) -> None:
    u = io.load(drive).check_drives(LAB)
    io.save(response, measure(u.data, seed=999), overwrite=True)
    print(f"played {drive} -> {response}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("record").add_argument("out", type=Path)
    p = sub.add_parser("play")
    p.add_argument("drive", type=Path)
    p.add_argument("response", type=Path)
    args = parser.parse_args()
    record(args.out) if args.command == "record" else play(args.drive, args.response)


if __name__ == "__main__":
    main()
