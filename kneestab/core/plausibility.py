"""Is this knee plausible? The knee's kinematics over the bend beside their published bands.

A stability verdict is a verdict on one knee: "stable" means "stable with this knee". This
module is the one home of the bands a knee's kinematics should meet (tier B, cadaver and
in-vivo data) and of the assumption about the extensor's force at the top of the bend
(tier C); tier A, the box of the parameters themselves, is ``core.parameter_space``'s.
``plausibility(model, X)`` (``Model.plausibility``) puts each quantity beside its band:

- tier A: the model's parameters (and the trajectory point, if given) inside the box
  (``parameter_space.outside_box``); for the four-bar knee the ACL and PCL lengths and the
  tibial/femoral link ratio (``ligament_lengths`` against ``DERIVED_BANDS``);
- tier B (:data:`BANDS`): the patellar-tendon to quadriceps force ratio Fpt/Fq
  (``Model.kinematics``' ``patella_force_ratio``) at 10 and 70 deg flexion, the effective
  extensor moment arm (``effective_extensor_moment_arm``: Fpt/Fq x the tendon's arm about
  the ICR) over 10-45 deg (its minimum and maximum in the band) and at 90 deg, the flexor's
  moment arm (``flexor_moment_arm``) over 10-90 deg;
- tier C: the extensor's force-length factor (``evaluate``'s ``fle``) at the top of the bend,
  the trajectory's largest X.

The tiers are cumulative (B = A and the kinematic bands, C = B and the force-length
assumption); :attr:`Plausibility.tier` is the highest one met. The hinge knee's point-patella
pulley has Fpt/Fq = 1 at every angle, so the hinge cannot meet the 70 deg band: that is a
property of the model, reported as such. A flexion outside a variant's valid range gives an
entry that is not met and says why.

Numerics. The quantities are wanted at given flexions (every band's angles on a
:data:`FLEXION_STEP` grid, 10-90 deg) while ``kinematics`` takes X: ``core.flexion`` inverts
the map for all of them at once (one kinematics call for the hinge, three for the four-bar).
With the one ``evaluate`` call for f_l: two kernel calls for the hinge, four for the four-bar.
The extrema over an interval are taken on the grid, an interior one refined on the quartic
through the five samples about it (4e-9 of the value against a hand calculation).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from kneestab._files import jsonable
from kneestab._protocol import Reported
from kneestab._validate import known_name, vector
from kneestab.core import parameter_space as space
from kneestab.core.flexion import FLEXION_STEP, kinematics_at_flexion, shown_degrees
from kneestab.core.parameter_space import DEG
from kneestab.core.trajectories import knee_bend
from kneestab.errors import InputError, RangeError

if TYPE_CHECKING:
    from kneestab.core.model import Model

#: the tiers, lowest first; each includes the ones before it
TIERS = ("A", "B", "C")
TIER_MEANING = {"A": "parameters inside the box", "B": "kinematics inside the bands",
                "C": "extensor force-length factor at the top of the bend"}


@dataclass(frozen=True)
class Spec:
    """A band of tier B or C: ``quantity`` (a ``Model.kinematics`` output, or ``fle`` of
    ``evaluate``) at ``flexion`` (one angle, or an interval whose minimum and maximum must
    both lie in the band; empty: at the top of the bend), ``low``-``high`` in ``unit`` (SI),
    shown in ``shown_unit``."""
    name: str
    what: str
    quantity: str
    flexion: tuple[float, ...]
    low: float
    high: float
    unit: str
    source: str
    tier: str
    shown_unit: str = ""


_ARM = "in vivo 31.5-47.1 mm; knee_params §4.1"
#: tiers B and C: the one home of the kinematic bands and the force-length assumption
#: (docs: PARAMETER_SPACE.md), SI units
BANDS: dict[str, Spec] = {s.name: s for s in [
    Spec("fpt_fq_10", "Fpt/Fq at 10°", "patella_force_ratio", (10 * DEG,), 1.0, 1.3, "1",
         "Buff 1988 cadaver 1.16", "B"),
    Spec("fpt_fq_70", "Fpt/Fq at 70°", "patella_force_ratio", (70 * DEG,), 0.5, 0.85, "1",
         "Buff 1988 cadaver 0.65", "B"),
    Spec("ext_arm_10_45", "effective extensor arm 10-45°", "effective_extensor_moment_arm",
         (10 * DEG, 45 * DEG), 0.030, 0.055, "m", _ARM, "B", "cm"),
    Spec("ext_arm_90", "effective extensor arm at 90°", "effective_extensor_moment_arm",
         (90 * DEG,), 0.015, 0.035, "m", _ARM, "B", "cm"),
    Spec("flexor_arm", "flexor arm 10-90°", "flexor_moment_arm", (10 * DEG, 90 * DEG), 0.02,
         0.05, "m", "gait2392, Visser 1990", "B", "cm"),
    Spec("fl_top", "extensor f_l at the top of the bend", "fle", (), 0.4, math.inf, "1",
         "[A], from the torque-angle shape", "C"),
]}
#: the tier-A quantities derived from the four-bar's parameters (bands:
#: ``parameter_space.DERIVED_BANDS``), with their words and shown units
LIGAMENTS = {"acl_length": ("ACL length", "mm"), "pcl_length": ("PCL length", "mm"),
             "link_ratio": ("tibial/femoral link ratio", "")}
#: the keys of :meth:`Plausibility.values` (SI: ratios 1, arms and lengths m; the four-bar's
#: ligament keys only for knee="mcr"), stable: a parameter study stores them as columns
VALUE_KEYS = ("fpt_fq_10", "fpt_fq_70", "ext_arm_10_45_min", "ext_arm_10_45_max",
              "ext_arm_90", "flexor_arm_min", "flexor_arm_max", "fl_top", "acl_length",
              "pcl_length", "link_ratio")
#: shown units: factor from the SI unit
SHOWN = {"cm": 100.0, "mm": 1000.0, "": 1.0}


@dataclass(frozen=True)
class Band:
    """One quantity beside its band: ``value`` (an interval's ``(min, max)``; NaN where it
    could not be computed, ``note`` says why), ``low``-``high`` (SI ``unit``; ``high`` inf:
    no upper bound), the ``source`` of the band, its ``tier`` and whether it is ``met``."""
    name: str
    what: str
    value: float | tuple[float, float]
    low: float
    high: float
    unit: str
    source: str
    tier: str
    met: bool
    note: str = ""
    shown_unit: str = ""

    @property
    def interval(self) -> bool:
        return isinstance(self.value, tuple)

    def _num(self, x: float, form: str = ".3g") -> str:
        if not math.isfinite(x):
            return "—"
        return format(x * SHOWN[self.shown_unit], form)

    def _unit(self) -> str:
        unit = self.shown_unit or ("" if self.unit == "1" else self.unit)
        return f" {unit}" if unit else ""

    def value_text(self) -> str:
        """The value as shown: "1.12", "4.04-4.37 cm", "—" (not computed); to three
        significant digits, more where a value outside the band would round into it
        ("38.01 mm", band 26-38 mm)."""
        values = self.value if self.interval else (self.value,)
        if not all(math.isfinite(v) for v in values):
            return "—"
        factor = SHOWN[self.shown_unit]
        for digits in range(3, 8):
            texts = [self._num(v, f"#.{digits}g") for v in values]
            shown = [float(t) / factor for t in texts]
            if self.met or not all(self.low <= v <= self.high for v in shown):
                break
        return "-".join(texts) + self._unit()

    def band_text(self) -> str:
        """The band as shown: "1-1.3", "3-5.5 cm", "≥ 0.4"."""
        if self.name == "box":
            return "none outside"
        if not math.isfinite(self.high):
            return f"≥ {self._num(self.low)}{self._unit()}"
        return f"{self._num(self.low)}-{self._num(self.high)}{self._unit()}"

    def __str__(self) -> str:
        """"Fpt/Fq at 70° = 1 (band 0.5-0.85)"; an entry not computed says why."""
        if self.name == "box":
            return self.note or "parameters inside the box"
        if self.value_text() == "—":
            return f"{self.what}: {self.note}"
        return f"{self.what} = {self.value_text()} (band {self.band_text()})"

    def to_dict(self) -> dict:
        """JSON-ready (NaN and an open upper bound as null)."""
        return jsonable({"name": self.name, "what": self.what, "value": self.value,
                         "low": self.low, "high": self.high, "unit": self.unit,
                         "shown_unit": self.shown_unit, "source": self.source,
                         "tier": self.tier, "met": self.met, "note": self.note})

    @classmethod
    def from_dict(cls, d: dict) -> Band:
        """The entry of ``to_dict`` (a report rebuilt from its JSON)."""
        def number(x, missing=math.nan):
            return missing if x is None else float(x)
        value = d["value"]
        value = (tuple(number(v) for v in value) if isinstance(value, list)
                 else number(value))
        return cls(d["name"], d["what"], value, number(d["low"]),
                   number(d["high"], math.inf), d["unit"], d["source"], d["tier"],
                   bool(d["met"]), d["note"], d["shown_unit"])


def _check_tier(tier: str) -> str:
    return known_name(tier, TIERS, "plausibility tier", error=InputError)


class Plausibility(Reported):
    """The knee's kinematic quantities beside their published bands, with a verdict per tier
    (module docstring): ``entries`` (``Band``), ``tier`` ("C", "B", "A" or None: the highest
    met), ``meets(tier)``, ``values()`` the key numbers, ``short()`` the clause a stability
    verdict carries ("with this knee: tier B met")."""

    def __init__(self, knee: str, flexor: str, entries, top: float):
        self.knee, self.flexor = knee, flexor
        self.entries: tuple[Band, ...] = tuple(entries)
        self.top = float(top)    # the trajectory's largest X (m), where fl_top is taken
        met = {t: all(e.met for e in self.entries if e.tier == t) for t in TIERS}
        tier = None
        for t in TIERS:          # cumulative: a tier counts only with the ones below it
            if not met[t]:
                break
            tier = t
        self.tier: str | None = tier
        self._met = met

    def meets(self, tier: str) -> bool:
        """Whether tier ``tier`` ("A", "B", "C") and every tier below it are met."""
        tier = _check_tier(tier)
        return self.tier is not None and TIERS.index(self.tier) >= TIERS.index(tier)

    def entry(self, name: str) -> Band:
        """The entry ``name`` ("fpt_fq_70", "box", "acl_length", ...)."""
        by_name = {e.name: e for e in self.entries}
        return by_name[known_name(name, by_name, "plausibility entry", error=KeyError)]

    def failures(self, tier: str | None = None) -> list[Band]:
        """The entries not met (of ``tier`` only, if given)."""
        if tier is not None:
            tier = _check_tier(tier)
        return [e for e in self.entries if not e.met and tier in (None, e.tier)]

    def values(self) -> dict[str, float]:
        """The key numbers, name -> float (SI; NaN where not computed), :data:`VALUE_KEYS`:
        fpt_fq_10, fpt_fq_70, ext_arm_10_45_min, ext_arm_10_45_max, ext_arm_90,
        flexor_arm_min, flexor_arm_max, fl_top and, for the four-bar knee, acl_length,
        pcl_length, link_ratio."""
        out = {}
        for e in self.entries:
            if e.name == "box":
                continue
            if e.interval:
                out[f"{e.name}_min"], out[f"{e.name}_max"] = map(float, e.value)
            else:
                out[e.name] = float(e.value)
        return {k: out[k] for k in VALUE_KEYS if k in out}

    def _listing(self, items: list[Band], most: int = 2) -> str:
        text = "; ".join(str(e) for e in items[:most])
        return text + (f" (and {len(items) - most} more)" if len(items) > most else "")

    def _verdict(self) -> str:
        if self.tier is None:
            return "parameters outside the box: " + self._listing(self.failures("A"))
        if self.tier == "C":
            return "tier C met"
        above = TIERS[TIERS.index(self.tier) + 1]
        failed = self.failures(above)
        if above == "B":
            return ("tier A met, kinematics outside the bands: " + self._listing(failed))
        return f"tier {self.tier} met ({above} not: {self._listing(failed)})"

    def short(self) -> str:
        """The clause beside a stability verdict: "with this knee: tier B met (C not: ...)",
        "with this knee: tier A met, kinematics outside the bands: Fpt/Fq at 70° = 1 (band
        0.5-0.85); ..." (the first two entries not met, the rest counted)."""
        return f"with this knee: {self._verdict()}"

    __str__ = short

    def summary(self) -> dict:
        """The verdict, the highest tier met, each tier, the key numbers."""
        return {"verdict": self.short(), "tier": self.tier, "knee": self.knee,
                "flexor": self.flexor, "tiers_met": {t: self.meets(t) for t in TIERS},
                "top_of_bend_X_m": self.top, "values": self.values()}

    def to_dict(self) -> dict:
        """The summary and every entry, strict JSON (NaN and an open bound as null)."""
        return jsonable({**self.summary(), "entries": [e.to_dict() for e in self.entries]})

    @classmethod
    def from_dict(cls, d: dict) -> Plausibility:
        """The plausibility of ``to_dict`` (reports are written from their JSON)."""
        return cls(d["knee"], d["flexor"], [Band.from_dict(e) for e in d["entries"]],
                   d["top_of_bend_X_m"])

    def markdown_rows(self) -> list[str]:
        """The table's rows: quantity | value | band | source | tier | met."""
        rows = ["| quantity | value | band | source | tier | met |",
                "|---|---:|---|---|:-:|---|"]
        for e in self.entries:
            met = "yes" if e.met else "no"
            if e.note:
                met += f" ({e.note})"
            what = e.what if e.name != "box" else "parameters inside the box"
            value = e.value_text() if e.name != "box" else f"{int(e.value)} outside"
            rows.append(f"| {what} | {value} | {e.band_text()} | {e.source} | {e.tier} | "
                        f"{met.replace('|', '/')} |")
        return rows

    def to_markdown(self) -> str:
        """The entries as a Markdown table (quantity | value | band | source | tier | met)."""
        return "\n".join(self.markdown_rows())

    def __repr__(self) -> str:
        return f"<Plausibility {self.knee} {self.flexor}: {self._verdict()}>"


def bands_markdown() -> str:
    """The bands of every tier as a Markdown table (tier | quantity | band | source | key of
    ``values()``), from :data:`BANDS` and ``parameter_space`` (the README quotes it)."""
    rows = ["| tier | quantity | band | source | `values()` key |", "|:-:|---|---|---|---|",
            "| A | every parameter (and trajectory coordinate) inside the box | "
            "`parameter_space.BOX` | PARAMETER_SPACE.md | — |"]
    for name, (what, shown) in LIGAMENTS.items():
        low, high, unit, source = space.DERIVED_BANDS[name]
        band = Band(name, what, math.nan, low, high, unit, source, "A", False, "", shown)
        rows.append(f"| A | {what} (four-bar) | {band.band_text()} | {source} | `{name}` |")
    for s in BANDS.values():
        band = Band(s.name, s.what, math.nan, s.low, s.high, s.unit, s.source, s.tier, False,
                    "", s.shown_unit)
        keys = f"`{s.name}_min`, `{s.name}_max`" if len(s.flexion) == 2 else f"`{s.name}`"
        rows.append(f"| {s.tier} | {s.what} | {band.band_text()} | {s.source} | {keys} |")
    return "\n".join(rows)


# --- the computation ---------------------------------------------------------------------------
#: values at s = -2..2 -> the coefficients of the quartic through them (in powers of s)
_QUARTIC = np.linalg.inv(np.vander(np.arange(-2.0, 3.0), 5, increasing=True))


def _extremum(values: np.ndarray, largest: bool) -> float:
    """Minimum or maximum of samples on an equally spaced grid: an interior one refined on
    the quartic through the five samples about it (Newton on its slope from the vertex of the
    parabola through the extremum and its neighbours, kept between those neighbours)."""
    i = int(np.argmax(values) if largest else np.argmin(values))
    best = float(values[i])
    n = values.size
    if not 0 < i < n - 1:
        return best
    a, c = float(values[i - 1]), float(values[i + 1])
    curvature = a - 2 * best + c
    if curvature == 0:
        return best
    vertex = (a - c) / (2 * curvature)                   # in grid steps from i, |.| <= 1/2
    if n < 5:
        refined = best - (a - c) ** 2 / (8 * curvature)
    else:
        j = min(max(i - 2, 0), n - 5)                    # the window j..j+4 holds i +- 1
        c0, c1, c2, c3, c4 = _QUARTIC @ values[j:j + 5]
        x = i - (j + 2) + vertex
        for _ in range(4):
            slope = c1 + x * (2 * c2 + x * (3 * c3 + x * 4 * c4))
            bend = 2 * c2 + x * (6 * c3 + x * 12 * c4)
            if bend == 0:
                break
            x = min(max(x - slope / bend, i - j - 3.0), i - j - 1.0)
        refined = c0 + x * (c1 + x * (c2 + x * (c3 + x * c4)))
    return max(best, refined) if largest else min(best, refined)


def _grid():
    """The target angles (every band's angles and interval ends, FLEXION_STEP apart) and,
    per band, the indices of its angles among them."""
    specs = [s for s in BANDS.values() if s.flexion]
    first = min(min(s.flexion) for s in specs)
    last = max(max(s.flexion) for s in specs)
    grid = first + FLEXION_STEP * np.arange(int(round((last - first) / FLEXION_STEP)) + 1)
    grid[-1] = last
    picks = {}
    for s in specs:
        if len(s.flexion) == 1:
            picks[s.name] = np.array([int(np.argmin(np.abs(grid - s.flexion[0])))])
        else:
            picks[s.name] = np.flatnonzero((grid >= s.flexion[0] - 1e-12)
                                           & (grid <= s.flexion[1] + 1e-12))
        if not np.allclose(grid[picks[s.name][[0, -1]]], [s.flexion[0], s.flexion[-1]],
                           rtol=0, atol=1e-12):
            raise AssertionError(f"band {s.name}: its angles are not on the grid")
    return grid, picks


GRID, _PICKS = _grid()


def _range_note(angles: np.ndarray, knee: str, ends) -> str:
    what = (f"{shown_degrees(angles.min())}-{shown_degrees(angles.max())}" if angles.size > 1
            else shown_degrees(angles[0]))
    where = (f"it starts at {shown_degrees(ends[0])}" if angles.min() < ends[0]
             else f"it ends at {shown_degrees(ends[1])}")
    return f"{what} flexion is outside the {knee} knee's valid range ({where})"


def _kinematic_entries(model: Model) -> list[Band]:
    kin, inside, ends = kinematics_at_flexion(model, GRID)
    everywhere = bool(inside.all())
    index = None if everywhere else np.cumsum(inside) - 1   # grid angle -> row among inside
    out = []
    for name, picked in _PICKS.items():
        s = BANDS[name]
        common = dict(name=s.name, what=s.what, low=s.low, high=s.high, unit=s.unit,
                      source=s.source, tier=s.tier, shown_unit=s.shown_unit)
        interval = len(s.flexion) == 2
        if not everywhere and not inside[picked].all():
            out.append(Band(value=(math.nan, math.nan) if interval else math.nan, met=False,
                            note=_range_note(GRID[picked[~inside[picked]]], model.knee,
                                             ends), **common))
            continue
        values = kin[s.quantity][picked if everywhere else index[picked]]
        if interval:
            value = (_extremum(values, False), _extremum(values, True))
            met = s.low <= value[0] and value[1] <= s.high
        else:
            value = float(values[0])
            met = s.low <= value <= s.high
        out.append(Band(value=value, met=bool(met), **common))
    return out


def _top_entry(model: Model, top: float) -> Band:
    s = BANDS["fl_top"]
    common = dict(name=s.name, what=s.what, low=s.low, high=s.high, unit=s.unit,
                  source=s.source, tier=s.tier, shown_unit=s.shown_unit)
    zero = np.zeros(1)
    try:   # prescribed zero activations: f_l depends on X alone, and nothing is unsolvable
        res = model.evaluate(np.array([top]), zero, zero, Ee=zero, Ef=zero)
    except RangeError as exc:
        return Band(value=math.nan, met=False, note=f"the top of the bend X = {top:.4g} m: "
                    f"{exc}", **common)
    value = float(res.fle[0])
    return Band(value=value, met=bool(s.low <= value <= s.high), **common)


def _box_entries(model: Model, point) -> list[Band]:
    violations = space.outside_box(model, point)
    boxed = [v for v in violations if v.name in space.BOX]
    out = [Band("box", "coordinates outside the box", float(len(boxed)), 0.0, 0.0, "",
                "PARAMETER_SPACE.md (core.parameter_space.BOX)", "A", not boxed,
                "; ".join(str(v) for v in boxed))]
    if model.knee == "mcr":
        for name, value in space.ligament_lengths(model.params).items():
            low, high, unit, source = space.DERIVED_BANDS[name]
            what, shown = LIGAMENTS[name]
            out.append(Band(name, what, float(value), low, high, unit, source, "A",
                            bool(low <= value <= high), shown_unit=shown))
    return out


@functools.cache
def _default_top() -> np.ndarray:
    """The top of the default ``knee_bend()`` (its largest X), as an array."""
    return np.array([knee_bend()[1].max()])


def plausibility(model: Model, X=None, point: dict | None = None) -> Plausibility:
    """The plausibility of ``model``'s knee over a bend (module docstring): ``X`` the
    trajectory's leg extensions (m; only its largest value, the top of the bend, is used,
    for tier C), by default the knee bend of ``point`` (``parameter_space.knee_bend_of``,
    with the model's lo, lu) if it has trajectory coordinates, else the default
    ``knee_bend()``. ``point``: coordinates of the parameter space, for tier A (a model
    without one is checked on its parameters alone)."""
    point = dict(point or {})
    space.check_point(point)
    if X is None:
        if any(space.BOX[n].kind == "trajectory" for n in point):
            lengths = {n: float(model.params[n]) for n in ("lo", "lu")}
            X = space.knee_bend_of({**lengths, **point}, 2)[1]   # samples: bottom, top
        else:
            X = _default_top()
    top = float(vector("X", X).max())
    entries = [*_box_entries(model, point), *_kinematic_entries(model), _top_entry(model, top)]
    return Plausibility(model.knee, model.flexor, entries, top)


#: the flexor muscle's parameters (and the geometric flexor's hip arm ratio, the margin):
#: they move neither the knee's kinematics nor the extensor's force-length factor
_FLEXOR_ONLY = ("fiso_f", "vmax_f", "pmax_f", "fecc_f", "lopt_f", "dlopt_f", "lmin_f",
                "lmax_f", "flexion_opt_f", "hip_knee_ratio", "stiffness_margin")


def for_other_flexor(known: Plausibility, known_model: Model, model: Model,
                     point: dict | None = None) -> Plausibility:
    """``model``'s plausibility from ``known`` (``known_model``'s, on the same bend) when
    the two differ only in the flexor (variant and muscle): the kinematic and top-of-bend
    entries are the same quantities of the same knee, so only the box (tier A) is checked
    again. Otherwise, and for another knee, computed afresh. A parameter-space study asks
    this of the mono and bi variants of each set: half the kinematics calls."""
    same = (known_model.knee == model.knee and all(
        known_model.params[n] == v for n, v in model.params.items()
        if n not in _FLEXOR_ONLY and n in known_model.params))
    if not same:
        return plausibility(model, np.array([known.top]), point)
    point = dict(point or {})
    space.check_point(point)
    kept = [e for e in known.entries if e.tier != "A"]   # tier A: the box's entries only
    return Plausibility(model.knee, model.flexor, [*_box_entries(model, point), *kept],
                        known.top)
