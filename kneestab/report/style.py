"""The one style of every kneestab figure: palette, sizes, fonts, and the rc context that
applies them while a figure is built and while it is saved.

Choices, and why:

- **Sizes for a journal page.** Figures are drawn at their print size, ``SINGLE`` (3.5 in) or
  ``DOUBLE`` (7.2 in) column wide, with 8 pt text and 7 pt ticks and legends, so nothing has
  to be scaled down (and become unreadable) when a figure goes into a paper; on screen and in
  reports they are PNGs at ``DPI`` = 300.
- **A colour-blind-safe palette.** Okabe & Ito (2008), "Color universal design": eight colours
  that stay distinct under the common colour-vision deficiencies and in greyscale by
  lightness. The meaning of a colour is fixed across figures (``EXTENSOR``, ``FLEXOR``,
  ``UNSTABLE``, ...), so a reader learns it once. Yellow, too light on white for a thin line,
  comes last in the cycle.
- **Nothing clipped.** Every figure uses constrained layout (``figures.subplots``), which makes
  room for titles, suptitles, labels and legends placed "outside"; legends go outside the data
  (``figure_legend``), so they never cover a curve.
- **Styled at build time.** matplotlib reads most rc parameters when an artist is created, so
  the style is an ``rc_context`` around the whole figure function (the ``styled`` decorator),
  not a global ``rcParams.update`` that would change a user's own figures. Tick labels are
  created lazily at draw time, so ``styled`` also fixes their size on every axes: a figure
  shown later in a notebook looks like the saved one.
- **Reproducible files.** ``savefig`` stamps SVG and PDF with the date, and SVG ids are random
  unless salted; ``SAVE_METADATA`` drops the dates and ``RC`` fixes the salt, so the same
  figure saved twice gives the same bytes (committed figures do not change without cause).
"""
from __future__ import annotations

import functools

import matplotlib as mpl
from cycler import cycler

#: Okabe & Ito's colour-blind-safe palette
OKABE_ITO = {"black": "#000000", "orange": "#E69F00", "sky blue": "#56B4E9",
             "bluish green": "#009E73", "yellow": "#F0E442", "blue": "#0072B2",
             "vermillion": "#D55E00", "reddish purple": "#CC79A7"}
#: the order in which lines take the colours (yellow last: too light for a thin line)
CYCLE = [OKABE_ITO[c] for c in ("blue", "vermillion", "bluish green", "orange",
                                "reddish purple", "sky blue", "black", "yellow")]
#: fixed meanings
EXTENSOR = OKABE_ITO["blue"]
FLEXOR = OKABE_ITO["orange"]
UNSTABLE = OKABE_ITO["vermillion"]     # shaded spans: unstable (Eq. 13 violated)
INFEASIBLE = "0.55"                    # shaded spans: an activation outside [0, 1]
STABLE = OKABE_ITO["bluish green"]     # admissible regions, stable ranges
MEASURED = "0.55"
SPAN_ALPHA = 0.18

#: figure widths (in): one journal column, two columns
SINGLE = 3.5
DOUBLE = 7.2
#: font sizes (pt) at print size
FONT_SIZE = 8
SMALL = 7
#: resolution of PNG figures in reports
DPI = 300

RC = {
    "font.size": FONT_SIZE,
    "axes.titlesize": FONT_SIZE,
    "axes.labelsize": FONT_SIZE,
    "figure.titlesize": FONT_SIZE + 1,
    "figure.labelsize": FONT_SIZE,
    "xtick.labelsize": SMALL,
    "ytick.labelsize": SMALL,
    "legend.fontsize": SMALL,
    "legend.title_fontsize": SMALL,
    "legend.frameon": False,
    "axes.prop_cycle": cycler(color=CYCLE),
    "axes.linewidth": 0.6,
    "axes.titlepad": 4.0,
    "lines.linewidth": 1.1,
    "lines.markersize": 4,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 3,
    "ytick.major.size": 3,
    "grid.linewidth": 0.4,
    "grid.alpha": 0.4,
    "image.cmap": "viridis",           # perceptually uniform and colour-blind safe
    "figure.dpi": 100,
    "savefig.dpi": DPI,
    "savefig.facecolor": "white",
    "svg.hashsalt": "kneestab",        # deterministic SVG ids
    "pdf.fonttype": 42,                # TrueType: text stays text in the PDF
    "svg.fonttype": "path",
}

#: savefig metadata per format: no creation dates (reproducible files)
SAVE_METADATA = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}


def context():
    """The rc context of kneestab's figures (``with style.context(): ...``)."""
    return mpl.rc_context(RC)


def styled(func):
    """Decorator of a figure function: build the figure inside ``context()`` and fix the tick
    label size on every axes (ticks are made lazily, possibly outside the context)."""
    @functools.wraps(func)
    def build(*args, **kwargs):
        with context():
            fig = func(*args, **kwargs)
            for ax in fig.axes:
                ax.tick_params(which="both", labelsize=SMALL)
        return fig
    return build


def figure_legend(fig, axes=None, *, loc: str = "outside lower center", ncols: int | None = None,
                  **kwargs):
    """One legend for the figure, outside the axes (constrained layout makes room for it):
    the labelled artists of ``axes`` (default: all), each label once. None if nothing is
    labelled."""
    handles, labels = [], []
    for ax in fig.axes if axes is None else axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if not handles:
        return None
    return fig.legend(handles, labels, loc=loc, ncols=ncols or min(len(labels), 4), **kwargs)
