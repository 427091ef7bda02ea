"""Figures and reports: the only package that imports matplotlib or writes Markdown.

Every figure function returns a ``matplotlib.figure.Figure`` (no pyplot, no backend chosen);
``save_figure`` writes one atomically, ``write_bundle`` a report folder (JSON, Markdown,
figures). One module per pipeline: ``compare`` (+ ``compare_figures``), ``analysis``,
``legpress``, ``sweeps``; ``samples`` writes and reads the per-sample CSV of a ``Result``
(with its units); ``figures`` holds the model's own figures, ``tables`` the
parameter table."""
from kneestab.report.analysis import consistency_figure, emg_figure
from kneestab.report.analysis import write_report as write_analysis_report
from kneestab.report.bundle import write_bundle
from kneestab.report.compare import write_report as write_comparison_report
from kneestab.report.compare_figures import (
    activation_figure,
    eigenvalue_figure,
    multiplier_figure,
    perturbation_figure,
    regions_figure,
    uncertain_sweeps_figure,
)
from kneestab.report.figures import (
    fourbar_figure,
    geometric_functions_figure,
    hinge_knee_figure,
    knee_figure,
    knee_points,
    region_figure,
    save_figure,
    subplots,
    trajectory_figure,
)
from kneestab.report.legpress import legpress_figure
from kneestab.report.legpress import write_report as write_fit_report
from kneestab.report.samples import Samples, read_samples_csv, write_samples_csv
from kneestab.report.sweeps import sweep_map_figure
from kneestab.report.tables import parameter_table

__all__ = ["consistency_figure", "emg_figure", "write_analysis_report", "write_bundle",
           "write_comparison_report", "activation_figure", "eigenvalue_figure",
           "multiplier_figure", "perturbation_figure", "regions_figure",
           "uncertain_sweeps_figure", "fourbar_figure", "geometric_functions_figure",
           "hinge_knee_figure", "knee_figure", "knee_points",
           "region_figure", "save_figure", "subplots", "trajectory_figure", "legpress_figure",
           "write_fit_report", "Samples", "read_samples_csv", "write_samples_csv",
           "sweep_map_figure", "parameter_table"]
