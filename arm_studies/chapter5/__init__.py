"""Chapter 5 (Sec. 5.3-5.5): sliding-mode control with the gain and slope chosen by a schedule and by NN_p.

``readings.py``: the ledger; ``claims.py``: the claims; ``runs.py``: the runs, the simplified system and
the probes; ``figures.py``; ``report.py`` with ``report.md.j2`` and the hand-written ``why_it_differs.md``;
``study.py``: ``python -m arm_studies.chapter5``.
"""
