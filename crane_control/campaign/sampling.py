"""Uncertainty design of a campaign: factor ranges, the seeded Latin hypercube, one sample's scenario."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import qmc

from ..references import PositionReference, RopeProfile, TransferReference
from ..scenario import Scenario

__all__ = ["FACTORS", "FACTOR_COLUMNS", "UncertaintyRanges", "latin_hypercube", "sample_scenario",
           "check_sample_count"]

#: The Latin-hypercube dimensions, in this order (``f_s`` is ``f_s_ratio * f_c``).
FACTORS = ("f_c", "f_s_ratio", "f_v", "m_p", "m_t", "l_start", "l_end", "t_start", "duration", "r_final")
#: Factor columns of the sample and result tables (the LHS dimensions plus the derived ``f_s``).
FACTOR_COLUMNS = ("f_s", *FACTORS)

#: Bytes a campaign holds per sample at its peak (the samples with their intermediate arrays and the
#: two table rows of the pair), a generous estimate for :func:`check_sample_count`.
BYTES_PER_SAMPLE = 8 * (4 * len(FACTOR_COLUMNS) + 2 * 40) + 400

_UNITS = {"f_c": "N", "f_s_ratio": "-", "f_v": "N s/m", "m_p": "kg", "m_t": "kg", "l_start": "m",
          "l_end": "m", "t_start": "s", "duration": "s", "r_final": "m"}


def _physical_memory() -> int | None:
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        return None


def check_sample_count(n: Any) -> int:
    """Validate a sample count before anything is allocated; returns it as ``int``.

    Raises
    ------
    ValueError
        ``n`` not an integer >= 1, or a campaign of ``n`` samples would need
        more memory (estimated with :data:`BYTES_PER_SAMPLE`) than the machine has.

    Examples
    --------
    >>> import numpy as np
    >>> from crane_control.campaign import check_sample_count
    >>> check_sample_count(np.int64(200))
    200
    >>> check_sample_count(0)
    Traceback (most recent call last):
        ...
    ValueError: n = 0 must be an integer >= 1
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n = {n!r} must be an integer >= 1")
    memory = _physical_memory()
    need = int(n) * BYTES_PER_SAMPLE
    if memory is not None and need > memory:
        raise ValueError(f"n = {int(n)} samples would need about {need / 2**30:.3g} GiB for the samples and the "
                         f"table, more than this machine's {memory / 2**30:.3g} GiB; valid: n <= "
                         f"{memory // BYTES_PER_SAMPLE}")
    return int(n)


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"UncertaintyRanges.{name} = {value!r} must be a (low, high) pair of numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ValueError(f"UncertaintyRanges.{name} = ({lo!r}, {hi!r}) must be finite")
    if lo > hi:
        raise ValueError(f"UncertaintyRanges.{name} = ({lo!r}, {hi!r}) has low > high; give (low, high) "
                         "with low <= high")
    return lo, hi


@dataclass(frozen=True)
class UncertaintyRanges:
    """Ranges ``(low, high)`` of the uncertain factors of a campaign, around the paper's values.

    Every factor is drawn uniformly within its range (stratified by the
    Latin hypercube); ``low == high`` fixes a factor.

    Attributes
    ----------
    f_c : (float, float)
        Coulomb friction [N]; default (1.5, 3.0) around the paper's 2.2 N.
    f_s_ratio : (float, float)
        Static over Coulomb friction, ``f_s = f_s_ratio * f_c`` [-]; default
        (1.0, 1.3) around the paper's 2.3/2.2.  ``low >= 1`` so that
        ``f_s >= f_c`` always.
    f_v : (float, float)
        Viscous friction [N s/m]; default (3, 10) around the paper's 6.2.
    m_p : (float, float)
        Load mass [kg]; default (0.3, 0.8) around 0.5 kg.
    m_t : (float, float)
        Trolley mass [kg]; default (0.8, 1.3) around 1.0 kg.
    l_start, l_end : (float, float)
        Rope length before and after hoisting [m]; defaults (0.45, 0.65) and
        (0.15, 0.35) around the default profile 0.6 -> 0.2 m.  Both must lie
        inside ``l_range`` shrunk by ``l_margin`` on each side.
    t_start : (float, float)
        Start of the hoisting ramp [s]; default (0, 1), ``low >= 0``.
    duration : (float, float)
        Length of the hoisting ramp [s]; default (1, 3), ``low > 0``.
    r_final : (float, float)
        Target load position [m]; default (0.3, 0.8) around 0.6 m.
    l_range : (float, float)
        The design polytope of the rope length [m] (the scenario's, (0.1, 0.7)).
    l_margin : float
        Distance the rope ranges keep from the polytope's faces [m]
        (default 0.02), so that the servo's small rope-tracking error cannot
        leave the polytope the H∞ certificate covers.

    Raises
    ------
    ValueError
        Naming the factor: a range with ``low > high`` or non-finite ends,
        ``f_s_ratio`` below 1 (``f_s < f_c`` possible), non-positive friction,
        masses or durations, a negative ``t_start``, or rope ranges outside
        the polytope with its margin.

    Examples
    --------
    >>> import crane_control as cc
    >>> ranges = cc.campaign.UncertaintyRanges(m_p=(0.5, 0.5), r_final=(0.6, 0.6))  # fix the load and the target
    >>> low, high = ranges.bounds()
    >>> ranges.m_p, ranges.f_c
    ((0.5, 0.5), (1.5, 3.0))
    >>> cc.campaign.UncertaintyRanges(f_s_ratio=(0.9, 1.2))
    Traceback (most recent call last):
        ...
    ValueError: UncertaintyRanges.f_s_ratio = (0.9, 1.2): a ratio below 1 makes f_s < f_c possible; ...
    """

    f_c: tuple[float, float] = (1.5, 3.0)
    f_s_ratio: tuple[float, float] = (1.0, 1.3)
    f_v: tuple[float, float] = (3.0, 10.0)
    m_p: tuple[float, float] = (0.3, 0.8)
    m_t: tuple[float, float] = (0.8, 1.3)
    l_start: tuple[float, float] = (0.45, 0.65)
    l_end: tuple[float, float] = (0.15, 0.35)
    t_start: tuple[float, float] = (0.0, 1.0)
    duration: tuple[float, float] = (1.0, 3.0)
    r_final: tuple[float, float] = (0.3, 0.8)
    l_range: tuple[float, float] = (0.1, 0.7)
    l_margin: float = 0.02

    def __post_init__(self) -> None:
        for name in FACTORS:
            object.__setattr__(self, name, _pair(name, getattr(self, name)))
        lr = _pair("l_range", self.l_range)
        if not lr[0] > 0 or not lr[0] < lr[1]:
            raise ValueError(f"UncertaintyRanges.l_range = {lr!r} must be (l_min, l_max) with 0 < l_min < l_max")
        object.__setattr__(self, "l_range", lr)
        if not (math.isfinite(self.l_margin) and self.l_margin >= 0):
            raise ValueError(f"UncertaintyRanges.l_margin = {self.l_margin!r} m must be finite and >= 0")
        object.__setattr__(self, "l_margin", float(self.l_margin))
        if self.f_s_ratio[0] < 1.0:
            raise ValueError(
                f"UncertaintyRanges.f_s_ratio = {self.f_s_ratio!r}: a ratio below 1 makes f_s < f_c possible; "
                "the static friction must be >= the Coulomb friction, so use low >= 1.0"
            )
        for name in ("f_c", "m_p", "m_t", "duration"):
            lo = getattr(self, name)[0]
            if lo <= 0:
                raise ValueError(f"UncertaintyRanges.{name} = {getattr(self, name)!r} [{_UNITS[name]}]: "
                                 "the low end must be > 0")
        if self.f_v[0] < 0:
            raise ValueError(f"UncertaintyRanges.f_v = {self.f_v!r} N s/m: the low end must be >= 0")
        if self.t_start[0] < 0:
            raise ValueError(f"UncertaintyRanges.t_start = {self.t_start!r} s: the low end must be >= 0")
        self.check_polytope(self.l_range)

    def check_polytope(self, l_range: Sequence[float]) -> None:
        """Raise ``ValueError`` unless both rope ranges lie in ``l_range`` shrunk by ``l_margin``."""
        lo, hi = float(l_range[0]) + self.l_margin, float(l_range[1]) - self.l_margin
        for name in ("l_start", "l_end"):
            a, b = getattr(self, name)
            if a < lo - 1e-12 or b > hi + 1e-12:
                raise ValueError(
                    f"UncertaintyRanges.{name} = ({a!r}, {b!r}) m leaves the design polytope "
                    f"l_range = ({l_range[0]:g}, {l_range[1]:g}) m with margin {self.l_margin:g} m; "
                    f"valid: within [{lo:g}, {hi:g}] m"
                )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds in the order of :data:`FACTORS`."""
        return (np.array([getattr(self, f)[0] for f in FACTORS]),
                np.array([getattr(self, f)[1] for f in FACTORS]))

    def as_dict(self) -> dict[str, Any]:
        """Plain data (for the checkpoint manifest and reports)."""
        return {f.name: (list(v) if isinstance(v, tuple) else v)
                for f in dataclasses.fields(self) for v in [getattr(self, f.name)]}


def latin_hypercube(n: int, seed: int, ranges: UncertaintyRanges | None = None) -> pd.DataFrame:
    """Seeded Latin-hypercube samples of the uncertain factors.

    Parameters
    ----------
    n : int
        Number of samples (>= 1).
    seed : int
        Seed of :class:`scipy.stats.qmc.LatinHypercube`; the same seed and
        ``n`` give the same samples.
    ranges : UncertaintyRanges, optional
        Default :class:`UncertaintyRanges`.

    Returns
    -------
    pandas.DataFrame
        One row per sample: ``sample`` (0..n-1) and :data:`FACTOR_COLUMNS`
        (``f_s = f_s_ratio * f_c``).

    Notes
    -----
    Latin hypercube sampling (McKay, Beckman and Conover, 1979): each
    factor's range is cut into ``n`` equal strata and every stratum holds
    exactly one sample; the strata are paired at random across factors.
    Points are scrambled inside their strata (scipy's default).

    Examples
    --------
    >>> import numpy as np
    >>> import crane_control as cc
    >>> samples = cc.campaign.latin_hypercube(8, seed=0)
    >>> samples.shape, list(samples.columns[:4])
    ((8, 12), ['sample', 'f_s', 'f_c', 'f_s_ratio'])

    Each of the 8 strata of every factor's range holds exactly one sample,
    and the seed fixes them:

    >>> low, high = cc.campaign.UncertaintyRanges().m_p
    >>> np.sort(np.floor(8 * (samples["m_p"] - low) / (high - low))).astype(int).tolist()
    [0, 1, 2, 3, 4, 5, 6, 7]
    >>> samples.equals(cc.campaign.latin_hypercube(8, seed=0))
    True
    """
    n = check_sample_count(n)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r} must be an integer >= 0")
    ranges = ranges if ranges is not None else UncertaintyRanges()
    unit = qmc.LatinHypercube(d=len(FACTORS), rng=np.random.default_rng(int(seed))).random(int(n))
    lo, hi = ranges.bounds()
    values = lo + unit * (hi - lo)
    df = pd.DataFrame(values, columns=list(FACTORS))
    df.insert(0, "f_s", df["f_s_ratio"] * df["f_c"])
    df.insert(0, "sample", np.arange(int(n), dtype=np.int64))
    return df


def sample_scenario(base: Scenario, sample: dict[str, Any] | pd.Series, design: str = "nominal") -> Scenario:
    """The scenario of one sample: the sampled crane, friction, rope profile and target.

    Parameters
    ----------
    base : Scenario
        Everything that is not sampled (other crane fields, polytope,
        designs' options, solver settings, ``on_polytope_exit``).  The
        sampled ``r_final`` replaces eq. (29)'s target (its rate kept) or a
        :class:`~crane_control.TransferReference`'s distance (its duration
        and start kept: the sample is then not re-planned against the drive).
    sample : mapping
        Values of :data:`FACTOR_COLUMNS` (``f_s`` is used as given).
    design : {"nominal", "per_sample"}
        ``"nominal"``: the controllers are designed for ``base.nominal_crane``
        (one design for the whole campaign, the robustness question);
        ``"per_sample"``: for the sampled crane.

    Raises
    ------
    ValueError
        An invalid realisation (e.g. a rope outside the polytope) or design option.

    Examples
    --------
    >>> import crane_control as cc
    >>> base = cc.paper_scenario()
    >>> sample = cc.campaign.latin_hypercube(4, seed=0).iloc[2]
    >>> scenario = cc.campaign.sample_scenario(base, sample)
    >>> bool(scenario.rope.l_end == sample["l_end"]), bool(scenario.r_final == sample["r_final"])
    (True, True)
    >>> scenario.designs() is base.designs()  # every sample runs the nominal crane's designs
    True
    """
    if design not in ("nominal", "per_sample"):
        raise ValueError(f"design = {design!r}; valid: 'nominal', 'per_sample'")
    s = {k: float(sample[k]) for k in ("f_s", "f_c", "f_v", "m_p", "m_t", "l_start", "l_end", "t_start",
                                        "duration", "r_final")}
    crane = base.crane.replace(f_s=s["f_s"], f_c=s["f_c"], f_v=s["f_v"], m_p=s["m_p"], m_t=s["m_t"])
    ref = base.position_reference
    if isinstance(ref, TransferReference):
        position = dataclasses.replace(ref, distance=s["r_final"])
    else:
        position = PositionReference(s["r_final"], ref.rate)
    return base.replace(
        crane=crane,
        design_crane=base.nominal_crane if design == "nominal" else None,
        rope=RopeProfile(s["l_start"], s["l_end"], s["t_start"], s["duration"]),
        position_reference=position,
    )

