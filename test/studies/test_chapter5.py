"""The Chapter 5 study (arm_studies.chapter5): verdicts computed from the numbers by the claims as data,
every setting from the ledger, the committed page and files a fresh run's, deterministic figures."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from arm_studies.chapter5 import claims, figures, runs, study
from arm_studies.chapter5.readings import LEDGER
from arm_studies.chapter5.report import COMMAND
from arm_studies.common.claims import unknown_thresholds, verdict_cell

pytestmark = pytest.mark.slow   # regenerates Chapter 5 figures (`make test-fast` leaves it out)

ROOT = Path(__file__).resolve().parents[2]
METRICS = ROOT / "docs" / "chapter5" / "metrics.json"
REPORT = ROOT / "docs" / "chapter5_report.md"


@pytest.fixture(scope="module")
def committed():
    return json.loads(METRICS.read_text())


def test_committed_verdicts_are_the_claims_of_the_committed_numbers(committed):
    m = dict(committed)
    # metrics.json is written with sorted keys; the claims list the runs in the study's order.
    order = runs.rows()
    for key in ("regulation", "load", "following"):
        m[key] = {k: m[key][k] for k in order[key]}
    m["tracking"] = {k: m["tracking"][k] for k in tuple(order["tracking"]) + LEDGER.value("comparison")}
    sim = {float(k): v for k, v in m["simple"]["schedules"].items()}
    fixed = next(iter(LEDGER.value("following")))
    stages = m["nn_p_stages"][study.FIXED_FOLLOWING]
    stages = {k: stages[k] for k in (fixed, *runs.stage_rows("following", base=fixed))}
    measured = {"S1": sim, "S2": sim, "S3": m["simple"]["theorem_5_2"], "S4": m["probes"]["schedule_end"],
                "R1": m["regulation"], "R2": m["regulation"], "R3": m["regulation"], "R4": m["regulation"],
                "L1": m["load"], "M1": stages, "M2": m["following"], "T1": m["tracking"], "T2": m["tracking"],
                "T3": m["nn_p_stages"]["tracking"], "N1": {t: m[t] for t in ("load", "tracking", "following")},
                "E1": m["exact"]}
    again = [claims.evaluate(c.id, measured[c.id]) for c in claims.CLAIMS]
    assert again == m["claims"]
    page = REPORT.read_text()
    for c in m["claims"]:
        cell = verdict_cell(claims.BY_ID[c["id"]], c["verdict"])
        assert f"| ({c['id']}) {c['text']} | {cell}" in page and f" | {c['numbers']} |" in page
    assert COMMAND in page and "](chapter5/fig5_5.png)" in page
    assert page.index("## Readings") < page.index("## Verdicts")


def _win(rms, mx):
    return {w: {"rms": rms, "max": mx, "from": 0.6, "to": 2.0} for w in LEDGER.value("windows")}


def _tracking(rms, mx, fixed=(0.004, 0.009)):
    rows = {"p=8, lam=15": fixed[0], "p=22, lam=3": fixed[1]}
    out = {k: {"windows": _win(v, v)} for k, v in rows.items()}
    for k in claims.ADAPTIVE_ROWS:
        out[k] = {"windows": _win(rms, mx)}
    return out


def test_the_order_of_1e_3_claim_is_a_stated_number():
    def word(cid, tr, **rows):
        return claims.evaluate(cid, tr, **rows)["verdict"]

    assert word("T1", _tracking(0.001, 0.003)) == "confirmed"
    assert word("T1", _tracking(0.001, 0.004)) == "not confirmed"     # max above 10^-2.5 m
    assert word("T1", _tracking(0.0035, 0.003)) == "not confirmed"
    assert word("T2", _tracking(0.001, 0.003)) == "confirmed"
    assert word("T2", _tracking(0.005, 0.005)) == "not confirmed"
    tr = _tracking(0.005, 0.005)
    tr["adaptive"] = {"windows": _win(0.001, 0.002)}
    assert word("T1", tr) == "partly confirmed" and word("T1", tr, rows=("adaptive",)) == "confirmed"
    # the threshold is the ledger's: a stricter reading turns the same numbers down
    assert claims.evaluate("T1", tr, LEDGER.replaced(order_of=1e-3), rows=("adaptive",))["verdict"] == \
        "not confirmed"
    # one window for every row: the whole run judged apart from the window after the grasp
    tr["adaptive"]["windows"]["whole run"] = {"rms": 0.02, "max": 0.04, "from": 0.0, "to": 2.0}
    assert word("T1", tr, rows=("adaptive",)) == "confirmed"
    assert word("T1", tr, rows=("adaptive",), window="whole run") == "not confirmed"


def test_m1_asks_the_error_to_fall_with_every_training_stage():
    def stages(*rms):
        labels = ("c=2.2, p=5", *LEDGER.value("nn_stages"), claims.BUNDLED_STAGE, "NN_p oracle")
        return {k: {"windows": {"whole run": {"rms": v}}} for k, v in zip(labels, rms)}

    assert claims.evaluate("M1", stages(0.03, 0.02, 0.01, 0.005, 0.5))["verdict"] == "confirmed"   # oracle left out
    assert claims.evaluate("M1", stages(0.03, 0.04, 0.01, 0.005, 0.0))["verdict"] == "partly confirmed"
    assert claims.evaluate("M1", stages(0.01, 0.02, 0.03, 0.04, 0.0))["verdict"] == "not confirmed"


def test_n1_compares_chattering_only_on_joints_that_slide():
    def row(reached, shares, tv):
        return {"reached": reached, "joints": [{"sliding_share": a, "tv_u_sliding_per_s": b} for a, b in zip(shares, tv)]}

    law = row(0.02, (0.9, 0.9, 0.9), (100.0, 100.0, 100.0))
    nn = row(0.01, (0.9, 0.1, 0.9), (50.0, 1.0, 50.0))
    stages = {t: {"adaptive": law, claims.NN_P_ROW: nn} for t in ("load", "tracking", "following")}
    out = claims.evaluate("N1", stages)
    assert out["verdict"] == "confirmed" and "joint 2 not compared (sliding 10 % with NN_p" in out["numbers"]
    nn["joints"][2]["tv_u_sliding_per_s"] = 200.0
    assert claims.evaluate("N1", stages)["verdict"] == "partly confirmed"


def test_regulation_claims_on_constructed_numbers():
    def reg(times, lines=(2, 2, 2), shares=(0.9, 0.85, 0.8)):
        out = {k: {"settle_time": t, "u_total_variation": [1.0, 1.0, 1.0]} for k, t in times.items()}
        out["adaptive"]["joints"] = [{"lines": k, "sliding_share": s} for k, s in zip(lines, shares)]
        return out

    fast = {"p=5, c=1": None, "p=5, c=5": 2.0, "p=1, c=1": None, "p=1, c=5": 3.0, "adaptive": 1.5}
    assert claims.evaluate("R1", reg(fast))["verdict"] == "confirmed"
    assert claims.evaluate("R1", reg(dict(fast, adaptive=None)))["verdict"] == "not confirmed"
    assert claims.evaluate("R2", reg(fast, lines=(2, 3, 2)))["verdict"] == "partly confirmed"
    assert claims.evaluate("R3", reg(fast, shares=(0.79, 0.5, 0.7)))["verdict"] == "not confirmed"


def test_every_vsc_run_takes_the_schedule_from_the_ledger():
    book = LEDGER.replaced(p_line=2.0, share=0.7, k_max=9)
    plan = runs.rows(book)
    overrides = [v for task in ("regulation", "load", "following", "tracking") for v in plan[task].values()]
    assert overrides and all(o["share"] == 0.7 and o["max_lines"] == 9 for o in overrides)
    assert all(o["p_line"] == (2.0, 2.0, 2.0) for o in overrides if o.get("adaptive"))
    assert plan["tracking"]["adaptive"]["lam"] == LEDGER.value("lam1")
    assert set(plan["load"]) == set(LEDGER.value("regulation")) | set(claims.ADAPTIVE_ROWS)
    # the text's reading: per task and joint from (5.10), held within [p_small, p_max]
    plan = runs.rows()
    assert plan["tracking"]["adaptive"]["p_line"] == LEDGER.value("p_line")["tracking"]
    assert LEDGER["p_line"].kind == "derived" and "probe" in LEDGER["p_line"].alternatives
    assert runs.line_gains("load", LEDGER.replaced(p_line=50.0, p_small=3.0)) == (20.0,) * 3
    assert runs.line_gains("load", LEDGER.replaced(p_line=0.5, p_small=3.0)) == (3.0,) * 3
    with pytest.raises(ValueError, match="measured by the study"):
        runs.line_gains("load", LEDGER.replaced(p_line="probe"))


def test_the_derived_line_gain_satisfies_5_10_where_the_load_acts():
    """(5.10) on the arm: the derived gain of joints 2 and 3 exceeds the disturbance the law's model predicts
    for the grasped load, and the p_line = 1 of the bundled vsc.yaml does not."""
    from nn_controllers.vsc_bound import scenario_bound
    from stanford_arm_sim.scenario import load_scenario

    gains = LEDGER.value("p_line")
    for task, scen in (("load", "vsc_regulation_load"), ("tracking", "vsc_tracking")):
        bound = scenario_bound(load_scenario(scen), LEDGER.value("period"), 0.1)
        assert all(g > b for g, b in zip(gains[task], bound))
        assert bound[1] > 1.0 and bound[2] > 1.0
        assert all(g - b <= 0.1 + 1e-9 for g, b in zip(gains[task], bound) if b >= LEDGER.value("p_small"))


def test_simplified_system_figures_are_deterministic(tmp_path):
    sim = runs.simple_schedules()
    for name in ("a", "b"):
        figures.fig_5_3(sim, tmp_path / f"{name}.png")
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (ROOT / "docs" / "chapter5" / "fig5_3.png").read_bytes()


def test_every_reading_is_used_every_threshold_declared_and_a_fresh_run_is_the_committed_one(capsys):
    """The whole study (about 15 s): the runs take every setting from the ledger, and --check finds the
    committed figures, metrics.json and page identical to a fresh run's."""
    assert unknown_thresholds(claims.CLAIMS, LEDGER) == []
    with LEDGER.tracking() as used:
        code = study.main(["--out", str(ROOT / "docs" / "chapter5"), "--report", str(REPORT), "--check"])
    assert set(LEDGER.names) - used == set()
    assert code == 0, capsys.readouterr().err


def test_bad_out_is_one_line_and_exit_2(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert study.main(["--out", str(f)]) == 2
    err = capsys.readouterr().err
    assert "not a folder" in err and "Traceback" not in err


def test_every_claim_names_the_readings_it_rests_on():
    from arm_studies.chapter5.report import rests_on

    for c in claims.CLAIMS:
        names = rests_on(c.id)
        assert names and all(n in LEDGER for n in names), c.id
    assert "p_line" in rests_on("L1") and "k_53" in rests_on("S1") and "windows" in rests_on("T1")


def test_the_trainer_settings_are_readings_that_the_bundled_files_record():
    """One source: the ledger's trainer readings are train_vsc's constants, and every bundled NN file's meta
    records them; a ledger that says another step than the weights were made with is refused, naming the file."""
    from arm_runtime import train_vsc
    from arm_studies.chapter5.training import trainer_settings

    assert LEDGER.value("specialized_lr") == train_vsc.SPECIALIZED_LR
    assert LEDGER.value("dyn_specialized_mu") == train_vsc.DYN_SPECIALIZED_MU
    assert LEDGER.value("id_mu") == train_vsc.ID_MU and LEDGER.value("general_lr") == train_vsc.GENERAL_LR
    assert trainer_settings()["mlp"]["specialized_lr"] == train_vsc.SPECIALIZED_LR
    with pytest.raises(ValueError, match="vsc_nn_p.json: meta specialized_lr"):
        trainer_settings(LEDGER.replaced(specialized_lr=0.02))
    with pytest.raises(ValueError, match="vsc_nn_ab.json: meta mu"):
        trainer_settings(LEDGER.replaced(id_mu=0.005))
    with pytest.raises(ValueError, match="nn_stages"):
        trainer_settings(LEDGER.replaced(nn_stages={"NN_p, 3 specialized passes": 3}))


def test_the_study_retrains_nn_p_as_the_trainer_does():
    """The study run that trains NN_p under an alternative specialized step, given the ledger's step, writes the
    bundled files byte for byte (so the alternative's rows differ from the bundled ones by the step alone)."""
    from arm_studies.chapter5.training import specialized_lr_runs, train_nn_p
    from nn_controllers.p_network import bundled_path

    (run,) = specialized_lr_runs()
    assert run.config["specialized_lr"] == 0.02 and run.config["stages"] == [2]
    weights = train_nn_p({**run.config, "specialized_lr": LEDGER.value("specialized_lr")})["weights"]
    cfg = bundled_path().parent
    for label, name in (("pass2", "vsc_nn_p_pass2.json"), ("bundled", "vsc_nn_p.json"), ("ab", "vsc_nn_p_ab.json")):
        assert weights[label] == (cfg / name).read_text(), label


def test_the_specialized_step_alternative_is_judged_on_the_claims_that_rest_on_nn_p(committed):
    from arm_studies.chapter5.report import rests_on

    alt = committed["specialized_lr"]["specialized_lr = 0.02"]
    assert set(alt["verdicts"]) == {"L1", "M1", "M2", "T1", "T2", "T3"}
    assert committed["one_at_a_time"]["specialized_lr = 0.02"] == alt["verdicts"]
    assert all("specialized_lr" in rests_on(c) for c in alt["verdicts"])
    # the retrained stage rows differ from the bundled ones; general learning only is shared
    st, base = alt["stages"]["load"], committed["nn_p_stages"]["load"]
    assert st["NN_p, bundled (6 specialized passes)"] != base["NN_p, bundled (6 specialized passes)"]
