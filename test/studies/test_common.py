"""arm_studies.common: the ledger, claims and verdict cells, common windows, upper-bound rows,
the table, figure, template and --check helpers."""
from __future__ import annotations

import numpy as np
import pytest

from arm_studies.common import check, claims, figures, ledger, tables, templates, windows


def small_ledger():
    return ledger.Ledger("demo", (
        ledger.text("T", 0.01, "the sampling period   T = 0.01 s", what="control period"),
        ledger.derived("p", 2.0, "(5.10)", "the smallest gain that meets the condition", alternatives=(1.0, 4.0)),
        ledger.assumed("window", (0.2, 2.4), alternatives=((0.5, 2.4),)),
    ))


def test_a_reading_needs_one_of_the_three_sources():
    with pytest.raises(ValueError, match="source"):
        ledger.Reading("x", 1, "because")
    assert small_ledger()["T"].source == 'OCR: "the sampling period T = 0.01 s"'
    assert [r.kind for r in small_ledger().readings] == ["text", "derived", "assumed"]


def test_the_ledger_refuses_a_number_with_no_entry_and_tracks_what_is_read():
    book = small_ledger()
    with pytest.raises(ledger.UnknownReading, match="no reading 'gain'"):
        book.value("gain")
    with book.tracking() as used:
        assert book.value("T") == 0.01
    assert used == {"T"} and book.unused() == ["p", "window"]
    with pytest.raises(ValueError, match="twice"):
        ledger.Ledger("demo", small_ledger().readings + (ledger.assumed("T", 1.0),))


def test_alternatives_one_at_a_time_and_as_a_product():
    book = small_ledger()
    labels = [label for label, _ in book.one_at_a_time()]
    assert labels == ["text reading", "p = 1", "p = 4", "window = (0.5, 2.4)"]
    assert [b.value("p") for _, b in book.one_at_a_time()] == [2.0, 1.0, 4.0, 2.0]
    assert len(book.product(["p", "window"])) == 6
    with pytest.raises(ledger.UnknownReading):
        book.replaced(q=1.0)


def test_the_ledger_table():
    text = small_ledger().markdown()
    assert text.splitlines()[0] == "| reading | what | value | source | alternatives |"
    assert '| `T` | control period | 0.01 | OCR: "the sampling period T = 0.01 s" | - |' in text
    assert "| `window` |  | (0.2, 2.4) | assumed | (0.5, 2.4) |" in text


def closely(measured, th):
    if measured["rms"] <= th["rms_limit"]:
        return "confirmed"
    return "partly" if measured["rms"] <= 2 * th["rms_limit"] else "not confirmed"


CLAIM = claims.Claim("4.5", "the joints closely follow", "the joint outputs closely follow", closely, ("rms_limit",))


def test_a_claim_judges_with_the_thresholds_of_the_ledger():
    book = ledger.Ledger("demo", (ledger.assumed("rms_limit", 1.0, alternatives=(0.5,)),))
    assert CLAIM.judge({"rms": 0.8}, book) == "confirmed"
    assert [CLAIM.judge({"rms": 0.8}, b) for _, b in book.one_at_a_time()] == ["confirmed", "partly"]
    assert claims.unknown_thresholds([CLAIM], book) == []
    assert claims.unknown_thresholds([CLAIM], small_ledger()) == ["4.5: rms_limit"]
    bad = claims.Claim("x", "s", "line", lambda m, t: "maybe")
    with pytest.raises(ValueError, match="maybe"):
        bad.judge({}, book)


def test_the_verdict_cell_gives_the_text_verdict_its_line_and_the_count():
    cell = claims.verdict_cell(CLAIM, "partly", {"text": "partly", "a": "confirmed", "b": "confirmed"})
    assert cell == ('**partly** under the text\'s reading (OCR: "the joint outputs closely follow"); '
                    "confirmed under 2 of 3 readings")
    assert claims.verdict_cell(CLAIM, "confirmed").endswith('follow")')
    assert claims.sensitivity_table({"a": "confirmed"}, {"a": "1 mm"}).splitlines()[-1] == "| a | confirmed | 1 mm |"


def test_a_common_window_is_the_overlap_and_refuses_none():
    assert windows.common_window({"smc": (0.31, 2.4), "pid": (0.12, 2.0)}) == (0.31, 2.0)
    with pytest.raises(ValueError, match="no common window"):
        windows.common_window({"a": (0.0, 1.0), "b": (1.5, 2.0)})
    t = np.arange(0, 1.0001, 0.25)
    assert windows.rms_in(t, [9, 3, 4, 9, 9], (0.25, 0.5)) == pytest.approx(np.sqrt(12.5))
    assert np.isnan(windows.rms_in(t, t, (2.0, 3.0)))
    assert "[0.31, 2] s" in windows.window_note((0.31, 2.0), {"smc": (0.31, 2.4), "pid": (0.12, 2.0)})


def test_upper_bound_rows_follow_their_learned_row_and_none_may_be_missing():
    bounds = {"NN_p": [windows.UpperBound(windows.ORACLE, {"rms": 0.001}),
                       windows.UpperBound(windows.CONVERGED, {"rms": 0.004}, "3000 passes")]}
    rows = windows.upper_bound_rows(["rms", "max"], {"NN_p": {"rms": 0.01, "max": 0.1}}, bounds)
    assert rows == [["NN_p", "learned", "0.01", "0.1"], ["NN_p, upper bound", "oracle", "0.001", "-"],
                    ["NN_p, upper bound", "trained to convergence (3000 passes)", "0.004", "-"]]
    with pytest.raises(ValueError, match="no upper bound for NN_a"):
        windows.upper_bound_rows(["rms"], {"NN_a": {"rms": 1.0}}, bounds)
    with pytest.raises(ValueError):
        windows.UpperBound("guess", {})
    assert windows.diagnosis(False, True).startswith("the training falls short")
    assert windows.diagnosis(False, False).startswith("the method fails")
    assert windows.upper_bound_table(["rms"], {"NN_p": {"rms": 0.01}}, bounds).startswith("| run | kind | rms |")


def test_the_markdown_table():
    assert tables.markdown_table(["a", "b"], [[1, "x"]]) == "| a | b |\n|---|---|\n| 1 | x |"


def figure():
    from matplotlib.figure import Figure
    fig = Figure(figsize=(3, 2))
    fig.subplots().plot([0, 1, 2], [1, 0, 1])
    return fig


@pytest.mark.parametrize("name, kw", [("f.png", {}), ("f.png", {"palette": False}), ("f.svg", {})])
def test_a_figure_saves_to_the_same_bytes_twice(tmp_path, name, kw):
    a = figures.save_figure(figure(), tmp_path / f"a_{name}", **kw)
    b = figures.save_figure(figure(), tmp_path / f"b_{name}", **kw)
    assert a.read_bytes() == b.read_bytes() and a.stat().st_size > 500


def test_templates_refuse_an_undefined_name(tmp_path):
    (tmp_path / "page.md.j2").write_text("# {{ title }}\n{% for x in xs %}\n- {{ x }}\n{% endfor %}\n")
    (tmp_path / "study.py").write_text("")
    assert templates.render(str(tmp_path / "study.py"), "page.md.j2", title="T", xs=[1, 2]) == "# T\n- 1\n- 2\n"
    with pytest.raises(Exception, match="xs"):
        templates.render(str(tmp_path / "study.py"), "page.md.j2", title="T")


def test_check_fresh_compares_every_file_and_the_page(tmp_path, capsys):
    out, page = tmp_path / "out", tmp_path / "page.md"

    def produce(folder, report, rel):
        (folder / "a.txt").write_text("1\n")
        if report is not None:
            report.write_text(f"see {rel}/a.txt\n")

    out.mkdir()
    (out / "a.txt").write_text("1\n")
    page.write_text("see out/a.txt\n")
    assert check.check_fresh("demo", produce, out, page) == 0
    (out / "a.txt").write_text("2\n")
    assert check.check_fresh("demo", produce, out, page) == 1
    assert f"demo: differs from a fresh run: {out / 'a.txt'}" in capsys.readouterr().err
