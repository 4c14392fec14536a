"""``WindowDataModule``: training windows, training segments and full validation signals."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import lightning as L
import torch
from torch import Tensor, nn
from torch.utils.data import DataLoader, Dataset

import torchrr._checks as _checks
from torchrr.functional import WindowSpec, window_pairs, zscore_stats
from torchrr.reconstruct import as_recordings, check_pairs
from torchrr.rig import RigDivergedError, check_rig
from torchrr.scoring import simulate
from torchrr.signals import GENERATORS, add_noise, pad

__all__ = ["WindowDataModule", "simulate_split"]


def simulate_split(
    rig: Any,
    spec: Mapping[str, Any],
    *,
    dead_time: float = 0.0,
    noise: float = 0.0,
    noise_seed: int | None = None,
    rig_batch: int = 16,
) -> tuple[Tensor, Tensor, Tensor]:
    """Generate a drive from ``spec``, pad it with dead time and record the rig's response.

    Args:
        rig: the rig that produces the responses.
        spec: ``{"kind": "aprbs" | "iso8608" | "sweep" | "step", "duration": seconds, ...}``;
            every other key is passed to the generator (``seed``, ``batch``, ``roughness``).
        dead_time: seconds of rest added before and after the drive (section 4.1.4).
        noise: measurement noise in percent of each channel's standard deviation (eq. 5.25).
        noise_seed: seed of the noise.
        rig_batch: drives simulated per rig call.

    Returns:
        ``(u, z, mask)``: drives, (noisy) responses and the bool mask of the scored samples.

    Shape:
        ``u`` ``(B, q, m)``, ``z`` ``(B, o, m)``, ``mask`` ``(m,)``.
    """
    if not isinstance(spec, Mapping):
        raise TypeError(f"A signal spec must be a mapping, got {type(spec).__name__}.")
    options = dict(spec)
    kind = _checks.check_choice(options.pop("kind", "aprbs"), "signal kind", GENERATORS)
    if "duration" not in options:
        raise ValueError(f"Signal spec {dict(spec)!r} needs a 'duration' in seconds.")
    duration = options.pop("duration")
    u = GENERATORS[kind](duration, float(rig.fs), **options)
    u, mask = pad(u, dead_time, float(rig.fs))
    z = simulate(rig, u, batch_size=rig_batch)
    if not bool(torch.isfinite(z).all()):
        raise RigDivergedError(f"The rig diverged on the {kind} drive {dict(spec)!r}.")
    if noise:
        z = add_noise(z, noise, seed=noise_seed)
    return u, z, mask


class _Windows(Dataset):
    def __init__(self, X: Tensor, Y: Tensor) -> None:
        self.X, self.Y = X, Y

    def __len__(self) -> int:
        return self.X.shape[0]

    def __getitem__(self, i: int) -> dict[str, Tensor]:
        return {"x": self.X[i], "y": self.Y[i]}


class _Segments(Dataset):
    """Contiguous segments of the training recordings, never straddling two recordings."""

    def __init__(self, u: list[Tensor], z: list[Tensor], length: int, hop: int) -> None:
        self.u, self.z, self.length = u, z, length
        self.index = [
            (r, a) for r, zr in enumerate(z) for a in range(0, zr.shape[-1] - length + 1, hop)
        ]

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, i: int) -> dict[str, Tensor]:
        r, a = self.index[i]
        sl = slice(a, a + self.length)
        return {"u": self.u[r][:, sl], "z": self.z[r][:, sl]}


class _Signals(Dataset):
    """One item: the whole batch of evaluation recordings, scored at once."""

    def __init__(self, u: Tensor, z: Tensor, mask: Tensor | None) -> None:
        self.item = {"u": u, "z": z}
        if mask is not None:
            self.item["mask"] = mask

    def __len__(self) -> int:
        return 1

    def __getitem__(self, i: int) -> dict[str, Tensor]:
        return self.item


class WindowDataModule(L.LightningDataModule):
    """Training windows (or segments) and full evaluation signals for a reconstruction map.

    The data come either as recordings (``train``, ``val``, ``test`` pairs ``(u, z)``) or are
    simulated in :meth:`setup` from signal specs: the training responses with the
    laboratory ``rig``, the validation and test responses with ``real_rig`` (the
    "real-world" rig of section 7.3; default ``rig``). Training recordings are windowed on
    their own by :func:`torchrr.functional.window_pairs`, the function that
    :class:`torchrr.ResponseReconstructor` windows with, so no window straddles two
    recordings; the reconstructor fits its scalers on the training recordings only.
    Validation and test sets are held out before windowing (section 4.2) and served whole,
    as one batch, so that they are reconstructed, merged, passed through the rig and scored
    exactly as :func:`torchrr.selection.grid_search` does.

    Training batches are shuffled windows ``{"x": (N, o*s), "y": (N, q*s)}`` by default. With
    ``segment`` set they are contiguous segments ``{"u": (N, q, L), "z": (N, o, L)}`` instead,
    which the ``"response"`` loss needs: merging window predictions into a drive needs
    neighbouring windows.

    Args:
        window_size: window length ``s`` in samples.
        stride: window stride of the training windows.
        train: training ``(u, z)``: ``(B, q, m)`` and ``(B, o, m)`` tensors, or sequences of
            recordings of different lengths.
        val: validation ``(u, z)`` tensors ``(B, q, m)`` and ``(B, o, m)``.
        test: test ``(u, z)`` tensors.
        val_mask: bool ``(m,)`` of the scored validation samples (dead time excluded).
        test_mask: bool ``(m,)`` of the scored test samples.
        rig: the laboratory rig; simulates training data and scores reconstructions.
        real_rig: the rig that records validation and test responses; default ``rig``.
        train_signal: spec of the simulated training drive, e.g.
            ``{"kind": "aprbs", "duration": 26.3, "seed": 0}``.
        val_signal: spec of the simulated validation drive.
        test_signal: spec of the simulated test drive.
        dead_time: seconds of rest padded around simulated drives (section 4.1.4).
        noise: measurement noise of simulated responses in percent (eq. 5.25).
        noise_seed: base seed of the noise (training, validation, test add 0, 1, 2).
        segment: training segment length in samples; ``None`` serves windows.
        segment_hop: spacing of segment starts; default ``window_size``.
        batch_size: training windows (or segments) per batch.
        seed: seed of the training shuffle.
        num_workers: DataLoader workers.
        rig_batch: drives simulated per rig call.

    Shape:
        - train batch (windows): ``x`` ``(N, o*s)``, ``y`` ``(N, q*s)``.
        - train batch (segments): ``u`` ``(N, q, L)``, ``z`` ``(N, o, L)``.
        - val / test batch: ``u`` ``(B, q, m)``, ``z`` ``(B, o, m)``, optional ``mask``
          ``(m,)``.
    """

    def __init__(
        self,
        window_size: int,
        *,
        stride: int = 1,
        train: Any = None,
        val: Any = None,
        test: Any = None,
        val_mask: Any = None,
        test_mask: Any = None,
        rig: nn.Module | None = None,
        real_rig: nn.Module | None = None,
        train_signal: dict[str, Any] | None = None,
        val_signal: dict[str, Any] | None = None,
        test_signal: dict[str, Any] | None = None,
        dead_time: float = 0.0,
        noise: float = 0.0,
        noise_seed: int = 0,
        segment: int | None = None,
        segment_hop: int | None = None,
        batch_size: int = 256,
        seed: int = 0,
        num_workers: int = 0,
        rig_batch: int = 16,
    ) -> None:
        super().__init__()
        # Tensors and rigs stay out of the checkpoint's hyper-parameters (weights_only).
        self.save_hyperparameters(
            ignore=["train", "val", "test", "val_mask", "test_mask", "rig", "real_rig"]
        )
        self.window_size = _checks.check_int(window_size, "window_size", minimum=1)
        self.stride = _checks.check_int(stride, "stride", minimum=1)
        if train is None and (rig is None or train_signal is None):
            raise ValueError(
                "WindowDataModule needs training data: pass train=(u, z), or rig=... and "
                "train_signal={'kind': 'aprbs', 'duration': ...} to simulate it."
            )
        if val is None and (rig is None or val_signal is None):
            raise ValueError(
                "WindowDataModule needs a validation set (scored through the rig): pass "
                "val=(u, z), or rig=... and val_signal={...} to simulate it."
            )
        if rig is not None:
            check_rig(rig)
        if real_rig is not None:
            check_rig(real_rig, n_inputs=rig.n_inputs if rig is not None else None)
        self.rig = rig
        self.real_rig = real_rig
        self._given = {"train": train, "val": val, "test": test}
        self._masks = {"val": val_mask, "test": test_mask}
        self._specs = {"train": train_signal, "val": val_signal, "test": test_signal}
        self.dead_time = _checks.check_positive(dead_time, "dead_time", allow_zero=True)
        self.noise = _checks.check_positive(noise, "noise", allow_zero=True)
        self.noise_seed = _checks.check_int(noise_seed, "noise_seed", minimum=0)
        self.segment = (
            None
            if segment is None
            else _checks.check_int(segment, "segment", minimum=self.window_size)
        )
        self.segment_hop = _checks.check_int(
            self.window_size if segment_hop is None else segment_hop, "segment_hop", minimum=1
        )
        self.batch_size = _checks.check_int(batch_size, "batch_size", minimum=1)
        self.seed = _checks.check_int(seed, "seed", minimum=0)
        self.num_workers = _checks.check_int(num_workers, "num_workers", minimum=0)
        self.rig_batch = _checks.check_int(rig_batch, "rig_batch", minimum=1)
        self.z_scale: Tensor | None = None
        self.train_recordings: tuple[list[Tensor], list[Tensor]] | None = None
        self.splits: dict[str, dict[str, Tensor]] = {}

    @property
    def sensors(self) -> tuple[str, ...] | None:
        """The sensor names of the rig, when there is one."""
        return None if self.rig is None else tuple(self.rig.sensors)

    def _split(self, name: str) -> tuple[Any, Any, Any] | None:
        given = self._given[name]
        if given is not None:
            u, z = given
            return u, z, self._masks.get(name)
        spec = self._specs[name]
        if spec is None:
            return None
        source = self.rig if name == "train" or self.real_rig is None else self.real_rig
        return simulate_split(
            source,
            spec,
            dead_time=self.dead_time,
            noise=self.noise,
            noise_seed=self.noise_seed + ("train", "val", "test").index(name),
            rig_batch=self.rig_batch,
        )

    def setup(self, stage: str | None = None) -> None:
        """Simulate (once) and window the training recordings."""
        if self.train_recordings is not None:
            return
        u, z, _ = self._split("train")
        us, zs = as_recordings(u, "train u"), as_recordings(z, "train z")
        check_pairs(us, zs, "train u", "train z")
        X, Y = window_pairs(zs, us, WindowSpec(self.window_size, self.stride))
        # Channel scale of the training responses: the "response" loss is an MSE in these units.
        # zscore_stats is scale-invariant and gives a constant channel the scale 1, not 0.
        self.z_scale = zscore_stats(torch.cat(zs, -1).detach(), dim=-1)[1]
        self.train_recordings = (us, zs)
        self.train_windows = (X, Y)
        for name in ("val", "test"):
            split = self._split(name)
            if split is None:
                continue
            u_s, z_s, mask = split
            _checks.check_signal(u_s, f"{name} u", channels=us[0].shape[0])
            _checks.check_signal(z_s, f"{name} z", channels=zs[0].shape[0])
            check_pairs(list(u_s.unbind(0)), list(z_s.unbind(0)), f"{name} u", f"{name} z")
            if z_s.shape[-1] < self.window_size:
                raise ValueError(
                    f"The {name} set has {z_s.shape[-1]} samples, fewer than the window size "
                    f"{self.window_size}; use a shorter window or a longer {name} recording."
                )
            if mask is not None and (
                not isinstance(mask, Tensor)
                or mask.dtype != torch.bool
                or mask.shape != (z_s.shape[-1],)
            ):
                raise ValueError(
                    f"{name}_mask must be a bool tensor of shape ({z_s.shape[-1]},), got "
                    f"{getattr(mask, 'dtype', type(mask).__name__)} "
                    f"{tuple(getattr(mask, 'shape', ()))}."
                )
            self.splits[name] = {"u": u_s, "z": z_s, **({} if mask is None else {"mask": mask})}

    def train_dataloader(self) -> DataLoader:
        if self.segment is None:
            data: Dataset = _Windows(*self.train_windows)
        else:
            data = _Segments(*self.train_recordings, self.segment, self.segment_hop)
            if len(data) == 0:
                raise ValueError(
                    f"No training recording is as long as segment={self.segment} samples; "
                    "use shorter segments."
                )
        return DataLoader(
            data,
            batch_size=self.batch_size,
            shuffle=True,
            generator=torch.Generator().manual_seed(self.seed),
            num_workers=self.num_workers,
        )

    def _signals(self, name: str) -> DataLoader:
        if name not in self.splits:
            raise RuntimeError(
                f"WindowDataModule has no {name} set: pass {name}=(u, z) or {name}_signal={{...}}."
            )
        s = self.splits[name]
        return DataLoader(_Signals(s["u"], s["z"], s.get("mask")), batch_size=None)

    def val_dataloader(self) -> DataLoader:
        return self._signals("val")

    def test_dataloader(self) -> DataLoader:
        return self._signals("test")
