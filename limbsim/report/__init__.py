"""Self-contained HTML reports of a task or a map: data embedded as JSON, plots drawn in SVG by a
small inline script (no server, no network, no JavaScript library)."""

from limbsim.report.page import ReportInputError
from limbsim.report.report_file import report_html, write_report
from limbsim.report.map_page import map_report_html
from limbsim.report.task_page import task_report_html

__all__ = ["ReportInputError", "map_report_html", "report_html", "task_report_html",
           "write_report"]
