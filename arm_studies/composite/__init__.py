"""The composite task of Sec. 3.5.4 (Figs. 3.19-3.21): switched against fixed control, the rule base against
the NN classifier.

``readings.py``: the ledger; ``claims.py``: the claims; ``runs.py``: the runs; ``probes.py``: the probes
(state classifier, random switching, other classifiers, decision times); ``figures.py``; ``report.py`` with
``report.md.j2`` and the hand-written ``why_*.md``; ``study.py``: ``python -m arm_studies.composite``.
"""
