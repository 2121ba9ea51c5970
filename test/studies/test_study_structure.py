"""The ported studies are data plus templates: a ledger, claims, a template with the prose and the
"why it differs" text beside it; no module over 400 lines, no function over 80."""
from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from arm_studies.common.claims import unknown_thresholds
from arm_studies.common.ledger import Ledger

ROOT = Path(__file__).resolve().parents[2] / "arm_studies"
PORTED = ("mapping", "chapter4_arm", "chapter4", "chapter5", "composite", "chapter3")   # the chapter issues add theirs as they port


@pytest.mark.parametrize("folder", PORTED + ("common",))
def test_no_module_over_400_lines_and_no_function_over_80(folder):
    for path in sorted((ROOT / folder).glob("*.py")):
        text = path.read_text()
        assert text.count("\n") <= 400, path
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                assert node.end_lineno - node.lineno + 1 <= 80, f"{path}:{node.lineno} {node.name}"


@pytest.mark.parametrize("study", PORTED)
def test_a_study_has_its_ledger_its_claims_and_its_texts(study):
    ledger = importlib.import_module(f"arm_studies.{study}.readings").LEDGER
    claims = importlib.import_module(f"arm_studies.{study}.claims").CLAIMS
    assert isinstance(ledger, Ledger) and claims
    assert unknown_thresholds(claims, ledger) == []
    for name in ("report.md.j2", "why_it_differs.md"):
        assert (ROOT / study / name).is_file(), name
    assert all(c.ocr and c.statement for c in claims)
