"""The Chapter 3 comparison command: files, table = metrics, determinism, and the claim evaluators."""
import json
import math
import re

import pytest

from arm_studies.chapter3 import explain, runs as chapter3_runs
from arm_studies.chapter3.claims import (CLAIMS, CONFIRMED, NOT_CONFIRMED, NOT_EVALUATED, PARTLY, claim_a, claim_b,
                                         claim_c, claim_d, evaluate_claims, index, verdict)
from arm_studies.chapter3.probes import event_time, zoom_interval
from arm_studies.chapter3.readings import LEDGER
from arm_studies.chapter3.report import table_markdown
from arm_studies.chapter3.study import COMMAND, main
from arm_studies.common.claims import unknown_thresholds
from nn_controllers.mrac import DC_MOTOR_SETTINGS
from stanford_arm_sim.scenario import load_scenario

pytestmark = pytest.mark.slow   # regenerates Chapter 3 runs (`make test-fast` leaves it out)

SCENARIOS = ("step", "effective_inertia", "power_failure")   # effective_inertia: (d)'s motion, without an event
CONTROLLERS = ("computed_torque", "mrac1", "mrac2", "mrac3")   # all three: claim (d) orders them
DURATION = "1.0"  # long enough for the step (0.4 s) and the power failure (0.8 s)
ADAPTIVE = LEDGER.value("adaptive")


def _args(out, report):
    return ["--out", str(out), "--report", str(report), "--scenario", *SCENARIOS,
            "--controller", *CONTROLLERS, "--duration", DURATION, "--quiet"]


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """The shortened configuration, generated once (reading the ledger); ``[0]`` as the tests index it."""
    root = tmp_path_factory.mktemp("first")
    with LEDGER.tracking() as used:
        code = main(_args(root / "chapter3", root / "report.md"))
    return [(code, root, set(used))]


@pytest.fixture(scope="module")
def fresh_check(generated):
    """``--check`` on the generated files before any test edits them: a second, independent run of the same
    configuration compared byte for byte with every file of the first (table, metrics, figures, page)."""
    _, root, _ = generated[0]
    return main(_args(root / "chapter3", root / "report.md") + ["--check"])


def test_files_exist(generated):
    code, root, _ = generated[0]
    assert code == 0
    out = root / "chapter3"
    for name in ("table.md", "metrics.json", "report.md"):
        path = root / name if name == "report.md" else out / name
        assert path.stat().st_size > 0, name
    for s in SCENARIOS:
        png = out / f"{s}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size < 200_000, f"{png} is {png.stat().st_size} bytes"
    report = (root / "report.md").read_text()
    assert COMMAND in report
    assert "shortened configuration" in report
    for s in SCENARIOS:
        assert f"](chapter3/{s}.png)" in report  # figure links relative to the page


def test_rerun_is_identical(generated, fresh_check):
    _, a, _ = generated[0]
    assert fresh_check == 0     # table.md, metrics.json, the figures and the page: the same bytes again
    assert "wall_time" not in (a / "chapter3" / "metrics.json").read_text()


def _table_rows(text):
    rows = [line.strip("|").split("|") for line in text.splitlines() if line.startswith("| ")]
    header = [c.strip() for c in rows[0]]
    return [dict(zip(header, (c.strip() for c in row))) for row in rows[1:]]


def test_table_numbers_equal_metrics(generated):
    _, root, _ = generated[0]
    result = json.loads((root / "chapter3" / "metrics.json").read_text())
    rows = _table_rows((root / "chapter3" / "table.md").read_text())
    runs = result["runs"]
    assert [(r["scenario"], r["controller"]) for r in rows] == [(m["scenario"], m["controller"]) for m in runs]
    assert [(m["scenario"], m["controller"]) for m in runs] == [(s, c) for s in SCENARIOS for c in CONTROLLERS]
    for row, m in zip(rows, runs):
        assert float(row["RMS ee (mm)"]) == round(1e3 * m["rms_ee_error"], 3)
        assert float(row["max ee (mm)"]) == round(1e3 * m["max_ee_error"], 3)
        for i, joint in enumerate(m["joint_names"]):
            unit = "mm" if joint == "joint_3" else "mrad"
            assert float(row[f"RMS {joint} ({unit})"]) == round(1e3 * m["rms_joint_error"][i], 3)
            assert float(row[f"max {joint} ({unit})"]) == round(1e3 * m["max_joint_error"][i], 3)
        learning = row["settling after events, 1 mm (s)"]
        assert (m["learning_time"] is None) if learning == "never" else float(learning) == round(m["learning_time"], 2)
        assert row["saturated samples"] == ", ".join(str(s) for s in m["saturations"])
        assert m["learning_band"] == LEDGER.value("band")
    # The report embeds the same table and the verdicts computed from these metrics.
    report = (root / "report.md").read_text()
    assert table_markdown(runs) in report
    assert [c["verdict"] for c in result["claims"]] == [c["verdict"] for c in evaluate_claims(runs)]
    # Every reading's verdicts are computed from its own runs; the first reading is the text's.
    readings = list(result["readings"].values())
    assert [(r["estimator_input"], r["actuator"]) for r in readings] == [
        ("commanded", "dc_motor"), ("applied", "dc_motor"), ("commanded", "torque"), ("applied", "torque")]
    for r in readings:
        assert [c["verdict"] for c in r["claims"]] == [c["verdict"] for c in evaluate_claims(r["runs"])]
    for m in runs:
        assert ("convergence_time" in m) == (m["controller"] in ADAPTIVE)
    for c in result["claims"]:
        ocr = next(x.ocr for x in CLAIMS if x.id == c["claim"])
        assert f"| ({c['claim']}) {c['statement']} | **{c['verdict']}** under the text's reading (OCR: \"{ocr}\")" \
            in report


def test_event_times_and_zoom():
    assert event_time(load_scenario("step")) == pytest.approx(0.4)
    assert event_time(load_scenario("unknown_load")) == pytest.approx(0.6)
    assert event_time(load_scenario("power_failure")) == pytest.approx(0.8)
    assert event_time(load_scenario("coupling_inertia")) is None
    t0, t1, what = zoom_interval(load_scenario("parabolic"))
    assert (t0, t1) == (0.0, 0.4) and what.startswith("learning")
    t0, t1, what = zoom_interval(load_scenario("power_failure"))
    assert t0 == pytest.approx(0.75) and t1 == pytest.approx(1.25) and "power failure" in what


# -- the claim evaluators on constructed metrics -------------------------------------------
def _m(scenario, controller, rms, mx=None, learning=0.0, status="finished"):
    return {"scenario": scenario, "controller": controller, "status": status, "rms_ee_error": rms,
            "max_ee_error": 2 * rms if mx is None else mx, "learning_time": learning, "learning_band": 1e-3}


def _runs(values, scenarios=LEDGER.value("scenarios"), **kw):
    """values: {controller: rms} (the same in every scenario) or {scenario: {controller: rms}}."""
    out = []
    for s in scenarios:
        per = values.get(s, values)
        out += [_m(s, c, rms, **kw) for c, rms in per.items()]
    return out


def test_verdict_levels():
    assert verdict([]) == NOT_EVALUATED
    assert verdict([{"holds": True}, {"holds": True}]) == CONFIRMED
    assert verdict([{"holds": True}, {"holds": False}]) == PARTLY
    assert verdict([{"holds": False}]) == NOT_CONFIRMED


def test_claim_a():
    holds = index(_runs({"computed_torque": 5e-3, "pid": 1e-2, "mrac1": 1e-4, "mrac2": 2e-4, "mrac3": 3e-4}))
    c = claim_a(holds)
    assert c["verdict"] == CONFIRMED and c["cases"] == 3 * len(LEDGER.value("scenarios"))
    fails = _runs({"computed_torque": 5e-3, "mrac1": 1e-4, "mrac2": 2e-4, "mrac3": 3e-4})
    next(m for m in fails if m["scenario"] == "step" and m["controller"] == "mrac3")["rms_ee_error"] = 6e-3
    c = claim_a(index(fails))
    assert c["verdict"] == PARTLY
    assert [(d["scenario"], d["controller"]) for d in c["details"] if not d["holds"]] == [("step", "mrac3")]
    # A run that did not finish never beats the baseline, however small its error over the samples it has.
    broken = _runs({"computed_torque": 5e-3, "mrac1": 1e-4}, scenarios=("step",))
    broken[1]["status"] = "diverged"
    assert claim_a(index(broken))["verdict"] == NOT_CONFIRMED


def test_claim_b_and_c():
    as_claimed = {s: {"computed_torque": 5e-3, "mrac1": 2e-4, "mrac2": 1e-4, "mrac3": 3e-4} for s in LEDGER.value("smooth")}
    as_claimed.update({s: {"computed_torque": 5e-3, "mrac1": 1e-4, "mrac2": 2e-4, "mrac3": 3e-4}
                       for s in LEDGER.value("discontinuous")})
    by = index(_runs(as_claimed))
    assert claim_b(by)["verdict"] == CONFIRMED
    assert claim_c(by)["verdict"] == CONFIRMED
    control1_everywhere = index(_runs({"computed_torque": 5e-3, "mrac1": 1e-4, "mrac2": 2e-4, "mrac3": 3e-4}))
    b = claim_b(control1_everywhere)
    assert b["verdict"] == NOT_CONFIRMED and {d["best"] for d in b["details"]} == {"mrac1"}
    assert claim_c(control1_everywhere)["verdict"] == CONFIRMED
    # Best is by RMS, not by max.
    runs = [_m("power_failure", "mrac1", 1e-4, mx=9e-3), _m("power_failure", "mrac2", 2e-4, mx=1e-3)]
    c = claim_c(index(runs))
    assert c["verdict"] == CONFIRMED and c["details"][0]["best_by_max"] == "mrac2"
    # The text's comparison is control 2 against control 1: a third control being best does not decide it.
    third_best = index(_runs({"computed_torque": 5e-3, "mrac1": 2e-4, "mrac2": 1e-4, "mrac3": 5e-5}))
    b = claim_b(third_best)
    assert b["verdict"] == CONFIRMED and {d["best"] for d in b["details"]} == {"mrac3"}
    assert {(d["winner"], d["rival"]) for d in b["details"]} == {("mrac2", "mrac1")}
    assert claim_c(third_best)["verdict"] == NOT_CONFIRMED
    # Without the claimed winner, nothing to evaluate.
    assert claim_b(index(_runs({"mrac1": 1e-4}, scenarios=("step",))))["verdict"] == NOT_EVALUATED


def test_claim_d():
    def runs(times, scenarios=("step", "effective_inertia"), keys=None):
        return index([dict(_m(s, c, 1e-4, learning=t), convergence_time=t, window_key=(keys or {}).get(s, s))
                      for s in scenarios for c, t in times.items()])

    assert claim_d(runs({"mrac1": 0.5, "mrac3": 0.4, "mrac2": 0.3}))["verdict"] == CONFIRMED
    # "never" (None) is the longest learning time.
    assert claim_d(runs({"mrac1": None, "mrac3": 0.4, "mrac2": 0.3}))["verdict"] == CONFIRMED
    wrong = claim_d(runs({"mrac1": 0.3, "mrac3": 0.4, "mrac2": 0.5}))
    assert wrong["verdict"] == NOT_CONFIRMED and not any(d["tie"] for d in wrong["details"])
    tie = claim_d(runs({"mrac1": 0.0, "mrac3": 0.0, "mrac2": 0.0}))
    assert tie["verdict"] == NOT_CONFIRMED and all(d["tie"] for d in tie["details"]) and "equal" in tie["note"]
    # A partial order (1 > 3 = 2) does not hold.
    assert claim_d(runs({"mrac1": 0.5, "mrac3": 0.3, "mrac2": 0.3}))["verdict"] == NOT_CONFIRMED
    assert claim_d(runs({"mrac1": 0.5, "mrac2": 0.3}))["verdict"] == NOT_EVALUATED
    # The text states (d) for the effective-inertia motion only: the others are extra rows, not counted.
    only_step = claim_d(runs({"mrac1": 0.5, "mrac3": 0.4, "mrac2": 0.3}, scenarios=("step",)))
    assert only_step["verdict"] == NOT_EVALUATED and only_step["extra_holds"] == 1
    both = claim_d(runs({"mrac1": 0.5, "mrac3": 0.4, "mrac2": 0.3}))
    assert (both["cases"], [d["scenario"] for d in both["extra"]]) == (1, ["step"])
    # Motions with bit-identical learning windows are one row, counted once.
    shared = claim_d(runs({"mrac1": 0.5, "mrac3": 0.4, "mrac2": 0.3}, ("parabolic", "step", "effective_inertia"),
                          {"parabolic": "a", "step": "a"}))
    assert [d["label"] for d in shared["extra"]] == ["parabolic = step"] and shared["windows"] == 2
    # The text's metric (convergence within the learning signal) and the band metric are separate keys.
    mixed = index([dict(_m("effective_inertia", c, 1e-4, learning=lt), convergence_time=ct)
                   for c, lt, ct in (("mrac1", 0.1, 0.09), ("mrac3", 0.2, 0.08), ("mrac2", 0.3, 0.07))])
    assert claim_d(mixed)["verdict"] == CONFIRMED
    assert claim_d(mixed, "learning_time")["verdict"] == NOT_CONFIRMED


def test_claim_d_counts_each_learning_window_once_and_the_grid_starts_with_the_text(generated):
    _, root, _ = generated[0]
    result = json.loads((root / "chapter3" / "metrics.json").read_text())
    d = next(c for c in result["claims"] if c["claim"] == "d")
    # step and power_failure start from one pose with one learning signal: bit-identical windows, one row.
    assert [x["label"] for x in d["details"]] == ["effective_inertia"]
    assert [x["label"] for x in d["extra"]] == ["step = power_failure"]
    by = index(result["runs"])
    for c in CONTROLLERS[1:]:
        assert by[("step", c)]["window_key"] == by[("power_failure", c)]["window_key"]
        assert by[("step", c)]["window_key"] != by[("effective_inertia", c)]["window_key"]
    grid = result["learning_grid"]
    assert [(g["dither"], g["fraction"]) for g in grid] == [(False, 0.1), (False, 0.05), (False, 0.2),
                                                            (True, 0.1), (True, 0.05), (True, 0.2)]
    assert grid[0]["text"] and not any(g["text"] for g in grid[1:])
    # The learning signal alone (runs cut at 0.2 s) gives the full runs' convergence times.
    cut = index(grid[0]["runs"])
    for s in SCENARIOS:
        for c in CONTROLLERS[1:]:
            assert cut[(s, c)]["convergence_time"] == by[(s, c)]["convergence_time"], (s, c)
    assert grid[0]["claim"]["verdict"] == d["verdict"]
    report = (root / "report.md").read_text()
    assert f" of {4 + len(grid) - 1} readings" in next(line for line in report.splitlines()
                                                         if line.startswith("| (d) "))


def test_the_statements_have_a_motion_and_a_verdict_from_their_numbers(generated):
    import numpy as np
    from arm_studies.composite.claims import BEATS, BEATS_BOTH
    _, root, _ = generated[0]
    result = json.loads((root / "chapter3" / "metrics.json").read_text())
    e, f, g = result["statements"]
    assert [x["claim"] for x in (e, f, g)] == ["e", "f", "g"]
    # (e): random switching is in the verdict itself: a case holds only if the rule base beats its median too.
    assert [d["scenario"] for d in e["details"]] == list(SCENARIOS)
    for d in e["details"]:
        assert d["random"] == float(np.median(d["random_runs"])) and len(d["random_runs"]) == 10
        word = BEATS_BOTH.judge({"value": d["rms_ee_error"], "fixed": d["fixed"], "random": d["random"]}, LEDGER)
        assert (d["word"], d["holds"]) == (word, word == BEATS)
        assert d["holds"] <= (d["rms_ee_error"] < d["random"])
    assert e["verdict"] == verdict(e["details"])
    # (f): the coupling motion begun cold from a mismatch; (g): the effective-inertia motion's 0.85 s jump.
    assert f["details"][0]["scenario"] == "coupling_cold_mismatched" and f["details"][0]["winner"] == "mrac2"
    assert f["extra"][0]["window"] == [0.0, 0.4]
    assert [(d["scenario"], d["window"], d["winner"]) for d in g["details"]] == [("effective_inertia", [0.85, 1.15],
                                                                                  "mrac1")]
    assert [d["scenario"] for d in g["extra"]] == ["step"]
    for c in (f, g):
        for d in c["details"] + c["extra"]:
            assert d["holds"] == (d["rms_ee_error"][d["winner"]] < d["rms_ee_error"][d["rival"]])
    report = (root / "report.md").read_text()
    for c in (e, f, g):
        assert f"| ({c['claim']}) {c['statement']} | **{c['verdict']}** under the text's reading" in report


def test_the_cold_mismatched_coupling_motion():
    from arm_studies.chapter3.statements import both_motion
    base, motion = load_scenario("coupling_inertia"), both_motion()
    assert motion.preamble == 0.0 and motion.duration == pytest.approx(base.duration - base.preamble)
    assert motion.initial_position - motion.start == pytest.approx([0.05, 0.05, 0.02])
    assert motion.segments == base.segments


def test_convergence_time_is_the_slowest_joints_last_exit_from_the_fraction():
    class R:
        def __init__(self, eps):
            self.prediction_error = eps
    fast = R([0.0, 1.0, 0.5, 0.2, 0.05, 0.02] + [0.01] * 14)       # below 10 % of 1.0 from sample 4
    slow = R([0.0, 2.0, 1.0, 0.5, 0.3, 0.1] + [0.3] * 5 + [0.1] * 9)  # from sample 11 (0.1 is not > 0.2)
    assert chapter3_runs.convergence_time([fast], 0.01, 0.2, 0.1, 5) == pytest.approx(0.04)
    assert chapter3_runs.convergence_time([fast, slow], 0.01, 0.2, 0.1, 5) == pytest.approx(0.11)
    never = R([0.0, 1.0] + [0.05] * 17 + [0.5])                     # above again at the last sample
    assert chapter3_runs.convergence_time([fast, never], 0.01, 0.2, 0.1, 5) is None


def test_explanations_follow_the_numbers():
    """The hand-written paragraphs appear only under a claim that does not hold."""
    smooth = LEDGER.value("smooth")
    good = _runs({s: {"computed_torque": 5e-3, "mrac1": 2e-4, "mrac2": 1e-4, "mrac3": 3e-4} for s in smooth},
                 scenarios=smooth)
    assert explain.context_b(claim_b(index(good)), {}) is None
    bad = _runs({"computed_torque": 5e-3, "mrac1": 1e-4, "mrac2": 2e-4, "mrac3": 3e-4}, scenarios=smooth)
    text = explain.why("b", **explain.context_b(claim_b(index(bad)), {}))
    assert "0.200 mm against control 1's 0.100 mm (+100 %)" in text
    assert math.isfinite(float(re.search(r"\+(\d+) %", text).group(1)))


def test_every_reading_is_read_and_every_threshold_declared(generated):
    assert unknown_thresholds(CLAIMS, LEDGER) == []
    assert set(LEDGER.names) - generated[0][2] == set()


def test_check_compares_a_fresh_run_with_the_files(generated, fresh_check, capsys):
    _, root, _ = generated[0]
    assert fresh_check == 0
    capsys.readouterr()
    table = root / "chapter3" / "table.md"
    old = table.read_text()
    table.write_text(old + "edited\n")
    try:
        assert main(_args(root / "chapter3", root / "report.md") + ["--check"]) == 1
        assert f"differs from a fresh run: {table}" in capsys.readouterr().err
    finally:
        table.write_text(old)


def test_the_runs_take_the_dither_and_the_motor_values_from_the_ledger():
    # The text's reading: no dither, the DC motor values of nn_controllers.mrac.DC_MOTOR_SETTINGS.
    settings = chapter3_runs.settings_of(LEDGER)
    assert chapter3_runs.mrac_overrides(settings, "torque", "commanded") == {"dither": False,
                                                                           "estimator_input": "commanded"}
    assert LEDGER.value("motor_mrac") == DC_MOTOR_SETTINGS
    # The alternative: the dither on, with its signal from the ledger (the DC motor amplitude on that plant).
    book = LEDGER.replaced(dither=True, dither_signal={"learning_time": 0.05, "learning_amplitude": 0.0})
    settings = chapter3_runs.settings_of(book)
    torque = chapter3_runs.mrac_overrides(settings, "torque", "commanded")
    assert (torque["dither"], torque["learning_time"], torque["learning_amplitude"]) == (True, 0.05, 0.0)
    motor = chapter3_runs.mrac_overrides(settings, "dc_motor", "applied", {"forgetting": 0.9})
    assert motor == dict(DC_MOTOR_SETTINGS, dither=True, learning_time=0.05, estimator_input="applied",
                         forgetting=0.9)
    spec = chapter3_runs.probe_specs({"forgetting": 0.9}, 0.0, [load_scenario("step")], ["mrac1", "pid"], book)
    assert dict(spec[0].params)["learning_amplitude"] == 0.0 and spec[1].params == ()


def test_the_dither_sentence_follows_the_reading():
    off, on = explain.mrac_numbers(LEDGER), explain.mrac_numbers(LEDGER.replaced(dither=True))
    assert off["dither"] is None and on["dither"] == "0.1"
    conv = {c: {"0-0.05": 1.0, "0.05-0.1": 0.01} for c in ADAPTIVE}
    claim = {"details": [], "verdict": NOT_CONFIRMED, "cases": 1}
    context = explain.context_settling(dict(claim, details=[]), {"estimator_convergence": conv})
    assert "dither" not in explain.why("settling", LEDGER, **context)
    assert "the PRBS dither of the first 0.1 s" in explain.why("settling", LEDGER.replaced(dither=True), **context)


def test_bad_scenario_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["--out", str(tmp_path / "out"), "--scenario", "no_such_motion", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("python -m arm_studies.chapter3: error:")


def _power_failure_case(transients):
    """Claim (c) failing on the power failure (control 2 best), with the given transient RMS per control."""
    runs = [_m("power_failure", c, rms) for c, rms in (("mrac1", 2e-4), ("mrac2", 1e-4), ("mrac3", 3e-4))]
    windows = {"power_failure": {c: {"event_time": 0.8, "before": 1e-4, "transient": t, "after": 1e-4}
                                 for c, t in transients.items()}}
    return explain.why("c", **explain.context_c(claim_c(index(runs)), {"event_windows": windows}, {}))


def test_the_power_failure_paragraph_says_alike_only_when_the_transients_are():
    alike = _power_failure_case({"mrac1": 1.9e-3, "mrac2": 1.5e-3, "mrac3": 1.6e-3})
    assert "grows alike for all three" in alike and "does not grow alike" not in alike
    assert "During the 40 ms failure" in alike      # 4 samples of the bundled scenario at T = 0.01 s
    apart = _power_failure_case({"mrac1": 1.921e-3, "mrac2": 1.549e-3, "mrac3": 7.815e-3})
    assert "grows alike" not in apart
    assert "control 3 has 7.815 mm RMS, 5.0 times control 2's 1.549 mm" in apart


def test_figure_labels_follow_the_ledger():
    from arm_studies.chapter3.figures import title
    assert title("unknown_load") == "unknown_load: end-effector and joint errors (Fig. 3.10 analogue)"
    assert title("power_failure") == "power_failure: end-effector and joint errors"
    book = LEDGER.replaced(figures={"power_failure": "3.99"})
    assert title("power_failure", book).endswith("(Fig. 3.99 analogue)")


def test_a_motion_cites_only_its_own_figure():
    """The power failure has no figure in the text (Fig. 3.10 is the unknown load's); the other motions cite
    the ledger's figure of them (the unknown load also its inertia profiles, Fig. 3.9, and the trajectory it
    follows, the effective-inertia motion's Fig. 3.7)."""
    figures = LEDGER.value("figures")
    for s in LEDGER.value("scenarios"):
        cited = set(re.findall(r"Fig\. (3\.\d+)", load_scenario(s).description))
        assert cited <= ({figures.get(s)} | ({"3.9", "3.7"} if s == "unknown_load" else set())) - {None}, s


def test_the_reading_grid_gives_the_same_files_serially_and_on_two_workers(tmp_path):
    args = ["--scenario", "power_failure", "--controller", "computed_torque", "mrac1", "mrac2", "--duration", "1.0",
            "--no-probes", "--quiet"]
    for name, workers in (("serial", "1"), ("two", "2")):
        out = tmp_path / name
        assert main(["--out", str(out / "chapter3"), "--report", str(out / "report.md"), "--workers", workers,
                     *args]) == 0
    for name in ("chapter3/metrics.json", "chapter3/table.md", "chapter3/power_failure.png", "report.md"):
        assert (tmp_path / "serial" / name).read_bytes() == (tmp_path / "two" / name).read_bytes(), name


def test_bad_workers_is_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--out", str(tmp_path / "out"), "--workers", "0", "--quiet"])
    assert exit_.value.code == 2
    assert "--workers: a whole number of workers >= 1, got '0'" in capsys.readouterr().err


def test_the_finer_band_probe_judges_d_on_the_settling_times_at_each_band():
    from arm_studies.chapter3.probes import band_probe
    runs = [dict(_m("effective_inertia", c, 1e-4), convergence_time=0.1) for c in ADAPTIVE]   # the same time
    lt_times = {"effective_inertia": {"mrac1": {"1": 0.0, "0.5": 0.9, "0.2": 0.9, "0.1": 0.9},
                         "mrac3": {"1": 0.0, "0.5": 0.6, "0.2": 0.6, "0.1": 0.6},
                         "mrac2": {"1": 0.0, "0.5": 0.3, "0.2": 0.3, "0.1": None}}}
    claims = band_probe(runs, lt_times)["claims"]
    assert [claims[b]["verdict"] for b in ("1", "0.5", "0.2", "0.1")] == \
        [NOT_CONFIRMED, CONFIRMED, CONFIRMED, NOT_CONFIRMED]
    assert claims["0.5"]["details"][0]["learning_time"] == {"mrac1": 0.9, "mrac3": 0.6, "mrac2": 0.3}
