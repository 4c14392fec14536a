"""Hardware in the loop: a real rig behind the :class:`~torchrr.rig.Rig` protocol.

Two adapters cover what labs have:

- a Python callable that plays a drive on the controller and returns the measured
  responses: wrap it in :class:`torchrr.rig.FunctionRig` (``numpy=True`` hands it a float64
  array);
- a controller that plays drive files and records response files: :class:`FileExchangeRig`
  writes each drive file, then runs a command given as an argument list, or waits for the
  response file to appear, reads it, aligns it to the drive and trims it.

No shell command is ever built from user data: the command is an argument list whose
``{drive}`` and ``{response}`` items are replaced by the file paths, and it runs without a
shell. ``dry_run=True`` writes the drive files that would be played and plays nothing.
"""

from __future__ import annotations

import subprocess
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

import torchrr._checks as _checks
from torchrr import io
from torchrr.recording import Recording
from torchrr.rig.protocol import check_drive, check_sensor_names

__all__ = ["FileExchangeRig", "align_lag"]


def align_lag(reference: np.ndarray, recorded: np.ndarray, max_lag: int) -> int:
    """The lag ``L`` in ``[0, max_lag]`` at which ``recorded[L:]`` best matches ``reference``.

    Found as the peak of their cross-correlation (by FFT), so a response file that starts
    ``L`` samples before the drive was played is aligned by dropping its first ``L`` samples.

    Shape:
        - reference: ``(m,)``; recorded: ``(m + max_lag,)`` or longer.
    """
    n = reference.size
    a = reference - reference.mean()
    b = recorded[: n + max_lag] - recorded[: n + max_lag].mean()
    size = 1 << int(np.ceil(np.log2(n + b.size)))
    corr = np.fft.irfft(np.fft.rfft(b, size) * np.conj(np.fft.rfft(a, size)), size)
    return int(np.argmax(corr[: max_lag + 1]))


class FileExchangeRig(nn.Module):
    """A rig behind a file exchange with its controller.

    For every drive ``u[b]`` the rig writes ``<workdir>/<name>_<k><drive_suffix>`` (through
    :func:`torchrr.io.save`, e.g. an RPC III ``.drv``), then either runs ``command`` (an
    argument list; ``{drive}`` and ``{response}`` items are replaced by the paths) or waits
    up to ``timeout`` seconds for ``<workdir>/<name>_<k><response_suffix>`` to appear and
    stop growing. The response file is read, checked (rate, sensor names), aligned and
    trimmed to the drive's length:

    - with ``reference`` (the name of a response-file channel that records the played
      drive, as controllers do), by cross-correlation with the drive over ``max_lag``
      samples; the lag is kept in :attr:`lags`;
    - without it, the response file must start with the drive, and is cut at its length.

    Args:
        workdir: folder of the exchanged files.
        fs: sampling rate in Hz.
        n_inputs: drive channels (actuators).
        sensors: response channels used, in order (selected by name from each file).
        drive_channels: names written for the drive channels; default ``drive0, ...``.
        command: argument list run for each drive (no shell), or ``None`` to wait.
        name: stem of the exchanged file names.
        drive_suffix: drive file format, by suffix.
        response_suffix: response file format, by suffix.
        timeout: seconds to wait for a response file, or for the command.
        poll: seconds between looks at the folder.
        reference: response-file channel that records the played drive, for alignment.
        max_lag: largest lag searched, in samples.
        check: called with each drive before it is written (e.g. drive limits); raises to
            refuse a drive.
        dry_run: write the drive files and play nothing (responses are NaN, with a warning).

    Shape:
        - Input ``u``: ``(B, q, m)``.
        - Output: ``(B, o, m)``.
    """

    differentiable = False

    def __init__(
        self,
        workdir: str | Path,
        *,
        fs: float,
        n_inputs: int,
        sensors: Sequence[str],
        drive_channels: Sequence[str] | None = None,
        command: Sequence[str] | None = None,
        name: str = "run",
        drive_suffix: str = ".drv",
        response_suffix: str = ".rsp",
        timeout: float = 600.0,
        poll: float = 0.5,
        reference: str | None = None,
        max_lag: int = 0,
        check: Callable[[Tensor], None] | None = None,
        dry_run: bool = False,
    ) -> None:
        super().__init__()
        self.workdir = Path(workdir)
        self.fs = _checks.check_fs(fs)
        self.n_inputs = _checks.check_int(n_inputs, "n_inputs", minimum=1)
        self.sensors = check_sensor_names(sensors)
        self.drive_channels = tuple(drive_channels or [f"drive{j}" for j in range(n_inputs)])
        if len(self.drive_channels) != self.n_inputs:
            raise ValueError(f"drive_channels names {len(self.drive_channels)} of {n_inputs}.")
        if command is not None and (
            isinstance(command, str) or not all(isinstance(c, str) for c in command)
        ):
            raise TypeError(
                "command must be a list of argument strings (no shell), e.g. "
                "['controller', 'play', '{drive}', '{response}']."
            )
        self.command = None if command is None else tuple(command)
        for suffix in (drive_suffix, response_suffix):
            io._format(Path("x" + suffix))  # an unknown suffix fails here, not mid-test
        self.name, self.drive_suffix, self.response_suffix = name, drive_suffix, response_suffix
        self.timeout = _checks.check_positive(timeout, "timeout")
        self.poll = _checks.check_positive(poll, "poll")
        self.reference = reference
        self.max_lag = _checks.check_int(max_lag, "max_lag", minimum=0)
        self.check, self.dry_run = check, bool(dry_run)
        self.lags: list[int] = []
        self._count = 0

    def _paths(self) -> tuple[Path, Path]:
        self._count += 1
        stem = f"{self.name}_{self._count:04d}"
        return (
            self.workdir / f"{stem}{self.drive_suffix}",
            self.workdir / f"{stem}{self.response_suffix}",
        )

    def _exchange(self, drive: Path, response: Path) -> None:
        if self.command is not None:
            args = [
                a.replace("{drive}", str(drive)).replace("{response}", str(response))
                for a in self.command
            ]
            subprocess.run(args, check=True, timeout=self.timeout, shell=False)
        deadline, last = time.monotonic() + self.timeout, -1
        while True:
            size = response.stat().st_size if response.exists() else -1
            if size > 0 and size == last:
                return  # present and no longer growing
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"No response file {response} within {self.timeout:g} s of writing {drive}."
                )
            last = size
            time.sleep(self.poll)

    def _aligned(self, recorded: Recording, drive: Tensor, path: Path) -> Tensor:
        recorded.check_rate(self.fs, "this rig")
        m = drive.shape[-1]
        lag = 0
        if self.reference is not None:
            ref = recorded.select(self.reference).data[0, 0].numpy()
            if ref.size < m:
                raise ValueError(f"{path}: {ref.size} samples, fewer than the drive's {m}.")
            lag = align_lag(drive[0].cpu().double().numpy(), ref, min(self.max_lag, ref.size - m))
        data = recorded.select(self.sensors).data[0]
        if data.shape[-1] < lag + m:
            raise ValueError(
                f"{path}: {data.shape[-1]} samples, fewer than the drive's {m} (after a lag of "
                f"{lag}); record at least the whole drive."
            )
        self.lags.append(lag)
        return data[:, lag : lag + m]

    def forward(self, u: Tensor) -> Tensor:
        check_drive(u, self.n_inputs)
        self.workdir.mkdir(parents=True, exist_ok=True)
        out = []
        for b in range(u.shape[0]):
            if self.check is not None:
                self.check(u[b : b + 1])
            drive, response = self._paths()
            rec = Recording(u[b : b + 1].detach().cpu().double(), self.fs, self.drive_channels)
            io.save(drive, rec)
            if self.dry_run:
                out.append(
                    torch.full((len(self.sensors), u.shape[-1]), float("nan"), dtype=torch.float64)
                )
                continue
            self._exchange(drive, response)
            out.append(self._aligned(io.load(response), u[b], response))
        if self.dry_run:
            warnings.warn(
                f"dry_run: wrote {u.shape[0]} drive file(s) to {self.workdir}; nothing played.",
                stacklevel=2,
            )
        return torch.stack(out).to(dtype=u.dtype, device=u.device)

    def extra_repr(self) -> str:
        how = "command" if self.command else "wait"
        return f"workdir={str(self.workdir)!r}, fs={self.fs}, sensors={self.sensors}, {how}"
