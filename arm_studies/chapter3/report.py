"""The Chapter 3 page and ``table.md``: numbers and tables formatted here, the prose in ``report.md.j2``,
``table.md.j2`` and ``evidence.md.j2``, the explanations in ``why_it_differs.md`` (:mod:`.explain`)."""
from __future__ import annotations

import math

from arm_studies.common.claims import verdict_cell
from arm_studies.common.tables import markdown_table
from arm_studies.common.templates import render
from stanford_arm_sim.dh import STANFORD_DH
from stanford_arm_sim.plant import FINISHED

from . import explain as X
from .claims import BY_ID, CONFIRMED, NOT_EVALUATED, SETTLING, best, index, scenarios_of, score
from .explain import mm, short
from .readings import LEDGER

_KIND = {link.name: link.kind for link in STANFORD_DH}
DEFAULT_LABEL = "defaults (no noise; torque-driven plant, commanded input)"


def joint_unit(joint: str) -> str:
    """Unit of a joint's error in the table: mm for the prismatic joint, mrad otherwise."""
    return "mm" if _KIND.get(joint) == "prismatic" else "mrad"


def _num(x) -> str:
    return f"{1e3 * x:.3f}"


def _cells(m: dict) -> list:
    conv = "-" if "convergence_time" not in m else \
        "not within" if m["convergence_time"] is None else f"{m['convergence_time']:.2f}"
    status = m["status"] if m["status"] == FINISHED else f"{m['status']}: {m['message']}"
    return ([m["scenario"], m["controller"], _num(m["rms_ee_error"]), _num(m["max_ee_error"])]
            + [_num(v) for v in m["rms_joint_error"]] + [_num(v) for v in m["max_joint_error"]]
            + [conv, "never" if m["learning_time"] is None else f"{m['learning_time']:.2f}",
               ", ".join(str(s) for s in m["saturations"]), status])


def table_markdown(metrics: list[dict], ledger=LEDGER) -> str:
    """Table 3.1 reproduced: one line per run. Errors in mm (end effector, prismatic joint) or mrad (revolute
    joints), 3 decimals; times in s."""
    joints = metrics[0]["joint_names"] if metrics else []
    band = metrics[0]["learning_band"] if metrics else ledger.value("band")
    units = [joint_unit(j) for j in joints]
    header = (["scenario", "controller", "RMS ee (mm)", "max ee (mm)"]
              + [f"RMS {j} ({u})" for j, u in zip(joints, units)] + [f"max {j} ({u})" for j, u in zip(joints, units)]
              + ["convergence time (s)", f"settling after events, {1e3 * band:g} mm (s)", "saturated samples",
                 "status"])
    rows = [[str(c).replace("|", "\\|") for c in _cells(m)] for m in metrics]
    return markdown_table(header, rows) + "\n"


def table_page(metrics: list[dict], ledger, command: str) -> str:
    return render(__file__, "table.md.j2", command=command, table=table_markdown(metrics, ledger).rstrip("\n"),
                  percent=f"{100 * ledger.value('convergence_fraction'):g}", band=f"{1e3 * ledger.value('band'):g}",
                  signal=f"{ledger.value('learning_signal'):g}")


def evidence(claim: dict, ledger=LEDGER) -> str:
    """One line of numbers for the verdict tables."""
    details, extra = claim["details"], {}
    if details and claim["claim"] == "a":
        worst = max(details, key=lambda d: d["ratio"] if d["ratio"] is not None else math.inf)
        extra = {"worst": worst, "ratio": "n/a" if worst["ratio"] is None else f"{worst['ratio']:.3f}",
                 "fails": ", ".join(f"{d['controller']} on {d['scenario']}" for d in details if not d["holds"])}
    if details and claim["claim"] == "d":
        never = "never" if details[0].get("key") == "learning_time" else "not within"
        extra = {"times": [X.times(d, ledger, never) for d in details]}
    return render(__file__, "evidence.md.j2", X.FILTERS, claim=claim, **extra).strip()


def claim_table(claim: dict, ledger=LEDGER) -> str:
    """The table of a claim's section (no final newline)."""
    key, details = claim["claim"], claim["details"]
    if key == "a":
        rows = {}
        for d in details:
            row = rows.setdefault(d["scenario"], [d["scenario"], f"{mm(d['baseline_rms_ee_error'])} "
                                                  f"({mm(d['baseline_max_ee_error'])})"])
            row.append(f"{mm(d['rms_ee_error'])} ({mm(d['max_ee_error'])})" + ("" if d["holds"] else " **no**"))
        present = [c for c in ledger.value("adaptive") if any(d["controller"] == c for d in details)]
        return markdown_table(["motion", "computed torque"] + [short(c) for c in present], list(rows.values()))
    if key in ("b", "c"):
        controllers = list(dict.fromkeys(c for d in details for c in d["rms_ee_error"]))
        rows = [[d["scenario"]] + [f"{mm(d['rms_ee_error'][c])} ({mm(d['max_ee_error'][c])})" for c in controllers]
                + [short(d["best"]), short(d["best_by_max"]), "yes" if d["holds"] else "**no**"] for d in details]
        return markdown_table(["motion"] + [short(c) for c in controllers] + ["best (RMS)", "best (max)", "holds"],
                              rows)
    order = ledger.value("learning_order")
    never = "never" if details and details[0].get("key") == "learning_time" else "not within"
    rows = [[d["scenario"]] + [never if d["learning_time"][c] is None else f"{d['learning_time'][c]:.2f}"
                               for c in order]
            + ["yes" if d["holds"] else ("tie" if d["tie"] else "**no**")] for d in details]
    return markdown_table(["motion"] + [f"{short(c)} (s)" for c in order] + ["1 > 3 > 2"], rows)


def _explanation(claim: dict, probes: dict, readings: dict, ledger) -> str:
    key = claim["claim"]
    if claim["verdict"] in (CONFIRMED, NOT_EVALUATED):
        return ""
    if key == "a":
        return X.why("a", ledger, **X.context_a(claim))
    if key == "b":
        context = X.context_b(claim, probes, ledger)
        return "" if context is None else X.why("b", ledger, **context)
    if key == "c":
        context = X.context_c(claim, probes, readings, ledger)
        return "" if context is None else X.why("c", ledger, **context)
    return X.why("d", ledger, **X.context_d(claim, probes, ledger))


def _metric(claim: dict) -> str | None:
    """Claim (d)'s measure: ``convergence`` (the text's) or ``settling`` (after events)."""
    if claim["claim"] != "d":
        return None
    details = claim["details"]
    return "convergence" if details and details[0].get("key", "convergence_time") == "convergence_time" else "settling"


def _sections(result: dict, ledger) -> list[dict]:
    """The claims in detail: (d) followed by its alternative metric, settling after events."""
    probes, readings = result["probes"], result.get("readings", {})
    out = []
    for c in result["claims"]:
        out.append({"c": c, "head": f"### ({c['claim']})", "table": claim_table(c, ledger),
                    "why": _explanation(c, probes, readings, ledger),
                    "metric": _metric(c)})
        if c["claim"] == "d" and readings:
            st = next(iter(readings.values()))["settling"]
            if st["cases"]:
                why = "" if st["verdict"] == CONFIRMED else X.why("settling", ledger,
                                                                  **X.context_settling(st, probes, ledger))
                out.append({"c": dict(st, statement=SETTLING.statement), "head": "#### (d, alternative metric)",
                            "table": claim_table(st, ledger), "why": why, "metric": _metric(st)})
    return out


def verdict_table(result: dict, ledger=LEDGER) -> str:
    """The verdicts under the text's reading with its OCR line and the count over the readings, then each
    reading's verdict (the table behind the count)."""
    readings = list(result.get("readings", {}).values())
    header = ["claim", "verdict (text's reading, its OCR line; over the readings)", "numbers"] + \
        [r["label"] for r in readings[1:]]
    rows = []
    for c in result["claims"]:
        words = [next(x["verdict"] for x in r["claims"] if x["claim"] == c["claim"]) for r in readings]
        alts = {r["label"]: w for r, w in zip(readings, words)}
        rows.append([f"({c['claim']}) {c['statement']}", verdict_cell(BY_ID[c["claim"]], c["verdict"], alts),
                     evidence(c, ledger)] + words[1:])
    if readings:
        st = readings[0]["settling"]
        alts = {r["label"]: r["settling"]["verdict"] for r in readings}
        rows.append([f"(d, alternative metric) {SETTLING.statement}", verdict_cell(SETTLING, st["verdict"], alts),
                     evidence(st, ledger)] + [r["settling"]["verdict"] for r in readings[1:]])
    return markdown_table(header, rows)


def _readings(result: dict, ledger) -> list[dict]:
    """Each claim's numbers under the readings other than the text's."""
    readings = list(result.get("readings", {}).values())
    out, adaptive = [], ledger.value("adaptive")
    for r in readings[1:]:
        rows = [[f"({c['claim']})", c["verdict"], evidence(c, ledger)] for c in r["claims"]]
        rows.append(["(d, settling after events)", r["settling"]["verdict"], evidence(r["settling"], ledger)])
        by_alt, by_text = index(r["runs"]), index(readings[0]["runs"])
        rms = [[s] + [f"{mm(score(by_text[(s, c)]))} / {mm(score(by_alt[(s, c)]))}" for c in adaptive]
               for s in scenarios_of(by_alt) if all((s, c) in by_alt and (s, c) in by_text for c in adaptive)]
        out.append({"label": r["label"], "first": readings[0]["label"],
                    "table": markdown_table(["claim", "verdict", "numbers"], rows),
                    "rms": markdown_table(["motion"] + [short(c) for c in adaptive], rms) if rms else None})
    return out


def _variations(probes: dict, scen: list, ledger) -> dict | None:
    settings = probes.get("settings", {})
    if not settings:
        return None
    def best_in(runs, s):
        by = index(runs)
        return best(by, s)[0] if any(x == s for x, _ in by) else "-"

    rows = [[DEFAULT_LABEL] + [short(best(index(probes["default_runs"]), s)[0]) for s in scen]
            + [c["verdict"] for c in probes["default_claims"] if c["claim"] in "abc"]]
    rows += [[p["label"]] + [short(best_in(p["runs"], s)) for s in scen]
             + [c["verdict"] for c in p["claims"] if c["claim"] in "abc"] for p in settings.values()]
    rms = []
    for label, runs in [(DEFAULT_LABEL, probes["default_runs"])] + [(p["label"], p["runs"]) for p in settings.values()]:
        by = index(runs)
        rms.append([label] + [" / ".join(mm(score(by[(s, c)])) if (s, c) in by else "-"
                                         for c in ledger.value("adaptive")) for s in scen])
    return {"best": markdown_table(["variation"] + scen + ["(a)", "(b)", "(c)"], rows),
            "rms": markdown_table(["variation"] + scen, rms)}


def _probe_tables(probes: dict, scen: list, ledger) -> dict:
    out = {"variations": _variations(probes, scen, ledger), "bands": None, "events": None, "conv": None}
    lb, order = probes.get("learning_bands"), ledger.value("learning_order")
    if lb:
        def cell(s, c, b):
            v = lb["times"][s][c][b] if c in lb["times"][s] else "-"
            return "never" if v is None else v if v == "-" else f"{v:.2f}"
        rows = [[f"{b} mm"] + [" / ".join(cell(s, c, b) for c in order) for s in lb["times"]]
                + [lb["claims"][b]["verdict"]] for b in lb["bands"]]
        out["bands"] = markdown_table(["band"] + list(lb["times"]) + ["(d)"], rows)
    if probes.get("event_windows"):
        rows = [[s, f"{v['event_time']:g}", short(c)] + [mm(v[k]) if v[k] is not None else "-"
                                                        for k in ("before", "transient", "after")]
                for s, w in probes["event_windows"].items() for c, v in w.items()]
        out["events"] = markdown_table(["motion", "event (s)", "control", "before", "transient", "after"], rows)
    conv = probes.get("estimator_convergence")
    if conv:
        rows = [[short(c)] + [f"{v:.1e}" if v is not None else "-" for v in conv[c].values()] for c in conv]
        out["conv"] = markdown_table(["control"] + [f"{w} s" for w in conv[next(iter(conv))]], rows)
    return out


def report_markdown(result: dict, rel: str, ledger=LEDGER) -> str:
    """The page; figures linked by ``rel``, the figures' folder relative to the page."""
    inputs = result["inputs"]
    motor = ", ".join(f"{k} = {v:g}" for k, v in ledger.value("motor_mrac").items())
    text = render(__file__, "report.md.j2", X.FILTERS, ledger=ledger.markdown(), i=inputs, rel=rel,
                  band=f"{1e3 * inputs['band']:g}", motor=motor, start=ledger.value("convergence_start"),
                  percent=f"{100 * ledger.value('convergence_fraction'):g}",
                  signal=f"{ledger.value('learning_signal'):g}",
                  transient=f"{ledger.value('event_transient'):g}",
                  reading_labels=[r["label"] for r in result.get("readings", {}).values()],
                  verdicts=verdict_table(result, ledger), sections=_sections(result, ledger),
                  readings=_readings(result, ledger), table=table_markdown(result["runs"], ledger).rstrip("\n"),
                  figure=ledger.value("figures"), probes=result["probes"],
                  p=_probe_tables(result["probes"], inputs["scenarios"], ledger))
    return text.rstrip() + "\n"
