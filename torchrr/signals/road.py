"""Random road profiles after ISO 8608 (dissertation section 4.1.2)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import torch
from torch import Tensor

from torchrr._checks import check_choice, check_duration, check_fs, check_int, check_positive

from ._common import check_dtype, finish, make_generator

#: Reference spatial frequency n0 of ISO 8608, in cycles/m.
N0: float = 0.1

#: Geometric-mean displacement PSD G_d(n0) of each ISO 8608 road class, in m^3
#: (m^2 per cycle/m). Each class is four times the previous one (twice the amplitude).
ISO8608_CLASSES: dict[str, float] = {c: 16e-6 * 4**k for k, c in enumerate("ABCDEFGH")}


def iso8608_psd(n: Tensor, roughness: float, waviness: float = 2.0) -> Tensor:
    r"""ISO 8608 displacement PSD :math:`G_d(n) = G_d(n_0)\,(n / n_0)^{-w}` (eq. 4.1).

    Args:
        n: spatial frequencies in cycles/m, ``> 0``.
        roughness: :math:`G_d(n_0)` in m^3, e.g. ``ISO8608_CLASSES["C"]``.
        waviness: exponent :math:`w`.

    Returns:
        :math:`G_d(n)` in m^3, with the shape of ``n``.

    Shape:
        - n: any shape :math:`(*)`; output: :math:`(*)`.
    """
    return roughness * (n / N0) ** (-waviness)


def _psd_integral(a: Tensor, b: Tensor, roughness: float, waviness: float) -> Tensor:
    """Closed-form integral of ``iso8608_psd`` from ``a`` to ``b`` (cycles/m), in m^2."""
    scale = roughness * N0**waviness
    if abs(waviness - 1.0) < 1e-12:
        return scale * torch.log(b / a)
    e = 1.0 - waviness
    return scale * (b**e - a**e) / e


def _cosine_taper(m: int, n_taper: int) -> Tensor:
    """Window that rises from 0 to 1 over ``n_taper`` samples at each end (Tukey edges)."""
    w = torch.ones(m, dtype=torch.float64)
    if n_taper > 0:
        ramp = 0.5 * (1 - torch.cos(math.pi * torch.arange(n_taper, dtype=torch.float64) / n_taper))
        w[:n_taper] = ramp
        w[m - n_taper :] = ramp.flip(0)
    return w


def iso8608(
    duration: float,
    fs: float,
    *,
    road_class: str | None = None,
    roughness: float | None = None,
    speed: float = 10.0,
    waviness: float = 2.0,
    band: Sequence[float] = (0.01, 10.0),
    taper: float = 1.0,
    batch: int = 1,
    generator: torch.Generator | None = None,
    seed: int | None = None,
    dtype: torch.dtype = torch.float64,
    device: torch.device | str | None = None,
) -> Tensor:
    r"""Random road displacement after ISO 8608 as a drive in time (section 4.1.2).

    The profile is a sum of cosines in distance ``x`` with random phases, uniform on
    ``[0, 2 pi)``, for the displacement PSD :math:`G_d(n) = G_d(n_0) (n / n_0)^{-w}`
    (eq. 4.1, ``n0 = 0.1`` cycles/m). The frequencies are the grid :math:`n_k = k / L`,
    :math:`\Delta n = 1 / L`, of the road length ``L = speed * m / fs``. Cosine ``k`` has
    amplitude :math:`\sqrt{2 P_k}`, where :math:`P_k` is :math:`G_d` integrated over its
    cell :math:`[n_k - \Delta n/2, n_k + \Delta n/2]` within ``band``, so the variance is
    :math:`\int_{band} G_d\,dn` for any record length. One inverse FFT evaluates the sum.
    The vehicle drives at constant ``speed``, so the sample ``t_k = k / fs`` reads the
    road at ``x = speed * t_k`` and a spatial frequency ``n`` appears at ``f = speed * n``
    Hz.

    The profile has zero mean (no DC term). A raised-cosine taper of ``taper`` seconds
    then brings both ends to exactly 0, so the drive starts and ends at rest like an
    :func:`aprbs` (and can be joined to other signals without jumps).

    Defaults and the APRBS range: class C (``G_d(n0) = 256e-6 m^3``, an average road)
    over 0.01-10 cycles/m has a standard deviation
    :math:`\sqrt{G_d(n_0) n_0^2 (1/0.01 - 1/10)} \approx 0.016` m, so the APRBS training
    range of Table 5.1 (``|u| < 0.1`` m) lies about six standard deviations out and the
    default road stays inside it. ``speed = 10`` m/s (36 km/h) maps the band to 0.1-100 Hz,
    which covers the quarter car's modes and the 100 Hz upper limit of section 4.1.3.

    Content above the Nyquist rate cannot be sampled: when ``speed * band[1] > fs / 2`` the
    band is cut at ``fs / (2 speed)`` with a warning. Spatial frequencies below ``1 / L``
    are not representable in a record of length ``L``.

    Args:
        duration: record length in seconds; ``round(duration * fs) >= 2``.
        fs: sampling rate in Hz, ``> 0``.
        road_class: ISO 8608 class ``"A"`` .. ``"H"`` (case-insensitive); ``"C"`` when
            neither it nor ``roughness`` is given.
        roughness: :math:`G_d(n_0)` in m^3, instead of a class. Not with ``road_class``.
        speed: vehicle speed in m/s, ``> 0``.
        waviness: PSD exponent :math:`w`, ``> 0`` (2 for the ISO classes).
        band: ``(n_low, n_high)`` spatial band in cycles/m, ``0 < n_low < n_high``.
        taper: length in seconds of the raised-cosine fade at each end, ``>= 0``, at most
            half the record.
        batch: number of independent profiles.
        generator: random source for the phases; it is advanced. See ``seed``.
        seed: seed for a fresh generator when ``generator`` is ``None``; with neither,
            torch's global generator is used. Passing both raises ``ValueError``.
        dtype: real floating output dtype (the profile is built in float64).
        device: output device.

    Returns:
        Road displacement in metres, sampled in time.

    Shape:
        - Output: :math:`(B, 1, m)` with ``B = batch``, ``m = round(duration * fs)``.

    Example:
        >>> u = iso8608(10.0, 1000.0, seed=0)
        >>> u.shape
        torch.Size([1, 1, 10000])
    """
    fs = check_fs(fs)
    m = check_duration(duration, fs)
    speed = check_positive(speed, "speed")
    waviness = check_positive(waviness, "waviness")
    taper = check_positive(taper, "taper", allow_zero=True)
    batch = check_int(batch, "batch", minimum=1)
    dtype = check_dtype(dtype)
    if road_class is not None and roughness is not None:
        raise ValueError(
            f"Give either road_class or roughness, not both; got road_class={road_class!r} "
            f"and roughness={roughness}."
        )
    if roughness is None:
        road_class = "C" if road_class is None else road_class
        if not isinstance(road_class, str):
            raise TypeError(f"road_class must be a str, got {type(road_class).__name__}.")
        roughness = ISO8608_CLASSES[check_choice(road_class.upper(), "road_class", ISO8608_CLASSES)]
    else:
        roughness = check_positive(roughness, "roughness")
    if len(band) != 2:
        raise ValueError(f"band must be (n_low, n_high), got {band!r}.")
    n_lo = check_positive(band[0], "band[0]")
    n_hi = check_positive(band[1], "band[1]")
    if n_lo >= n_hi:
        raise ValueError(f"band must satisfy band[0] < band[1], got {tuple(band)}.")
    n_taper = round(taper * fs)
    if 2 * n_taper > m:
        raise ValueError(
            f"taper={taper} s at each end is longer than half the record ({m / fs / 2:g} s); "
            "shorten taper or lengthen duration."
        )
    n_nyq = fs / (2 * speed)
    if n_hi > n_nyq:
        warnings.warn(
            f"band[1]={n_hi} cycles/m at speed={speed} m/s is {n_hi * speed:g} Hz, above the "
            f"Nyquist rate {fs / 2:g} Hz; the road is band-limited to {n_nyq:g} cycles/m. "
            "Raise fs or lower band[1] to silence this.",
            stacklevel=2,
        )

    length = speed * m / fs
    dn = 1.0 / length
    n_top = min(n_hi, n_nyq)
    k = torch.arange(m // 2 + 1)
    n = k.to(torch.float64) * dn
    # Each bin k carries the PSD integrated over its cell [n_k - dn/2, n_k + dn/2] clipped
    # to the band, so the variance equals the integral of G_d over the band however coarse
    # the grid (sampling G_d at n_k over-weights the steep low end). The DC bin would add a
    # mean and the Nyquist bin of an even m is real-only: both are skipped.
    lo_edge = (n - dn / 2).clamp(min=n_lo)
    hi_edge = (n + dn / 2).clamp(max=n_top)
    in_band = (hi_edge > lo_edge) & (k >= 1) & (2 * k < m)
    if not bool(in_band.any()):
        raise ValueError(
            f"No spatial frequency of the {length:g} m road (resolution {dn:g} cycles/m, up "
            f"to {n_top:g}) lies in band={tuple(band)}; lengthen duration or widen band."
        )
    power = _psd_integral(lo_edge[in_band], hi_edge[in_band], roughness, waviness)
    amp = torch.sqrt(2 * power)
    gen = make_generator(generator, seed)
    phase = torch.rand(
        (batch, int(in_band.sum())), generator=gen, dtype=torch.float64, device=gen.device
    )
    phase = 2 * math.pi * phase.cpu()
    spec = torch.zeros((batch, m // 2 + 1), dtype=torch.complex128)
    # irfft(X)[j] = (2/m) Re(X_k e^{2 pi i k j / m}) per bin, hence the m/2 factor.
    spec[:, in_band] = (m / 2) * amp * torch.exp(1j * phase)
    u = torch.fft.irfft(spec, n=m, dim=-1) * _cosine_taper(m, n_taper)
    return finish(u, dtype, device)
