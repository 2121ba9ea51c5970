"""The arm of Chapter 4 (Sec. 4.5): the decentralized ``dnn`` controller of (4.20)-(4.21) on the
Stanford arm, against the static nets, MRAC and computed torque.

``readings.py``: the ledger; ``claims.py``: the claim; ``runs.py``: the runs and probes;
``figures.py``; ``report.py`` with ``report.md.j2`` and the hand-written ``why_*.md``;
``study.py``: ``python -m arm_studies.chapter4_arm``.
"""
