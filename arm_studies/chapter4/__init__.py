"""Chapter 4 (Sec. 4.3-4.4, Examples 4.1-4.5): the dynamical network against the static MLP in
identification and indirect control of single-input plants.

``readings.py``: the ledger; ``claims.py``: the claims; ``inputs.py``: the plants and inputs under
their readings; ``nets.py``: the nets and how a training is measured; ``runs.py`` and ``probes.py``:
the runs, as study runs of the sweep runner; ``figures.py``; ``report.py`` with ``report.md.j2``, the
hand-written ``why_it_differs.md``, ``scan_readings.md`` and ``definitions.md.j2``; ``study.py``:
``python -m arm_studies.chapter4``.
"""
