"""The composite page: numbers formatted here, the prose in ``report.md.j2`` (and the hand-written
explanations in ``why_it_differs.md`` beside it)."""
from __future__ import annotations

import math
import os
from pathlib import Path

from arm_studies.common.claims import verdict_cell
from arm_studies.common.tables import markdown_table
from arm_studies.common.templates import render
from stanford_arm_sim.plant import FINISHED

from .claims import BEATS, BEATS_BOTH, FASTER, MIMICS, NOT_BEATS, RANDOM, SWITCHED, beats_word, windows
from .readings import LEDGER


def mm(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{1e3 * x:.3f}"


def pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def lt(x) -> str:
    return "never" if x is None else f"{x:.2f}"


def kappa(k) -> str:
    return "-" if k is None else f"{k:.2f}"


def us(s) -> str:
    return f"{1e6 * s:.1f} us"


def joined(xs) -> str:
    return ", ".join(str(n) for n in xs)


FILTERS = {"mm": mm, "pct": pct, "lt": lt, "kappa": kappa, "us": us, "joined": joined}


def _setup_tables(result: dict, ledger) -> dict:
    m, doc = result["metrics"], result["classifier"]
    data = doc["data"]
    scenarios = markdown_table(
        ["scenario", "Table 3.1 row", "samples", "rule base's control-1 decisions (joints 1, 2, 3)"],
        [[f"`{s['scenario']}`", s["table_3_1"], data["samples"]["per_scenario"][s["scenario"]],
          joined(data["teacher_control_1"][s["scenario"]])] for s in data["training_scenarios"]]
        + [[f"`{s}` (held out)", "-", data["samples"]["per_scenario"][s], joined(data["teacher_control_1"][s])]
           for s in data["held_out_scenarios"]])
    after = ledger.value("after")
    results = markdown_table(
        ["run", "RMS ee error (mm)", "max ee error (mm)", f"RMS after {after:g} s (mm)", f"max after {after:g} s (mm)",
         f"learning time, {1e3 * ledger.value('band'):g} mm (s)", "switches (joints 1, 2, 3)",
         "time on control 1 (joints 1, 2, 3)"],
        [[label, mm(v["rms_ee_error"]), mm(v["max_ee_error"]), mm(v["rms_ee_error_after"]),
          mm(v["max_ee_error_after"]), lt(v["learning_time"]), joined(v["switches"]),
          ", ".join(f"{100 * f:.0f} %" for f in v["control_1_fraction"])]
         + ([] if v["status"] == FINISHED else [v["status"]]) for label, v in m.items()])
    t = doc["training"]
    classifier = {"sizes": "-".join(str(s) for s in doc["sizes"]), "threshold": f"{doc['threshold']:g}",
                  "settings": ", ".join(f"{k} = {v}" for k, v in t["settings"].items())}
    return {"scenarios_table": scenarios, "results_table": results, "c": classifier}


def _alternatives(result: dict, ledger) -> dict:
    """Per (run, window): every reading's verdict where the study runs alternatives (the rule readings for
    the rule-switched run, the classifier readings and probes for the classifier-switched run)."""
    out = {}
    for key, what in windows(ledger):
        for run, rows in (("rule-switched", result.get("rule_readings", [])),
                          ("classifier-switched", result.get("classifier_readings", []))):
            if rows:
                out[(run, what)] = {r["label"]: r[f"verdict_{key}"] for r in rows}
        probes = result.get("probes")
        if probes:
            fixed = {f: result["metrics"][f][key] for f in ledger.value("fixed")}
            rnd = result["random_switching"]["median"][key]
            out.setdefault(("classifier-switched", what), {}).update(
                {f"net `{p['command']}`": beats_word(p["metrics"][key], fixed, rnd, ledger)
                 for k, p in probes.items() if k != "bundled"})
    return out


def _verdicts_table(result: dict, ledger) -> str:
    alts = _alternatives(result, ledger)
    rows = []
    for v in result["verdicts"]:
        is_random = v["run"] == RANDOM
        rows.append([v["run"], v["window"], mm(v["rms_ee_error"]), mm(v["fixed"]["control 1 only"]),
                     mm(v["fixed"]["control 2 only"]), "-" if is_random else mm(v["random"]),
                     ("**yes**" if v["beats_both"] else "**no** (beats " + (", ".join(v["beats"]) or "neither") + ")"),
                     "-" if is_random else ("**yes**" if v["beats_random"] else "**no**"),
                     ("beats both fixed controls" if v["beats_both"] else "does not beat both") + " (the null model)"
                     if is_random else verdict_cell(BEATS_BOTH, v["verdict"], alts.get((v["run"], v["window"])))])
    return markdown_table(["run", "window", "RMS ee error (mm)", "control 1 only", "control 2 only",
                           "random switching (median)", "beats both fixed", "beats random switching",
                           "verdict row (sensitivity: the readings and probes tables below)"], rows)


def _readings_table(rows: list, ledger) -> str:
    after, (f0, f1) = ledger.value("after"), ledger.value("failure_window")
    return markdown_table(
        ["reading", "RMS ee (mm)", f"RMS after {after:g} s (mm)", "control 1 only", "control 2 only",
         "random switching (median)", "verdict (whole)", f"verdict (after {after:g} s)",
         f"RMS {f0:g}-{f1:g} s (mm): switched / control 1 / control 2", "switch at the failure",
         "switches (joints 1, 2, 3)"],
        [[r["label"], mm(r["metrics"]["rms_ee_error"]), mm(r["metrics"]["rms_ee_error_after"]),
          f"{mm(r['fixed']['control 1 only']['rms_ee_error'])} / "
          f"{mm(r['fixed']['control 1 only']['rms_ee_error_after'])}",
          f"{mm(r['fixed']['control 2 only']['rms_ee_error'])} / "
          f"{mm(r['fixed']['control 2 only']['rms_ee_error_after'])}",
          f"{mm(r['random']['rms_ee_error'])} / {mm(r['random']['rms_ee_error_after'])}",
          f"**{r['verdict_rms_ee_error']}**", f"**{r['verdict_rms_ee_error_after']}**",
          f"{mm(r['metrics']['failure_window'])} / {mm(r['fixed']['control 1 only']['failure_window'])}"
          f" / {mm(r['fixed']['control 2 only']['failure_window'])}",
          "yes" if r["metrics"]["switched_at_failure"] else "no", joined(r["metrics"]["switches"])] for r in rows])


def _failure_reason(rows: list) -> dict | None:
    """Where the text's reading loses at the power failure: its numbers and the readings that win."""
    text = rows[0]
    if text["beats_both_rms_ee_error"] and text["beats_both_rms_ee_error_after"]:
        return None
    worst = max(text["fixed"][f]["failure_window"] for f in text["fixed"])
    if text["metrics"]["failure_window"] <= worst:
        return None
    ok = [r["label"] for r in rows[1:] if r["beats_both_rms_ee_error"] and r["beats_both_rms_ee_error_after"]]
    return {"switched": text["metrics"]["failure_window"], "worst": worst, "ok": "; ".join(ok)}


def _agreement_tables(doc: dict) -> dict:
    a = doc["agreement"]
    rows = []
    for which in ("training", "held_out"):
        for scope, stats in [("overall", a[which]["overall"])] + list(a[which]["per_joint"].items()):
            rows.append([which.replace("_", "-"), scope, stats["samples"], pct(stats["agreement"]),
                         pct(stats["always_control_2"]), pct(stats["recall_control_1"]),
                         pct(stats["recall_control_2"]), kappa(stats["kappa"])])
    per = [[f"`{s}`", which.replace("_", "-"), pct(v["overall"]["agreement"]), pct(v["overall"]["always_control_2"]),
            pct(v["overall"]["recall_control_1"]), kappa(v["overall"]["kappa"])]
           for which in ("training", "held_out") for s, v in a[which]["per_scenario"].items()]
    return {"agreement_table": markdown_table(["data", "joint", "samples", "agreement", "always control 2",
                                               "recall control 1", "recall control 2", "kappa"], rows),
            "per_scenario_table": markdown_table(["scenario", "set", "agreement", "always control 2",
                                                  "recall control 1", "kappa"], per)}


def _state(result: dict, ledger) -> dict | None:
    st = result.get("state_classifier")
    if not st:
        return None
    ho, tr = st["held_out"]["overall"], st["training"]["overall"]
    m, fixed = st["composite_run"], {f: result["metrics"][f] for f in ledger.value("fixed")}
    rnd = result["random_switching"]["median"]
    beats = {k: beats_word(m[k], {f: v[k] for f, v in fixed.items()}, rnd[k], ledger) for k, _ in windows(ledger)}
    rows = [[name, v["samples"], pct(v["agreement"]), pct(v["always_control_2"]),
             pct(v["recall_control_1"]) if v["recall_control_1"] is not None else "-",
             f"{v['kappa']:.2f}" if v["kappa"] is not None else "-"]
            for name, v in [("training", tr), ("held-out", ho)]
            + [(f"`{n}` (held out)", v) for n, v in st["held_out"]["per_scenario"].items()]]
    kappa = ho["kappa"]
    return {"st": st, "m": m, "beats": beats, "kappa": kappa, "goal": kappa is not None and kappa >= st["kappa_goal"],
            "sizes": "-".join(map(str, st["sizes"])), "features": ", ".join(st["features"]),
            "table": markdown_table(["data", "samples", "agreement", "always control 2", "recall control 1",
                                     "kappa"], rows)}


def _timing(timing: dict | None, ledger) -> dict | None:
    if timing is None:
        return None
    r, c = timing["rules"], timing["classifier"]
    ratio = c["median"] / r["median"]
    word = FASTER.judge({"ratio": ratio}, ledger)
    return {"r": r, "c": c, "p": timing.get("classifier (Mlp.forward per net)"), "ratio": f"{ratio:.2f}",
            "faster": word == "faster", "cell": verdict_cell(FASTER, word), "all": timing}


def _probes_table(result: dict, ledger) -> str | None:
    probes = result.get("probes")
    if not probes:
        return None
    m, a = result["metrics"], result["classifier"]["agreement"]
    scenario, after = ledger.value("scenario"), ledger.value("after")
    claim = {(v["run"], v["window"]): v["verdict"] for v in result["verdicts"]}
    rnd = result["random_switching"]["median"]
    (whole_key, whole), (after_key, late) = windows(ledger)
    rows = [["bundled (rls seed 0)", pct(a["training"]["overall"]["agreement"]),
             pct(a["held_out"]["overall"]["agreement"]), kappa(a["held_out"]["overall"]["kappa"]),
             pct(a["held_out"]["overall"]["recall_control_1"]),
             pct(a["held_out"]["per_scenario"][scenario]["overall"]["agreement"]),
             mm(m["classifier-switched"][whole_key]), mm(m["classifier-switched"][after_key]),
             claim[("classifier-switched", whole)], claim[("classifier-switched", late)]]]
    fixed = {k: {f: m[f][k] for f in ledger.value("fixed")} for k in (whole_key, after_key)}
    for key, pr in probes.items():
        if key == "bundled":
            continue
        pm, pa = pr["metrics"], pr["agreement"]
        rows.append([f"`{pr['command']}`", pct(pa["training"]["overall"]), pct(pa["held_out"]["overall"]),
                     kappa(pa["held_out"]["kappa"]), pct(pa["held_out"]["recall_control_1"]),
                     pct(pa["held_out"]["composite"]), mm(pm[whole_key]), mm(pm[after_key])]
                    + [beats_word(pm[k], fixed[k], rnd[k], ledger) for k in (whole_key, after_key)])
    return markdown_table(["net", "agreement, training", "agreement, held-out", "kappa, held-out",
                           "recall control 1, held-out", "agreement, composite", "classifier-switched RMS (mm)",
                           f"RMS after {after:g} s (mm)", "verdict (whole)", f"verdict (after {after:g} s)"], rows)


def _claims(result: dict, ledger) -> list[dict]:
    """Per switched run: holds (beats both fixed controls and random switching in both windows), holds in part
    (beats both fixed controls in a window at least) or does not hold; the words of both windows."""
    claim = {(v["run"], v["window"]): v["verdict"] for v in result["verdicts"]}
    out = []
    for label in SWITCHED:
        words = {what: claim[(label, what)] for _, what in windows(ledger)}
        if all(w == BEATS for w in words.values()):
            holds = "holds"
        elif any(w != NOT_BEATS for w in words.values()):
            holds = "holds in part"
        else:
            holds = "does not hold"
        out.append({"run": label, "holds": holds, "words": "; ".join(f"{w}: {v}" for w, v in words.items())})
    return out


def _mimics(result: dict, ledger) -> dict:
    mi, held = result["mimics"], result["classifier"]["agreement"]["held_out"]
    holds = {"confirmed": "holds", "partly": "holds in part", "not confirmed": "does not hold"}[mi["verdict"]]
    o = held["overall"]
    rows = [[scope, pct(st["agreement"]), pct(st["always_control_2"]), kappa(st["kappa"]), word]
            for scope, st, word in [("held-out, overall", o, mi["verdict"])]
            + [(f"held-out, {j}", held["per_joint"][j], w) for j, w in mi["per_joint"].items()]
            + [(f"`{s}` (held out)", held["per_scenario"][s]["overall"], w) for s, w in mi["per_scenario"].items()]]
    return {"holds": holds, "cell": verdict_cell(MIMICS, mi["verdict"]), "o": o,
            "table": markdown_table(["data", "agreement", "always control 2", "kappa", "verdict"], rows)}


def report_markdown(result: dict, out: Path, report: Path, timing: dict | None, ledger=LEDGER) -> str:
    """The page, from the measured ``result`` (``timing``: the wall times, or None)."""
    rel = os.path.relpath(out, report.parent)
    m = result["metrics"]
    lts = [v["learning_time"] for v in m.values()]
    fail_t = result.get("power_failure_time")
    rows = result.get("rule_readings", [])
    rnd = result.get("random_switching")
    text = render(__file__, "report.md.j2", FILTERS, ledger=ledger.markdown(), r=result, rel=rel,
                  doc=result["classifier"], after=ledger.value("after"), band=ledger.value("band"),
                  zoom=ledger.value("zoom"), window=ledger.value("failure_window"), scenario=ledger.value("scenario"),
                  weights=ledger.value("weights"), thresholds=ledger.value("thresholds"),
                  seeds=ledger.value("random")["seeds"],
                  learning_by_failure=fail_t is not None and all(lt is not None and lt > fail_t for lt in lts),
                  verdicts_table=_verdicts_table(result, ledger),
                  rule_table=_readings_table(rows, ledger) if rows else None,
                  classifier_table=(_readings_table(result["classifier_readings"], ledger)
                                    if result.get("classifier_readings") else None),
                  mimics=_mimics(result, ledger), random_label=RANDOM,
                  reason=_failure_reason(rows) if rows else None, claims=_claims(result, ledger),
                  state=_state(result, ledger), timing=_timing(timing, ledger), rnd=rnd,
                  probes_table=_probes_table(result, ledger), **_setup_tables(result, ledger),
                  **_agreement_tables(result["classifier"]))
    return text.rstrip() + "\n"
