"""A priori hyper-parameters: sampling rate and window length before any search.

Every cross-validation step costs a rig run (section 1.5), so dissertation chapter 6
proposes starting values from cheap tests of the rig:

- a displacement step on the road input (section 6.1): the time constant ``T_c`` (first
  time to 63% of the final value) gives ``f_step = 1 / T_c``; the settling times at 95%
  and 99% (section 6.2) hint at a window length;
- the autocorrelation of the responses, ``phi(z, z)`` or ``phi(z^2, z^2)`` (eq. 6.1): the
  lag of its first minimum gives a frequency suggestion (section 6.1);
- the cross-correlation of drive and responses, ``phi(u, z)``: the lag after which it
  stays inside the 95% band ``+-1.96 / sqrt(N)`` gives a window length (section 6.2).

:func:`suggest` turns the correlation tests into the rules of thumb of sections 6.1.3
and 6.2.2: sample at 10x the fastest ``phi(z^2, z^2)`` suggestion and use half the
longest ``phi(u, z)`` suggestion as window length.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import torch
from torch import Tensor

from torchrr._checks import (
    check_choice,
    check_duration,
    check_fs,
    check_int,
    check_positive,
    check_real,
    check_same_dtype_device,
    check_tensor,
)
from torchrr.rig import QuarterCar, QuarterCarParams

__all__ = [
    "StepResponse",
    "PriorReport",
    "step_response_times",
    "correlation",
    "autocorrelation_frequency",
    "correlation_window_length",
    "WINDOW_METHODS",
    "suggest",
    "RULES",
]

#: Fraction of the final value that defines the time constant T_c (section 6.1).
TIME_CONSTANT_LEVEL = 0.63

#: z-value of the two-sided 95% band of a correlation estimate, +-1.96 / sqrt(N) (section 6.2).
CONFIDENCE_Z = 1.96

#: Sampling rate = this factor x the fastest phi(z^2, z^2) suggestion (section 6.1.3).
SAMPLING_FACTOR = 10.0

#: Window length = phi(u, z) suggestion / this inverted ratio r_t (section 6.2.2).
WINDOW_RATIO = 2.0

#: The dissertation's rule of thumb behind each figure of a :class:`PriorReport`.
RULES: dict[str, str] = {
    "sampling_rate": (
        "Section 6.1.3: start at 10x the fastest nonlinear autocorrelation suggestion "
        "f_phi(z^2,z^2); lower it if the cost is too high, raise it if reconstructions are poor."
    ),
    "window_length": (
        "Section 6.2.2: t_phi(u,z) overestimates the window that reaches 1% MFFE; start at "
        "the inverted ratio r_t = 2, i.e. half the longest t_phi(u,z) over sensors (6.2.1)."
    ),
    "autocorrelation": (
        "Section 6.1, eq. 6.1: f = 1/lag of the first minimum of phi(z,z); Table 6.2 finds "
        "1% MFFE at r_f = 3-7 times it for the linear car, 30-40 for the nonlinear one."
    ),
    "squared_autocorrelation": (
        "Section 6.1, eq. 6.1 on z^2: also sees frequencies a nonlinear rig creates; Table 6.2 "
        "finds r_f = 2-4 (linear) and 4-20 (nonlinear), 10 covering most cases."
    ),
    "correlation_window": (
        "Section 6.2: lag after which |phi(u,z)| stays inside the 95% band +-1.96/sqrt(N); "
        "Table 6.4 finds it 1-4 times longer than the window reaching 1% MFFE."
    ),
    "time_constant": (
        "Section 6.1: T_c = first time a displacement step reaches 63% of its final value, "
        "f_step = 1/T_c; Table 6.2 finds r_f = 2-3 on the fastest mass (linear), 5-14 (nonlinear)."
    ),
    "settling": (
        "Section 6.2: last time the step response leaves the 95%/99% band; with the slowest "
        "mass, Table 6.4 finds r_t = 2-4 at 99% for the linear car, 1-6 for the nonlinear one."
    ),
}


# --------------------------------------------------------------------------- helpers


def _as_batched(x: Any, name: str) -> tuple[Tensor, bool]:
    """Accept ``(C, m)`` or ``(B, C, m)``; return ``(B, C, m)`` and whether a batch was added."""
    check_tensor(x, name)
    if x.is_complex():
        raise TypeError(f"{name} must be a real floating tensor, got dtype {x.dtype}.")
    if x.ndim == 2:
        return x[None], True
    if x.ndim == 3:
        return x, False
    raise ValueError(
        f"{name} must be (C, m) or batch-first (B, C, m), got shape {tuple(x.shape)} ({x.ndim}-D)."
    )


def _check_not_constant(x: Tensor, name: str) -> None:
    """Eq. 6.1 divides by the signal's spread: a constant channel has no correlation."""
    centred = x - x.mean(-1, keepdim=True)
    spread = centred.abs().amax(-1)
    # Relative to the signal's size: rounding leaves ~eps * |x| after mean removal.
    scale = x.abs().amax(-1)
    flat = spread <= 64 * torch.finfo(x.dtype).eps * scale
    if bool(flat.any()):
        where = [tuple(i.tolist()) for i in torch.nonzero(flat)][:5]
        raise ValueError(
            f"{name} is constant along time in (batch, channel) {where}: its correlation "
            "(eq. 6.1) is undefined. Drop the channel or excite the rig so that it responds."
        )


def _max_lag_samples(max_lag: float | None, fs: float, m: int, default: int, least: int) -> int:
    """Convert ``max_lag`` (s) to samples and check the record is long enough for it."""
    if max_lag is None:
        lags = default
    else:
        lags = round(check_positive(max_lag, "max_lag") * fs)
    if lags < least:
        raise ValueError(
            f"max_lag covers {lags} sample(s) at fs={fs:g} Hz; at least {least} are needed. "
            "Increase max_lag or fs."
        )
    if lags > m - 1:
        raise ValueError(
            f"The signal is too short for the requested lags: {m} sample(s) "
            f"({m / fs:g} s at fs={fs:g} Hz) give lags up to {m - 1}, but {lags} were requested. "
            "Record a longer signal or lower max_lag."
        )
    return lags


def correlation(x: Tensor, y: Tensor, lags: int | None = None) -> Tensor:
    r"""Normalised correlation :math:`\phi(x, y)` of eq. 6.1, by FFT.

    :math:`\phi(\tau) = \sum_{k=1}^{N-\tau} \tilde x(k) \tilde y(k+\tau) /
    (\lVert\tilde x\rVert \lVert\tilde y\rVert)` with mean-removed :math:`\tilde x,
    \tilde y`, for lags :math:`\tau = 0 \dots` ``lags``: ``y`` lags behind ``x``. The sum has
    ``N - tau`` terms but the norms use all ``N`` samples (the biased estimator), so
    :math:`|\phi| \le 1`.

    Args:
        x: first signal; broadcastable with ``y`` except along time.
        y: second signal, same number of samples ``N`` as ``x``.
        lags: largest lag in samples, ``0 <= lags <= N - 1``; ``None`` means ``N - 1``.

    Returns:
        :math:`\phi` for lags ``0 .. lags``.

    Raises:
        ValueError: on a constant signal (the normalisation is zero), mismatched lengths or
            a ``lags`` the signal cannot provide.

    Shape:
        - ``x``: :math:`(*, N)`, ``y``: :math:`(*, N)` (broadcast over ``*``).
        - Output: :math:`(*, \text{lags} + 1)`.

    Example:
        >>> t = torch.arange(400, dtype=torch.float64)
        >>> phi = correlation(torch.sin(2 * math.pi * t / 100), torch.sin(2 * math.pi * t / 100))
        >>> int(phi[:80].argmin())
        50
    """
    check_tensor(x, "x")
    check_tensor(y, "y")
    check_same_dtype_device(("x", x), ("y", y))
    if x.ndim == 0 or y.ndim == 0 or x.shape[-1] != y.shape[-1]:
        raise ValueError(
            f"x and y need the same number of samples in the last dim, got shapes "
            f"{tuple(x.shape)} and {tuple(y.shape)}."
        )
    n = x.shape[-1]
    if lags is None:
        lags = n - 1
    if isinstance(lags, bool) or not isinstance(lags, int) or not 0 <= lags <= n - 1:
        raise ValueError(
            f"lags must be an integer in [0, N - 1] = [0, {n - 1}] for N={n} samples, got {lags!r}."
        )
    _check_not_constant(x, "x")
    _check_not_constant(y, "y")
    x = x - x.mean(-1, keepdim=True)
    y = y - y.mean(-1, keepdim=True)
    # Zero-pad to >= 2N - 1 so that the circular correlation has no wrap-around.
    nfft = 1 << (2 * n - 1).bit_length()
    spec = torch.fft.rfft(x, nfft).conj() * torch.fft.rfft(y, nfft)
    num = torch.fft.irfft(spec, nfft)[..., : lags + 1]
    den = torch.linalg.vector_norm(x, dim=-1) * torch.linalg.vector_norm(y, dim=-1)
    return num / den[..., None]


# --------------------------------------------------------------------------- step test


@dataclass(frozen=True)
class StepResponse:
    """Figures of one mass's displacement step response (sections 6.1 and 6.2).

    All times are in seconds from the step, linearly interpolated between samples.

    Attributes:
        time_constant: ``T_c``, first time the response reaches 63% of its final value.
        frequency: ``f_step = 1 / T_c`` in Hz (Table 6.2).
        settling_95: last time the response is outside +-5% of its final value (Table 6.4).
        settling_99: last time the response is outside +-1% of its final value (Table 6.4).
    """

    time_constant: float
    frequency: float
    settling_95: float
    settling_99: float

    def to_dict(self) -> dict[str, float]:
        """The fields as a plain ``dict``."""
        return asdict(self)


def _first_crossing(y: Tensor, level: float, fs: float) -> float:
    """First time ``y`` (normalised, from 0) reaches ``level``, interpolated."""
    above = torch.nonzero(y >= level)
    if above.numel() == 0:
        raise ValueError(
            f"The step response never reaches {level:.0%} of its final value; increase duration."
        )
    k = int(above[0])
    if k == 0:
        return 0.0
    frac = (level - float(y[k - 1])) / float(y[k] - y[k - 1])
    return (k - 1 + frac) / fs


def _last_exit(y: Tensor, band: float, fs: float, name: str) -> float:
    """Last time normalised ``y`` is outside ``1 +- band``, interpolated to the band edge."""
    excess = (y - 1.0).abs() - band
    outside = torch.nonzero(excess > 0)
    if outside.numel() == 0:
        return 0.0
    k = int(outside[-1])
    if k == y.shape[-1] - 1:
        raise ValueError(
            f"The {name} response is still outside the +-{band:.0%} band at the end of the "
            f"simulation ({y.shape[-1] / fs:g} s); increase duration."
        )
    frac = float(excess[k]) / float(excess[k] - excess[k + 1])
    return (k + frac) / fs


def step_response_times(
    params: QuarterCarParams | None = None,
    *,
    fs: float,
    amplitude: float = 0.2,
    duration: float = 10.0,
    substeps: int | None = None,
) -> dict[str, StepResponse]:
    """Time constants and settling times of the quarter car's displacement step response.

    The road input steps by ``amplitude`` at ``t = 0`` and the absolute displacements of
    both masses are recorded, as in sections 6.1 and 6.2 (Figs. 6.3 and 6.9).

    Time is measured from the step. :class:`~torchrr.rig.QuarterCar` starts from a zero
    state and reads its drive as piecewise linear between samples, so a drive equal to
    ``amplitude`` at every sample, including ``t = 0``, is an ideal step at ``t = 0``
    rather than a one-sample ramp (which would delay every time by half a sample).
    Crossing times are interpolated linearly between samples, so the figures depend little
    on ``fs`` as long as it resolves the response.

    The final value is the static one, ``amplitude`` for both masses: eqs. 2.1-2.2 have no
    gravity, so at rest the tyre and the suspension spring carry no force (the cubic
    spring of eq. 2.3 has its only real root at zero deflection), whatever ``k_NL``.
    The simulation must last long enough to settle inside the 1% band.

    Args:
        params: the car; Table 2.1 defaults (nonlinear) when ``None``. For the linear car
            use ``QuarterCarParams().linear()``.
        fs: simulation sampling rate in Hz, ``> 0``.
        amplitude: step height in m, nonzero. Only the nonlinear car depends on it. The
            dissertation does not state its step height; the default 0.2 m is inferred:
            with it the nonlinear default car gives the f_step of Table 6.2 (k_R = 80e3)
            and the settling times of Table 6.4 (b_A = 500) to within 0.01 s.
        duration: simulated time in s.
        substeps: RK4 substeps per sample for the nonlinear car; ``None`` uses the rig's
            default.

    Returns:
        ``{"sprung": StepResponse, "unsprung": StepResponse}`` for z_A and z_R.

    Raises:
        ValueError: for ``fs <= 0``, a zero ``amplitude``, or a ``duration`` too short for
            the response to settle.

    Shape:
        - Internally simulates a drive of shape :math:`(1, 1, m)` with
          ``m = round(duration * fs)``.

    Example:
        >>> res = step_response_times(QuarterCarParams().linear(), fs=1000.0, duration=3.0)
        >>> round(res["sprung"].settling_95, 2)
        0.9
    """
    fs = check_fs(fs)
    amplitude = check_real(amplitude, "amplitude")
    if amplitude == 0.0:
        raise ValueError("amplitude must be nonzero: a zero step has no response to time.")
    m = check_duration(duration, fs)
    rig = QuarterCar(params, sensors=("sprung_disp", "unsprung_disp"), fs=fs, substeps=substeps)
    u = torch.full((1, 1, m), amplitude, dtype=torch.float64)
    # Normalised by the static final value, so every level below is a fraction of 1.
    y = rig(u)[0] / amplitude
    out = {}
    for name, row in zip(("sprung", "unsprung"), y, strict=True):
        t_c = _first_crossing(row, TIME_CONSTANT_LEVEL, fs)
        out[name] = StepResponse(
            time_constant=t_c,
            frequency=1.0 / t_c if t_c > 0 else math.inf,
            settling_95=_last_exit(row, 0.05, fs, name),
            settling_99=_last_exit(row, 0.01, fs, name),
        )
    return out


# --------------------------------------------------------------------------- correlation tests


def autocorrelation_frequency(
    z: Tensor, fs: float, *, squared: bool = False, max_lag: float | None = None
) -> Tensor:
    r"""Frequency suggestion from the first minimum of :math:`\phi(z, z)` or :math:`\phi(z^2, z^2)`.

    The lag :math:`\tau_{\min}` of the first local minimum of the autocorrelation (eq. 6.1)
    gives :math:`f = 1 / \tau_{\min}`, the reading behind Table 6.2 (e.g. 25.00 Hz is a
    40 ms lag). For a sinusoid of frequency :math:`f_0` the first minimum is at half the
    period, so the suggestion is :math:`2 f_0`, its Nyquist rate. The lag is resolved to
    one sample, ``1 / fs``.

    With ``squared=True`` the test of section 6.1 for nonlinear rigs is used: the mean is
    removed from ``z`` before squaring, so that an offset does not turn :math:`z^2` into a
    copy of :math:`z`, and eq. 6.1 then removes the mean of :math:`z^2`.

    Args:
        z: responses of a rig test, e.g. to an APRBS.
        fs: sampling rate of ``z`` in Hz, ``> 0``.
        squared: use :math:`\phi(z^2, z^2)` instead of :math:`\phi(z, z)`.
        max_lag: largest lag searched, in s; ``None`` means half the record.

    Returns:
        The frequency suggestion in Hz per channel, in ``z``'s dtype.

    Raises:
        ValueError: for ``fs <= 0``, a constant channel, a record too short for
            ``max_lag``, or a channel whose autocorrelation has no minimum within it.

    Shape:
        - ``z``: :math:`(B, C, m)` or :math:`(C, m)`.
        - Output: :math:`(B, C)` or :math:`(C,)`.

    Example:
        >>> t = torch.arange(1000, dtype=torch.float64) / 100.0
        >>> autocorrelation_frequency(torch.sin(2 * math.pi * 5 * t)[None], 100.0)
        tensor([10.], dtype=torch.float64)
    """
    fs = check_fs(fs)
    z3, added = _as_batched(z, "z")
    m = z3.shape[-1]
    # Three lags (tau - 1, tau, tau + 1) are the least that can show a minimum.
    lags = _max_lag_samples(max_lag, fs, m, default=m // 2, least=2)
    _check_not_constant(z3, "z")
    if squared:
        z3 = (z3 - z3.mean(-1, keepdim=True)) ** 2
    phi = correlation(z3, z3, lags)
    mid = phi[..., 1:-1]
    is_min = (mid < phi[..., :-2]) & (mid <= phi[..., 2:])
    found = is_min.any(-1)
    if not bool(found.all()):
        where = [tuple(i.tolist()) for i in torch.nonzero(~found)][:5]
        raise ValueError(
            f"phi({'z^2, z^2' if squared else 'z, z'}) has no minimum within max_lag = "
            f"{lags / fs:g} s for (batch, channel) {where}: the record is too short for the "
            "lags this response needs. Record a longer signal or raise max_lag."
        )
    tau = is_min.to(torch.int8).argmax(-1) + 1  # first True
    freq = fs / tau.to(z3.dtype)
    return freq[0] if added else freq


#: Choices of ``correlation_window_length(method=...)``.
WINDOW_METHODS = ("white", "bartlett")


def _prewhiten(u: Tensor, z: Tensor, order: int) -> tuple[Tensor, Tensor]:
    """Fit AR(``order``) to each drive by least squares and filter drive and responses with it.

    Returns ``u_w`` of shape ``(B, q, 1, N - order)`` and ``z_w`` of shape
    ``(B, q, o, N - order)``: every response filtered with each drive's whitening filter
    ``e(k) = x(k) - sum_i a_i x(k - i)``, the first ``order`` samples (no full history) dropped.
    """
    uc = u - u.mean(-1, keepdim=True)
    zc = z - z.mean(-1, keepdim=True)
    n = u.shape[-1]
    # past[..., k, i] = uc[k + order - 1 - i], the regressors of target uc[k + order].
    past = uc.unfold(-1, order, 1)[..., : n - order, :].flip(-1)
    target = uc[..., order:, None]
    coef = torch.linalg.lstsq(past, target).solution[..., 0]  # (B, q, order)
    # Whitening FIR [1, -a_1, ..., -a_p] applied as a correlation with the flipped taps.
    taps = torch.cat([-coef.flip(-1), torch.ones_like(coef[..., :1])], -1)  # (B, q, order + 1)
    u_w = (uc.unfold(-1, order + 1, 1) * taps[..., None, :]).sum(-1)[:, :, None, :]
    z_w = torch.einsum("bokp,bqp->bqok", zc.unfold(-1, order + 1, 1), taps)
    return u_w, z_w


def correlation_window_length(
    u: Tensor,
    z: Tensor,
    fs: float,
    *,
    max_lag: float | None = None,
    method: str = "white",
    prewhiten: int = 0,
) -> Tensor:
    r"""Window length suggestion from the input-output correlation :math:`\phi(u, z)`.

    The lag after which :math:`|\phi(u, z)|` (eq. 6.1, ``z`` lagging ``u``) stays inside a
    95% band (section 6.2): one sample past the last lag outside the band. Only causal lags
    (``tau >= 0``) up to ``max_lag`` are searched.

    Two bands are offered:

    - ``method="white"`` (default): the dissertation's pointwise band
      :math:`\pm 1.96/\sqrt{N}` (section 6.2). It is the 95% interval of one lag of the
      biased estimate when the true correlation there is zero and at least one signal is
      white. Two caveats make its figure a property of the record rather than of the rig:
      a coloured drive such as the APRBS widens the spread of :math:`\phi` at every lag
      (Bartlett's formula below), and a pointwise band over thousands of lags is crossed
      by about 5% of the null lags, so the last crossing lands near ``max_lag`` (or near
      ~0.9 N with every lag). On the 26.3 s training APRBS at 350/400 Hz, with every lag,
      this gives 19-24 s for every b_A, linear or nonlinear; with ``max_lag`` = 10 s it
      gives 9.7-10.0 s, also for every b_A. Table 6.4's 9.3-12.4 s, nearly constant over a
      16-fold range of b_A while the settling times change 6-fold, fits this reading.
    - ``method="bartlett"``: a band valid for coloured signals and for the "stays inside
      after" rule. The spread of the biased estimate at lag :math:`\tau` is Bartlett's
      :math:`\sigma^2(\tau) = (1 - \tau/N)\,N^{-1} \sum_{|k| \le L} \rho_u(k)\rho_z(k)`
      (sum floored at 1, autocorrelations :math:`\rho` from the record, ``L`` the largest
      lag searched), and the level is simultaneous over the ``L + 1`` lags searched
      (Sidak: :math:`z = \Phi^{-1}(1 - (1 - 0.95^{1/(L+1)})/2)`, e.g. 4.3 for 10^4 lags),
      so that with no correlation beyond some lag the answer exceeds it with 5%
      probability only. For white drives it reduces to :math:`z/\sqrt{N}` with the taper.

    ``prewhiten = p > 0`` first fits an AR(p) model to each drive by least squares and
    filters the drive and every response with its whitening filter (the standard
    system-identification practice, which makes :math:`\phi(u_w, z_w)` proportional to the
    impulse response). It whitens Gaussian-like coloured drives well; an APRBS is not an
    AR process: whitened, it becomes a sparse pulse train at the hold-time grid, whose
    autocorrelation keeps spikes of size ~1/sqrt(number of steps) at multiples of the hold
    time, so neither band is then exact.

    Args:
        u: drives of a rig test, e.g. an APRBS.
        z: the rig's responses to ``u``, same batch and samples.
        fs: sampling rate in Hz, ``> 0``.
        max_lag: largest lag searched, in s; ``None`` means every lag, ``(N - 1) / fs``
            (after prewhitening, ``N`` counts the samples left).
        method: the band, one of ``"white"`` (default) or ``"bartlett"``.
        prewhiten: order of the AR whitening filter fitted to ``u``; 0 (default) uses the
            signals as recorded.

    Returns:
        The window length in s for each (drive, sensor) pair, in ``z``'s dtype.

    Raises:
        ValueError: for ``fs <= 0``, mismatched shapes, a constant channel, an unknown
            ``method``, a negative ``prewhiten`` or one the record is too short for, or a
            record whose correlation is still outside the band at ``max_lag``.

    Shape:
        - ``u``: :math:`(B, q, N)` or :math:`(q, N)`; ``z``: :math:`(B, o, N)` or :math:`(o, N)`.
        - Output: :math:`(B, q, o)` or :math:`(q, o)`.

    Example:
        >>> g = torch.Generator().manual_seed(0)
        >>> u = torch.randn(1, 4000, dtype=torch.float64, generator=g)
        >>> z = torch.nn.functional.conv1d(u[None], torch.ones(1, 1, 25, dtype=u.dtype))[0]
        >>> z = torch.nn.functional.pad(z, (24, 0))  # z(k) = u(k - 24) + ... + u(k)
        >>> correlation_window_length(u, z, 100.0, method="bartlett")
        tensor([[0.2500]], dtype=torch.float64)
    """
    fs = check_fs(fs)
    method = check_choice(method, "method", WINDOW_METHODS)
    order = check_int(prewhiten, "prewhiten", minimum=0)
    u3, added_u = _as_batched(u, "u")
    z3, added_z = _as_batched(z, "z")
    check_same_dtype_device(("u", u3), ("z", z3))
    if added_u != added_z or u3.shape[0] != z3.shape[0] or u3.shape[-1] != z3.shape[-1]:
        raise ValueError(
            f"u and z need the same batch and sample count, got shapes {tuple(u.shape)} and "
            f"{tuple(z.shape)}."
        )
    _check_not_constant(u3, "u")
    _check_not_constant(z3, "z")
    if order > 0:
        if 4 * order > u3.shape[-1]:
            raise ValueError(
                f"prewhiten={order} needs a record of at least {4 * order} samples to fit the "
                f"AR model, got {u3.shape[-1]}. Lower prewhiten or record longer."
            )
        uu, zz = _prewhiten(u3, z3, order)  # (B, q, 1, n), (B, q, o, n)
    else:
        uu, zz = u3[:, :, None, :], z3[:, None, :, :]
    n = zz.shape[-1]
    lags = _max_lag_samples(max_lag, fs, n, default=n - 1, least=1)
    phi = correlation(uu, zz, lags)  # (B, q, o, lags + 1)
    if method == "white":
        band = torch.full_like(phi[..., :1], CONFIDENCE_Z / math.sqrt(n))
    else:
        rho_u = correlation(uu, uu, lags)[..., 1:]
        rho_z = correlation(zz, zz, lags)[..., 1:]
        spread = (1.0 + 2.0 * (rho_u * rho_z).sum(-1, keepdim=True)).clamp_min(1.0)
        tau = torch.arange(lags + 1, dtype=phi.dtype, device=phi.device)
        # Two-sided Sidak level: 95% for all lags 0..lags together.
        tail = torch.tensor(-math.expm1(math.log(0.95) / (lags + 1)) / 2, dtype=phi.dtype)
        crit = -torch.special.ndtri(tail).item()
        band = crit * torch.sqrt(spread * (1.0 - tau / n) / n)
    outside = phi.abs() > band
    # Index of the last lag outside the band, or -1 when every lag is inside it.
    last = lags - outside.flip(-1).to(torch.int8).argmax(-1)
    last = torch.where(outside.any(-1), last, torch.full_like(last, -1))
    if bool((last == lags).any()) and lags < n - 1:
        raise ValueError(
            f"|phi(u, z)| is still outside the 95% band at max_lag = {lags / fs:g} s; the "
            "record is too short for the requested lags. Raise max_lag or record longer."
        )
    length = (last + 1).to(z3.dtype) / fs
    return length[0] if added_u else length


# --------------------------------------------------------------------------- report


@dataclass
class PriorReport:
    """Starting values for the sampling rate and window length, with their evidence.

    Attributes:
        fs: sampling rate of the test recording in Hz.
        sampling_rate: suggested sampling rate in Hz: 10x the fastest
            ``phi(z^2, z^2)`` suggestion (section 6.1.3).
        window_length: suggested window length in s: half the longest ``phi(u, z)``
            suggestion (section 6.2.2).
        window_samples: ``window_length`` in samples at ``sampling_rate`` (rounded, >= 1).
        autocorrelation: ``f_phi(z,z)`` in Hz per sensor.
        squared_autocorrelation: ``f_phi(z^2,z^2)`` in Hz per sensor.
        correlation_window: ``t_phi(u,z)`` in s per sensor (longest over drives).
        step: optional step-test figures per mass (see :func:`step_response_times`).
        rules: the dissertation's rule of thumb behind each figure.
    """

    fs: float
    sampling_rate: float
    window_length: float
    window_samples: int
    autocorrelation: dict[str, float]
    squared_autocorrelation: dict[str, float]
    correlation_window: dict[str, float]
    step: dict[str, dict[str, float]] | None = None
    rules: dict[str, str] = field(default_factory=lambda: dict(RULES))

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-serialisable ``dict`` of every field."""
        return asdict(self)

    def to_json(self, **kwargs: Any) -> str:
        """The report as JSON; ``kwargs`` go to :func:`json.dumps` (default ``indent=2``)."""
        kwargs.setdefault("indent", 2)
        return json.dumps(self.to_dict(), **kwargs)

    def __str__(self) -> str:
        lines = [
            f"A priori hyper-parameters (test recording at {self.fs:g} Hz)",
            f"  sampling rate : {self.sampling_rate:.4g} Hz",
            f"    {self.rules['sampling_rate']}",
            f"  window length : {self.window_length:.4g} s "
            f"({self.window_samples} samples at {self.sampling_rate:.4g} Hz)",
            f"    {self.rules['window_length']}",
            "  per sensor    : f_phi(z,z) [Hz]  f_phi(z^2,z^2) [Hz]  t_phi(u,z) [s]",
        ]
        for name in self.autocorrelation:
            lines.append(
                f"    {name:<12s}  {self.autocorrelation[name]:14.4g}  "
                f"{self.squared_autocorrelation[name]:19.4g}  "
                f"{self.correlation_window[name]:14.4g}"
            )
        if self.step is not None:
            lines.append("  step test     : T_c [s]  f_step [Hz]  t_95% [s]  t_99% [s]")
            for name, rec in self.step.items():
                lines.append(
                    f"    {name:<12s}  {rec['time_constant']:7.4g}  {rec['frequency']:11.4g}  "
                    f"{rec['settling_95']:9.4g}  {rec['settling_99']:9.4g}"
                )
            lines.append(f"    {self.rules['time_constant']}")
            lines.append(f"    {self.rules['settling']}")
        return "\n".join(lines)


def suggest(
    u: Tensor,
    z: Tensor,
    fs: float,
    *,
    sensors: Sequence[str] | None = None,
    step: Mapping[str, StepResponse] | None = None,
    max_lag: float | None = None,
) -> PriorReport:
    r"""Suggest a sampling rate and a window length from one rig test (chapter 6).

    Runs :func:`autocorrelation_frequency` (linear and squared) and
    :func:`correlation_window_length` on one recording and applies the rules of thumb:

    - sampling rate: 10x the fastest :math:`f_{\phi(z^2, z^2)}` over sensors (section 6.1.3);
    - window length: half the longest :math:`t_{\phi(u, z)}` over sensors and drives, the
      inverted ratio :math:`r_t = 2` of section 6.2.2 (the sensor with the longest
      suggestion decides, section 6.2.1).

    Args:
        u: drive of the test, e.g. an APRBS (Fig. 5.1a).
        z: the rig's responses to ``u``.
        fs: sampling rate of the recording in Hz, ``> 0``.
        sensors: names of the ``o`` response channels; default ``z0, z1, ...``.
        step: optional step-test figures (from :func:`step_response_times`), reported
            alongside; they do not change the suggestions.
        max_lag: largest lag searched by the autocorrelation tests, in s (default half
            the record); the cross-correlation searches every lag.

    Returns:
        A printable, JSON-serialisable :class:`PriorReport`.

    Raises:
        ValueError: for a batch of more than one recording, wrong sensor names, or any
            error of the underlying tests.

    Shape:
        - ``u``: :math:`(q, N)` or :math:`(1, q, N)`; ``z``: :math:`(o, N)` or :math:`(1, o, N)`.
    """
    fs = check_fs(fs)
    u3, _ = _as_batched(u, "u")
    z3, _ = _as_batched(z, "z")
    if u3.shape[0] != 1 or z3.shape[0] != 1:
        raise ValueError(
            f"suggest needs one recording, (C, N) or (1, C, N); got u {tuple(u.shape)} and "
            f"z {tuple(z.shape)}. Call it per recording."
        )
    o = z3.shape[1]
    names = tuple(f"z{i}" for i in range(o)) if sensors is None else tuple(sensors)
    if len(names) != o or not all(isinstance(s, str) for s in names):
        raise ValueError(f"sensors must name the {o} channel(s) of z, got {sensors!r}.")
    f_lin = autocorrelation_frequency(z3[0], fs, max_lag=max_lag)
    f_sq = autocorrelation_frequency(z3[0], fs, squared=True, max_lag=max_lag)
    t_uz = correlation_window_length(u3[0], z3[0], fs).amax(0)  # longest over drives
    sampling_rate = SAMPLING_FACTOR * float(f_sq.max())
    window_length = float(t_uz.max()) / WINDOW_RATIO
    return PriorReport(
        fs=fs,
        sampling_rate=sampling_rate,
        window_length=window_length,
        window_samples=max(1, round(window_length * sampling_rate)),
        autocorrelation=dict(zip(names, f_lin.tolist(), strict=True)),
        squared_autocorrelation=dict(zip(names, f_sq.tolist(), strict=True)),
        correlation_window=dict(zip(names, t_uz.tolist(), strict=True)),
        step=None if step is None else {k: asdict(v) for k, v in step.items()},
    )
