"""The report: ``OUTDIR/report.md`` from the stage files (``millac report``).

:mod:`.document`
    :func:`write_report`: the charge, the bank, the comparison, the periods, the power
    draw and the wall times, in markdown with the figures.
:mod:`.infer`
    The section on an infer output folder.

The report sits above every stage and the inverse: it reads their files (and may import
them); none of them imports the report (docs/architecture.md).
"""

from .document import PAPER_MILL, is_paper_mill, write_report

__all__ = ["PAPER_MILL", "is_paper_mill", "write_report"]
