"""The region of stabilising activations at each instant (beyond the paper's minimum).

With the extensor activation eliminated by Eq. 1, Ee(Ef) = (FG + Gf fmf Ef)/(Ge fme), every
condition is linear in Ef:

- 0 <= Ef <= 1 and 0 <= Ee(Ef) <= 1;
- Eq. 14 with the stiffness margin k: Ee S - Ef B <= -k, i.e.
  Ef (Gf fmf S/(Ge fme) - B) <= -k - FG S/(Ge fme).

So the admissible flexor activations form one interval [Ef_low, Ef_high] per instant (empty
where low > high). The minimal solution of Eq. 15-16 is its lower end wherever it exists.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ActivationRegion:
    t: np.ndarray | None
    Ef_low: np.ndarray        # NaN where the region is empty
    Ef_high: np.ndarray
    Ee_low: np.ndarray        # Ee at Ef_low and Ef_high (Eq. 1)
    Ee_high: np.ndarray

    @property
    def exists(self) -> np.ndarray:
        return np.isfinite(self.Ef_low)

    @property
    def width(self) -> np.ndarray:
        """Ef_high - Ef_low (0 where the region is a point or empty)."""
        return np.where(self.exists, self.Ef_high - self.Ef_low, 0.0)


def activation_region(res) -> ActivationRegion:
    """The interval of Ef (with Ee from Eq. 1) that reproduces FG, keeps both activations in
    [0, 1] and satisfies Eq. 14 with the model's stiffness margin, at every sample of ``res``
    (a ``Result``; the activations it was evaluated with do not matter)."""
    k = res.model.params["stiffness_margin"]
    ge, gf, FG = res.Ge * res.fme, res.Gf * res.fmf, res.FG
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        low = np.zeros(len(res))
        high = np.ones(len(res))
        # 0 <= Ee = (FG + gf Ef)/ge <= 1 with ge > 0, gf > 0
        ok = (ge > 0) & (gf > 0)
        low = np.where(ok, np.maximum(low, -FG / gf), low)
        high = np.where(ok, np.minimum(high, (ge - FG) / gf), high)
        # Eq. 14 with margin: c Ef <= d
        c = gf * res.S / ge - res.B
        d = -k - FG * res.S / ge
        high = np.where(c > 0, np.minimum(high, d / c), high)
        low = np.where(c < 0, np.maximum(low, d / c), low)
        # a huge FG overflows d/c to inf or NaN: only NaN needs saying (inf empties the region)
        empty = ~ok | (low > high) | ((c == 0) & (d < 0)) | np.isnan(low) | np.isnan(high)
    low = np.where(empty, np.nan, low)
    high = np.where(empty, np.nan, high)
    return ActivationRegion(res.t, low, high, (FG + gf * low) / ge, (FG + gf * high) / ge)


def region_figure(res, region: ActivationRegion | None = None, title: str | None = None):
    """The admissible Ef interval over the cycle with the minimal solution."""
    from .plots import _pyplot

    region = region or activation_region(res)
    plt = _pyplot()
    t = res.t if res.t is not None else np.arange(len(res))
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    ax.fill_between(t, region.Ef_low, region.Ef_high, where=region.exists, color="tab:green",
                    alpha=0.3, step="mid", label="stabilising Ef (Ee from Eq. 1)")
    ax.plot(t, np.where(res.feasible, res.Ef, np.nan), "k-", lw=1, label="minimal solution")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("t (s)" if res.t is not None else "sample")
    ax.set_ylabel("flexor activation Ef (1)")
    m = res.model
    ax.set_title(title or f"Region of stabilising activations: knee={m.knee}, flexor={m.flexor}, "
                 f"margin {m.params['stiffness_margin']:g} N/m")
    ax.legend(fontsize=8)
    return fig
