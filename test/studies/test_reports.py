"""arm_studies.reports: every study listed with its command, and only the composite page's wall times
left out of the comparison."""
from __future__ import annotations

from pathlib import Path

from arm_studies import reports

ROOT = Path(__file__).resolve().parents[2]


def test_every_study_page_in_docs_is_regenerated_by_make_reports():
    pages = {p.name for p in (ROOT / "docs").glob("*_report.md")}
    assert pages == {page for _, _, page in reports.STUDIES.values() if page}
    for name in reports.STUDIES:
        cmd = reports.command(name, Path("docs"))
        assert cmd[1:3] == ["-m", reports.STUDIES[name][0]] and "--out" in cmd


def test_the_composite_wall_times_are_masked_and_nothing_else(tmp_path):
    page = tmp_path / "composite_report.md"
    text = ("a 1.0 mm\n\nDecision time per sample (wall time, the replay): 59.1 us.\n\n"
            "## Decision time per sample (wall time: varies)\n\n- rule base: 10.9 us\n\n## Null model\n\nb 2.0\n")
    page.write_text(text)
    masked = reports.comparable(page).decode()
    assert "us" not in masked and "a 1.0 mm" in masked and "## Null model\n\nb 2.0" in masked
    other = tmp_path / "chapter5_report.md"
    other.write_text(text)
    assert reports.comparable(other) == text.encode()
