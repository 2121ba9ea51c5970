"""What every reproduction study shares: its readings ledger, its claims and their verdicts, the
upper-bound and common-window rows, and the table, figure, template and ``--check`` helpers.

A study is a subpackage of :mod:`arm_studies` made of data (``readings.py``: the ledger;
``claims.py``: the claims with their thresholds), code (its runs and figures) and text
(``report.md.j2``, the page's prose, and ``why_it_differs.md`` beside it).
"""
