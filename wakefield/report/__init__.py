"""Report plots of a run folder (``wakefield plot RUN_DIR``)."""

from wakefield.report.plots import make_report

__all__ = ["make_report"]
