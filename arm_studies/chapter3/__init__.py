"""The Chapter 3 comparison (Sec. 3.3-3.4.1, Figs. 3.5-3.10, Table 3.1): decentralized MRAC against computed
torque and PID.

``readings.py``: the ledger; ``claims.py``: the claims; ``runs.py`` (with ``wrappers.py``): the runs;
``probes.py``: the probes; ``figures.py``; ``report.py`` with ``report.md.j2``, ``table.md.j2``,
``evidence.md.j2`` and the hand-written ``why_it_differs.md`` (numbers from ``explain.py``); ``study.py``:
``python -m arm_studies.chapter3``.
"""
from .readings import MOTOR_MRAC  # noqa: F401 - the composite task runs the DC motor plant with these
