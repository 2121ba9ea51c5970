"""Reproduction studies, the top layer: one module per reproduced chapter or figure set, each
regenerating its report page and figures from runs, with verdicts computed by code."""
