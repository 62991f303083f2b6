"""Diagnostics stage: plausibility of a spec's numbers, well-posedness of its model at a
configuration, and their report (:func:`check_model` runs them all)."""

from itasc_spec.diagnostics.checks import check_model, check_spec, parse_q
from itasc_spec.diagnostics.findings import Finding, Report, Severity
from itasc_spec.diagnostics.report import format_report, print_findings

__all__ = [
    "Finding",
    "Report",
    "Severity",
    "check_model",
    "check_spec",
    "format_report",
    "parse_q",
    "print_findings",
]
