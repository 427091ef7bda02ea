"""Measured trials: knee bends (markers or leg extension, force plate, EMG) and leg-press pushes.

The in-memory form every reader returns and every analysis takes. All arrays are SI, on one
strictly increasing time base.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

KINDS = ("concentric", "isometric")


@dataclass
class KneeBendTrial:
    """One knee-bend recording: leg extension X(t) (hip-ankle distance), vertical ground
    reaction force FG(t), raw EMG channels by muscle name, body mass."""
    name: str
    t: np.ndarray               # s
    X: np.ndarray               # m
    FG: np.ndarray              # N
    mass: float                 # kg
    emg: dict[str, np.ndarray] = field(default_factory=dict)   # V, raw
    metadata: dict = field(default_factory=dict)


@dataclass
class LegPressTrial:
    """One leg-press trial: leg extension X(t) and the force at the feet F(t) against a load
    ``load_mass`` on a sledge inclined by ``inclination`` (rad); ``kind`` is "concentric"
    (a maximal push from rest) or "isometric" (X held fixed)."""
    name: str
    t: np.ndarray               # s
    X: np.ndarray               # m
    F: np.ndarray               # N
    load_mass: float            # kg
    inclination: float          # rad
    kind: str                   # "concentric" or "isometric"
    metadata: dict = field(default_factory=dict)
