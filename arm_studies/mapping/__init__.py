"""The mapping study of Sec. 3.5.3 (Figs. 3.15-3.16): RLS (3.34)-(3.36) against back-propagation
(3.23) on a 3-layer (2-6-1) and a 4-layer (2-3-3-1) net with the same 25 weights.

``readings.py``: the ledger; ``claims.py``: the claims; ``runs.py``: the runs as data;
``figures.py``; ``report.py`` with ``report.md.j2``, ``table.md.j2`` and ``why_it_differs.md``;
``study.py``: ``python -m arm_studies.mapping``.
"""
