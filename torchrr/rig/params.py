"""Physical parameters of the quarter car (dissertation Table 2.1)."""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

from torchrr._checks import check_positive

__all__ = ["QuarterCarParams"]


@dataclass(frozen=True)
class QuarterCarParams:
    """Parameters of the two-degree-of-freedom quarter car of eqs. 2.1-2.4.

    Defaults are the values of Table 2.1. SI units throughout.

    Attributes:
        sprung_mass: M_A, body mass in kg (default 70).
        unsprung_mass: M_R, wheel and suspension mass in kg (default 12).
        spring_stiffness: k_A, linear suspension stiffness in N/m (default 1.6e3). Must be
            positive: the linear spring is restorative (section 2, eq. 2.5).
        tyre_stiffness: k_R, tyre stiffness in N/m (default 80e3).
        cubic_stiffness: k_NL, cubic suspension stiffness in N/m^3 of eq. 2.3 (default
            12.8e6). Zero gives the linear car; a negative value (softening spring) is
            allowed but warned about, since the response can diverge.
        damping: b_A, suspension damping in N s/m (default 500). Zero is allowed.

    Example:
        >>> p = QuarterCarParams()
        >>> p.linear().cubic_stiffness
        0.0
        >>> round(p.mismatched(10).sprung_mass, 6)
        63.0
    """

    sprung_mass: float = 70.0
    unsprung_mass: float = 12.0
    spring_stiffness: float = 1.6e3
    tyre_stiffness: float = 80e3
    cubic_stiffness: float = 12.8e6
    damping: float = 500.0

    def __post_init__(self) -> None:
        # Frozen: normalise to float through object.__setattr__.
        for name in ("sprung_mass", "unsprung_mass", "spring_stiffness", "tyre_stiffness"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        object.__setattr__(
            self, "damping", check_positive(self.damping, "damping", allow_zero=True)
        )
        k_nl = self.cubic_stiffness
        if isinstance(k_nl, bool) or not isinstance(k_nl, (int, float)):
            raise TypeError(f"cubic_stiffness must be a real number, got {type(k_nl).__name__}.")
        k_nl = float(k_nl)
        if not math.isfinite(k_nl):
            raise ValueError(f"cubic_stiffness must be finite, got {k_nl}.")
        object.__setattr__(self, "cubic_stiffness", k_nl)
        if k_nl < 0:
            warnings.warn(
                f"cubic_stiffness={k_nl} < 0 gives a softening spring: beyond a spring deflection "
                f"of sqrt(-k_A/k_NL) = {math.sqrt(-self.spring_stiffness / k_nl):.4g} m the "
                "restoring force vanishes and the response can diverge (eq. 2.5).",
                RuntimeWarning,
                stacklevel=3,
            )

    @property
    def is_linear(self) -> bool:
        """True when ``cubic_stiffness == 0``."""
        return self.cubic_stiffness == 0.0

    def linear(self) -> QuarterCarParams:
        """The same car with ``cubic_stiffness = 0`` (the linear quarter car)."""
        return dataclasses.replace(self, cubic_stiffness=0.0)

    def mismatched(self, percent: float) -> QuarterCarParams:
        """A mismatched laboratory car, scaled as in eqs. 7.1-7.5.

        M_A, b_A and k_R shrink by ``percent`` %, M_R and k_A grow by ``percent`` %; k_NL is
        unchanged.

        Args:
            percent: the mismatch m_% in percent, ``0 <= percent < 100``.
        """
        p = check_positive(percent, "percent", allow_zero=True)
        if p >= 100:
            raise ValueError(
                f"percent must be < 100 (eqs. 7.1-7.5 scale masses by 1 - p/100), got {p}."
            )
        f = p / 100.0
        return dataclasses.replace(
            self,
            sprung_mass=self.sprung_mass * (1 - f),  # eq. 7.1
            unsprung_mass=self.unsprung_mass * (1 + f),  # eq. 7.2
            damping=self.damping * (1 - f),  # eq. 7.3
            spring_stiffness=self.spring_stiffness * (1 + f),  # eq. 7.4
            tyre_stiffness=self.tyre_stiffness * (1 - f),  # eq. 7.5
        )
