"""Physical parameters of the laboratory jib crane (paper Table 1).

The paper does not print the values of Table 1.  The defaults below follow
the public Quanser IP02 (trolley) and SRV02 (hoist) data where such a source
exists; the load and trolley masses and the reel radius are assumptions.  The
friction values are those of the paper's section 4.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .equations import pack_parameters

__all__ = ["CraneParameters"]


def _meta(unit: str, source: str, kind: str) -> dict[str, str]:
    return {"unit": unit, "source": source, "kind": kind}


@dataclass(frozen=True)
class CraneParameters:
    """Physical and friction parameters of the jib crane.

    Every field is validated on construction: a non-finite value, a
    non-positive mass, radius, gear ratio, torque constant or inertia, an
    efficiency outside (0, 1], a negative friction coefficient or a static
    friction ``f_s`` below the Coulomb level ``f_c`` raises ``ValueError``
    naming the field and its valid range.

    Parameters
    ----------
    m_p : float
        Load mass [kg].  Assumption (0.5 kg), a small laboratory load.
    m_t : float
        Trolley mass [kg].  Assumption (1.0 kg), IP02 cart with jib carriage.
    g : float
        Gravitational acceleration [m/s^2].
    r_jp, r_r : float
        Radius of the trolley motor pinion (IP02, 6.35e-3 m) and of the
        hoist reel (assumption, 0.01 m) [m].
    K_gj, K_gz : float
        Gearbox ratio of the trolley (IP02, 3.71) and of the hoist (SRV02
        low gear, 14) [-].
    eta_gj, eta_gz : float
        Gearbox efficiency of the trolley (IP02) and of the hoist (SRV02),
        both 0.90 [-].
    eta_mj, eta_mz : float
        Motor efficiency of the trolley (IP02) and of the hoist (SRV02),
        both 0.69 [-].
    K_tj, K_tz : float
        Motor torque constant of the trolley (IP02) and of the hoist (SRV02),
        both 7.68e-3 N m/A.
    J_psi : float
        Trolley motor rotor inertia [kg m^2].  IP02 rotor, 3.90e-7.
    J_phi : float
        Hoist inertia referred to the reel shaft [kg m^2].  SRV02 rotor and
        tachometer through the 14:1 gear, 9.0e-5.
    f_s : float
        Maximum static friction [N].  Paper section 4, 2.3 N.
    f_c : float
        Coulomb friction [N].  Paper section 4, 2.2 N.
    f_v : float
        Viscous friction coefficient [N s/m].  Paper section 4, 6.2 N s/m.

    Notes
    -----
    The derived quantities follow the text under eqs. (1)-(3) of the paper:
    ``m_j = m_p + m_t + J_psi K_gj^2 / r_jp^2``,
    ``k_tj = eta_gj K_gj eta_mj K_tj / r_jp``,
    ``m_l = m_p + J_phi / r_r^2`` and
    ``k_tl = eta_gz K_gz eta_mz K_tz / r_r``.

    Examples
    --------
    >>> p = CraneParameters()
    >>> round(p.m_j, 3), round(p.k_tj, 3)
    (1.633, 2.786)
    >>> heavy = p.replace(m_p=2.0)
    """

    m_p: float = field(default=0.5, metadata=_meta("kg", "assumption", "mass"))
    m_t: float = field(default=1.0, metadata=_meta("kg", "assumption", "mass"))
    g: float = field(default=9.81, metadata=_meta("m/s^2", "standard gravity", "positive"))
    r_jp: float = field(default=6.35e-3, metadata=_meta("m", "IP02 motor pinion", "positive"))
    K_gj: float = field(default=3.71, metadata=_meta("-", "IP02", "positive"))
    eta_gj: float = field(default=0.90, metadata=_meta("-", "IP02", "efficiency"))
    eta_mj: float = field(default=0.69, metadata=_meta("-", "IP02", "efficiency"))
    K_tj: float = field(default=7.68e-3, metadata=_meta("N m/A", "IP02", "positive"))
    J_psi: float = field(default=3.90e-7, metadata=_meta("kg m^2", "IP02 rotor", "positive"))
    r_r: float = field(default=0.01, metadata=_meta("m", "assumption", "positive"))
    K_gz: float = field(default=14.0, metadata=_meta("-", "SRV02 low gear", "positive"))
    eta_gz: float = field(default=0.90, metadata=_meta("-", "SRV02", "efficiency"))
    eta_mz: float = field(default=0.69, metadata=_meta("-", "SRV02", "efficiency"))
    K_tz: float = field(default=7.68e-3, metadata=_meta("N m/A", "SRV02", "positive"))
    J_phi: float = field(
        default=9.0e-5,
        metadata=_meta("kg m^2", "SRV02 rotor and tachometer via 14:1, at the reel", "positive"),
    )
    f_s: float = field(default=2.3, metadata=_meta("N", "paper section 4", "friction"))
    f_c: float = field(default=2.2, metadata=_meta("N", "paper section 4", "friction"))
    f_v: float = field(default=6.2, metadata=_meta("N s/m", "paper section 4", "friction"))

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                raise TypeError(
                    f"CraneParameters.{f.name} must be a real number, got {value!r}"
                )
            value = float(value)
            object.__setattr__(self, f.name, value)
            if not math.isfinite(value):
                raise ValueError(f"CraneParameters.{f.name} must be finite, got {value!r}")
            kind = f.metadata["kind"]
            if kind in ("mass", "positive") and value <= 0.0:
                raise ValueError(
                    f"CraneParameters.{f.name} = {value!r} [{f.metadata['unit']}] is invalid: "
                    "it must be > 0"
                )
            if kind == "efficiency" and not 0.0 < value <= 1.0:
                raise ValueError(
                    f"CraneParameters.{f.name} = {value!r} is invalid: an efficiency must lie in (0, 1]"
                )
            if kind == "friction" and value < 0.0:
                raise ValueError(
                    f"CraneParameters.{f.name} = {value!r} [{f.metadata['unit']}] is invalid: "
                    "friction coefficients must be >= 0"
                )
        self._check_derived()
        if self.f_s < self.f_c:
            raise ValueError(
                f"CraneParameters.f_s = {self.f_s!r} N is below f_c = {self.f_c!r} N: "
                "the static friction must be >= the Coulomb friction"
            )

    _DERIVED_FROM = {
        "m_j": ("m_p", "m_t", "J_psi", "K_gj", "r_jp"),
        "k_tj": ("eta_gj", "K_gj", "eta_mj", "K_tj", "r_jp"),
        "m_l": ("m_p", "J_phi", "r_r"),
        "k_tl": ("eta_gz", "K_gz", "eta_mz", "K_tz", "r_r"),
    }

    def _check_derived(self) -> None:
        # Each field can be valid alone while a derived quantity over- or underflows
        # (r_jp = 1e308 makes J_psi K_gj^2 / r_jp^2 overflow); refuse such a crane here,
        # not deep inside a simulation.
        for name, sources in self._DERIVED_FROM.items():
            try:
                value = getattr(self, name)
            except (OverflowError, ZeroDivisionError):
                value = math.inf
            if not (math.isfinite(value) and value > 0.0):
                given = ", ".join(f"{f}={getattr(self, f)!r}" for f in sources)
                raise ValueError(
                    f"CraneParameters: the derived {name} = {value!r} is not finite and > 0; "
                    f"it is computed from {given}"
                )

    # -- derived quantities -------------------------------------------------
    @property
    def m_j(self) -> float:
        """Trolley-side mass m_p + m_t + J_psi K_gj^2 / r_jp^2 [kg]."""
        return self.m_p + self.m_t + self.J_psi * self.K_gj**2 / self.r_jp**2

    @property
    def k_tj(self) -> float:
        """Trolley force constant eta_gj K_gj eta_mj K_tj / r_jp [N/A]."""
        return self.eta_gj * self.K_gj * self.eta_mj * self.K_tj / self.r_jp

    @property
    def m_l(self) -> float:
        """Hoist-side mass m_p + J_phi / r_r^2 [kg]."""
        return self.m_p + self.J_phi / self.r_r**2

    @property
    def k_tl(self) -> float:
        """Hoist force constant eta_gz K_gz eta_mz K_tz / r_r [N/A]."""
        return self.eta_gz * self.K_gz * self.eta_mz * self.K_tz / self.r_r

    # -- helpers --------------------------------------------------------------
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the fields, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    def replace(self, **changes: Any) -> CraneParameters:
        """Return a validated copy with some fields changed.

        Raises
        ------
        KeyError
            If a key is not a field name; the message lists the valid ones.
        """
        unknown = sorted(set(changes) - set(self.field_names()))
        if unknown:
            raise KeyError(
                f"unknown CraneParameters field(s) {unknown}; valid fields: {list(self.field_names())}"
            )
        return dataclasses.replace(self, **changes)

    def scaled(self, mass: float = 1.0, length: float = 1.0) -> CraneParameters:
        """Return a geometrically scaled crane (masses x ``mass``, lengths x ``length``).

        Inertias scale with ``mass * length**2``; torque constants with
        ``mass * length`` so that the force per ampere scales with ``mass``;
        the friction coefficients with ``mass``.  Useful for checks that the
        equations and the designs carry no hidden units or scales.
        """
        if not (mass > 0 and length > 0 and math.isfinite(mass) and math.isfinite(length)):
            raise ValueError(f"scale factors must be finite and > 0, got mass={mass!r}, length={length!r}")
        return self.replace(
            m_p=self.m_p * mass,
            m_t=self.m_t * mass,
            r_jp=self.r_jp * length,
            r_r=self.r_r * length,
            J_psi=self.J_psi * mass * length**2,
            J_phi=self.J_phi * mass * length**2,
            K_tj=self.K_tj * mass * length,
            K_tz=self.K_tz * mass * length,
            f_s=self.f_s * mass,
            f_c=self.f_c * mass,
            f_v=self.f_v * mass,
        )

    def as_dict(self) -> dict[str, float]:
        """Fields and derived values as a plain dict (for JSON and tables)."""
        d = dataclasses.asdict(self)
        d.update(m_j=self.m_j, k_tj=self.k_tj, m_l=self.m_l, k_tl=self.k_tl)
        return d

    def packed(self) -> np.ndarray:
        """The float64 vector the compiled equations read (see ``equations``)."""
        return pack_parameters(self)
