"""Reproduction studies, the top layer: one module or subpackage per reproduced chapter or figure set,
each regenerating its report page and figures from runs, with verdicts computed by code. What they
share is :mod:`arm_studies.common`; :mod:`arm_studies.reports` runs (or checks) every page."""
