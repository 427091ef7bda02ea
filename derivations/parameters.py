"""The model parameters: names, defaults, units and sources (README: Parameters).

Every parameter is a kernel *input*; nothing here is folded into generated code.
The table is written to ``generated/<variant>.json`` so the runtime can read it
without importing SymPy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

KNEEEXT = "KneeExt-Elastic defaults"  # github.com/haripen/KneeExt (Sust et al. 1997)
ASSUMED = "[A]"  # assumed: no published value found


@dataclass(frozen=True)
class Parameter:
    name: str
    default: float
    unit: str
    description: str
    source: str
    latex: str
    domain: str = "positive"  # "positive" (> 0), "nonnegative" (>= 0) or "real" (coordinates)
    knee_internal: bool = False  # scaled with the knee depth (Model.scaled_to_knee_depth)

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name, **{self.domain: True})


def _muscle(suffix, label, fiso, vmax, pmax, lopt, dlopt, lmin, lmax, flexion_opt,
            source_fv, source_fl):
    s = suffix
    return [
        Parameter(f"fiso_{s}", fiso, "N", f"{label}: maximal isometric force", source_fv,
                  rf"f_{{\mathrm{{iso}},{s}}}"),
        Parameter(f"vmax_{s}", vmax, "m/s", f"{label}: maximal shortening velocity", source_fv,
                  rf"v_{{\max,{s}}}"),
        Parameter(f"pmax_{s}", pmax, "W", f"{label}: maximal power (< fiso·vmax/4)", source_fv,
                  rf"p_{{\max,{s}}}"),
        Parameter(f"fecc_{s}", 1.5, "1", f"{label}: eccentric force asymptote / fiso",
                  "[P] Sect. 3", rf"f_{{\mathrm{{ecc}},{s}}}"),
        Parameter(f"lopt_{s}", lopt, "m", f"{label}: optimal muscle length", source_fl,
                  rf"l_{{\mathrm{{opt}},{s}}}"),
        Parameter(f"dlopt_{s}", dlopt, "m", f"{label}: width of the force–length plateau",
                  ASSUMED, rf"\Delta l_{{\mathrm{{opt}},{s}}}"),
        Parameter(f"lmin_{s}", lmin, "m", f"{label}: shortest length producing force",
                  ASSUMED, rf"l_{{\min,{s}}}"),
        Parameter(f"lmax_{s}", lmax, "m", f"{label}: longest length producing force",
                  ASSUMED, rf"l_{{\max,{s}}}"),
        Parameter(f"flexion_opt_{s}", flexion_opt, "rad",
                  f"{label}: knee flexion at which the muscle is at lopt",
                  ASSUMED, rf"\varphi_{{\mathrm{{opt}},{s}}}"),
    ]


BODY = [
    Parameter("m", 75.0, "kg", "body mass carried by the leg", "[A] generic adult", "m"),
    Parameter("g", 9.81, "m/s^2", "gravitational acceleration", "standard gravity", "g"),
]

EXTENSOR = _muscle("e", "extensor", 18000.0, 0.80, 1825.0, 0.09, 0.0108, 0.0396, 0.1404,
                   math.radians(60.0), KNEEEXT, KNEEEXT)
FLEXOR = _muscle("f", "flexor", 6000.0, 1.0, 760.0, 0.10, 0.012, 0.044, 0.156,
                 math.radians(40.0), ASSUMED, ASSUMED)

ANALYSIS = [
    Parameter("stiffness_margin", 100.0, "N/m",
              "required net restoring stiffness −m·a2 of the minimal activations; "
              "0 = Eq. 15–16 exactly", "[A] analysis setting", r"k_{\mathrm{margin}}",
              domain="nonnegative"),
]


def by_name(params):
    return {p.name: p for p in params}
