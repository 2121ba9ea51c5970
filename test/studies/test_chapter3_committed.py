"""The committed Chapter 3 page and table are those of the committed numbers (docs/chapter3/metrics.json), and
every verdict in them is the claims' verdict on the committed runs: no runs, so it stays in `make test-fast`."""
import json
from pathlib import Path

from arm_studies.chapter3.claims import evaluate_claims, settling_claim
from arm_studies.chapter3.readings import LEDGER
from arm_studies.chapter3.report import report_markdown, table_page
from arm_studies.chapter3.study import COMMAND

DOCS = Path(__file__).resolve().parents[2] / "docs"
RESULT = json.loads((DOCS / "chapter3" / "metrics.json").read_text())


def test_the_committed_page_and_table_are_rendered_from_the_committed_numbers():
    assert report_markdown(RESULT, "chapter3", LEDGER) == (DOCS / "chapter3_report.md").read_text()
    assert table_page(RESULT["runs"], LEDGER, COMMAND) == (DOCS / "chapter3" / "table.md").read_text()


def test_the_committed_verdicts_are_the_claims_of_the_committed_runs():
    assert RESULT["claims"] == evaluate_claims(RESULT["runs"])
    for reading in RESULT["readings"].values():
        assert reading["claims"] == evaluate_claims(reading["runs"])
        assert reading["settling"] == settling_claim(reading["runs"])
