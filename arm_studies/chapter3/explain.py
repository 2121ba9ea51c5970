"""The numbers behind the "why it differs" paragraphs (``why_it_differs.md``): measured, formatted here; the
paragraphs are printed only under a claim that does not hold."""
from __future__ import annotations

import math
import re

import numpy as np

from arm_interfaces.topics import controller_node_name
from arm_runtime.engine import controller_config
from arm_studies.common.templates import render
from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.scenario import load_scenario

from .claims import best, index, score
from .readings import LEDGER


def mm(x: float) -> str:
    return "did not finish" if not math.isfinite(x) else f"{1e3 * x:.3f}"


def short(c: str) -> str:
    return {"mrac1": "control 1", "mrac2": "control 2", "mrac3": "control 3",
            "computed_torque": "computed torque", "pid": "PID"}.get(c, c)


def pct(a: float, b: float) -> str:
    """How much larger a is than b, in percent."""
    return f"{100 * (a / b - 1):.0f} %" if b > 0 and math.isfinite(a) and math.isfinite(b) else "n/a"


def change(new: float, old: float) -> str:
    return f"{100 * (new / old - 1):+.0f} %" if old > 0 and math.isfinite(new) and math.isfinite(old) else "n/a"


def cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def times(d: dict, ledger=LEDGER, never: str = "not within") -> str:
    return " / ".join(never if d["learning_time"][c] is None else f"{d['learning_time'][c]:.2f}"
                      for c in ledger.value("learning_order"))


FILTERS = {"mm": mm, "short": short, "cap": cap}


def why(which: str, ledger=LEDGER, **context) -> str:
    """The paragraphs of ``which`` (``a``, ``b``, ``c``, ``d``, ``settling``): one blank line between paragraphs."""
    text = render(__file__, "why_it_differs.md", FILTERS, which=which, ledger=ledger, mrac=mrac_numbers(ledger), inf=math.inf,
                  **context)
    return re.sub(r"\n{3,}", "\n\n", text.strip())


def mrac_numbers(ledger=LEDGER) -> dict:
    """The MRAC settings the paragraphs name: the bundled F(0) and c (3.1), the ledger's dither and learning
    signal, as the page writes them."""
    config = controller_config("mrac1", controller_node_name(ARM_JOINTS[0]))
    return {"gain": f"{config.initial_gain:g}", "c": f"{config.position_gain:g}",
            "dither": f"{ledger.value('dither')['learning_time']:g}", "signal": f"{ledger.value('learning_signal'):g}"}


def default_forgetting() -> float:
    """The bundled MRAC forgetting factor (joint 1), for the texts."""
    return controller_config("mrac1", controller_node_name(ARM_JOINTS[0])).forgetting


def convergence(conv: dict, ledger=LEDGER) -> dict:
    """The medians per window, the window in which each control's peak prediction error first falls below
    ``convergence_fraction`` of its start-up value (None: not within the last window), and whether every control
    got there within the learning signal."""
    fraction, signal = ledger.value("convergence_fraction"), ledger.value("learning_signal")
    settle, early = [], True
    for c, w in conv.items():
        first = next(iter(w.values()))
        hit = next((k for k, v in w.items() if v is not None and first and v < fraction * first), None)
        settle.append((c, hit))
        early = early and hit is not None and float(hit.split("-")[1]) <= signal + 1e-9
    return {"windows": list(conv[next(iter(conv))]), "settle": settle, "early": early,
            "rows": [(c, ["-" if v is None else f"{v:.1e}" for v in w.values()]) for c, w in conv.items()],
            "last": f"{ledger.value('estimator_windows')[-1][1]:g}", "percent": f"{100 * fraction:g}"}


def context_a(claim: dict) -> dict:
    return {"fails": [d for d in claim["details"] if not d["holds"]]}


def _forgetting_sweep(claim: dict, probes: dict, lam: float) -> dict | None:
    settings, default = probes.get("settings", {}), index(probes.get("default_runs", []))
    forgetting = [p for p in settings.values() if "forgetting" in p["overrides"]]
    if not forgetting:
        return None
    sweep = []
    for p in forgetting:
        c = next(x for x in p["claims"] if x["claim"] == "b")
        pb = index(p["runs"])
        changed = {k: ", ".join(change(score(pb[(d["scenario"], k)]), score(default[(d["scenario"], k)]))
                                for d in c["details"] if (d["scenario"], k) in default) for k in ("mrac2", "mrac1")}
        sweep.append({"label": p["label"], "holds": c["holds"], "cases": c["cases"], "changes": changed,
                      "elsewhere": ", ".join(f"{d['scenario']} {short(d['best'])}" for d in c["details"]
                                             if not d["holds"])})
    shortest = min(forgetting, key=lambda p: p["overrides"]["forgetting"])
    pb = index(shortest["runs"])
    rel = {c: np.mean([score(pb[(d["scenario"], c)]) / score(default[(d["scenario"], c)])
                       for d in claim["details"] if (d["scenario"], c) in default]) for c in ("mrac1", "mrac2")}
    return {"scenarios": ", ".join(d["scenario"] for d in claim["details"]), "rows": sweep,
            "helps_2": bool(rel["mrac2"] < rel["mrac1"])}


def context_b(claim: dict, probes: dict, ledger=LEDGER) -> dict | None:
    fails = [d for d in claim["details"] if not d["holds"]]
    if not fails:
        return None
    lam = default_forgetting()
    noise = []
    for p in probes.get("settings", {}).values():
        if p["noise"]:
            c = next(x for x in p["claims"] if x["claim"] == "b")
            noise.append({"label": p["label"], "holds": c["holds"], "cases": c["cases"],
                          "wins": ", ".join(d["scenario"] for d in c["details"] if d["holds"])})
    conv = probes.get("estimator_convergence", {})
    return {"lam": f"{lam:g}", "memory": f"{1 / (1 - lam):.0f}",
            "fails": [(d, pct(d["winner_rms_ee_error"], d["best_rms_ee_error"])) for d in fails],
            "conv": convergence(conv, ledger) if conv else None, "sweep": _forgetting_sweep(claim, probes, lam),
            "noise": noise}


def context_c(claim: dict, probes: dict, readings: dict, ledger=LEDGER) -> dict | None:
    fails = [d for d in claim["details"] if not d["holds"]]
    if not fails:
        return None
    cases, adaptive = [], ledger.value("adaptive")
    for d in fails:
        s, w = d["scenario"], probes.get("event_windows", {}).get(d["scenario"])
        case = {"d": d, "pct": pct(d["winner_rms_ee_error"], d["best_rms_ee_error"]), "w": None, "others": []}
        if w:
            key = lambda part: (lambda c: w[c][part] if w[c][part] is not None else math.inf)  # noqa: E731
            case["w"] = {"te": f"{next(iter(w.values()))['event_time']:g}",
                         "parts": "; ".join(f"{short(c)} {mm(v['before'] or 0)} / {mm(v['transient'] or 0)} / "
                                            f"{mm(v['after'] or 0)}" for c, v in w.items()),
                         "best_after": min(w, key=key("after")), "best_transient": min(w, key=key("transient")),
                         "failure": _failure(s, w, ledger)}
        for r in list(readings.values())[1:]:
            pb = index(r["runs"])
            if all((s, c) in pb for c in adaptive):
                case["others"].append({"label": r["label"], "best": best(pb, s)[0],
                                       "nums": ", ".join(f"{short(c)} {mm(score(pb[(s, c)]))}" for c in adaptive)})
        cases.append(case)
    return {"cases": cases}


def _failure(scenario: str, w: dict, ledger) -> dict | None:
    """A power failure's length and how far apart the controls' errors over its transient are: ``alike`` when
    the largest is at most ``alike`` times the smallest."""
    events = [e for e in load_scenario(scenario).events_spec if e["type"] == "power_failure"]
    transient = {c: v["transient"] for c, v in w.items() if v["transient"] is not None}
    if not events or not transient or min(transient.values()) <= 0:
        return None
    hi, lo = max(transient, key=transient.get), min(transient, key=transient.get)
    return {"ms": f"{1e3 * int(events[0].get('samples', 1)) * ledger.value('period'):g}",
            "alike": transient[hi] <= ledger.value("alike") * transient[lo], "hi": hi, "lo": lo,
            "hi_mm": mm(transient[hi]), "lo_mm": mm(transient[lo]), "ratio": f"{transient[hi] / transient[lo]:.1f}"}


def _no_later(details) -> tuple[int, int]:
    both = [d for d in details if None not in (d["learning_time"]["mrac1"], d["learning_time"]["mrac2"])]
    return sum(d["learning_time"]["mrac1"] <= d["learning_time"]["mrac2"] for d in both), len(details)


def _median_time(ms: list[dict], controller: str) -> float | None:
    """The median convergence time of ``controller``'s runs (inf: not within; None: no run)."""
    v = [math.inf if m.get("convergence_time") is None else m["convergence_time"]
         for m in ms if m["controller"] == controller]
    return float(np.median(v)) if v else None


def context_d(claim: dict, probes: dict, ledger=LEDGER) -> dict:
    """Why (d), measured as the text measures it (convergence within the learning signal), fails."""
    details = claim["details"]
    n, total = _no_later(details)
    parts = []
    for p in probes.get("learning_window", {}).values():
        c = p["claim"]
        k, m = _no_later(c["details"])
        parts.append({"p": p, "c": c, "no_later": k, "total": m,
                      "medians": [(x, _median_time(p["runs"], x)) for x in ledger.value("learning_order")]})
    window = probes.get("learning_window", {})
    return {"ties": [(d, times(d, ledger).split(" / ")[0]) for d in details if d["tie"]],
            "others": [(d, times(d, ledger)) for d in details if not d["tie"] and not d["holds"]],
            "no_later": n, "total": total,
            "same": sum(d["learning_time"]["mrac1"] == d["learning_time"]["mrac2"] for d in details),
            "window": parts, "percent": f"{100 * ledger.value('convergence_fraction'):g}",
            "slow": ", ".join(p["label"] for p in window.values()
                              if all(m.get("convergence_time") is None for m in p["runs"]))}


def _first_to_settle(case: dict) -> str | None:
    """The control with the strictly shortest learning time in a claim-(d) case (None if none is)."""
    lts = {c: math.inf if v is None else v for c, v in case["learning_time"].items()}
    first = min(lts, key=lts.get)
    return first if math.isfinite(lts[first]) and sum(v == lts[first] for v in lts.values()) == 1 else None


def context_settling(claim: dict, probes: dict, ledger=LEDGER) -> dict:
    """Why (d) measured by the band metric (settling after events) fails."""
    ties = [d for d in claim["details"] if d["tie"]]
    others = [d for d in claim["details"] if not d["tie"] and not d["holds"]]
    with_event = [d["scenario"] for d in others if d["scenario"] in probes.get("event_windows", {})]
    lb = probes.get("learning_bands", {})
    bands = [{"band": b, "c": c, "fastest": sum(1 for d in c["details"] if _first_to_settle(d) == "mrac1")}
             for b, c in lb.get("claims", {}).items()]
    conv = probes.get("estimator_convergence", {})
    return {"band": f"{1e3 * ledger.value('band'):g}",
            "zero": ", ".join(d["scenario"] for d in ties if d["learning_time"]["mrac1"] == 0),
            "same": ", ".join(f"{d['scenario']} ({d['learning_time']['mrac1']:.2f} s)" for d in ties
                              if d["learning_time"]["mrac1"] not in (0, None)),
            "ties": ties, "others": "; ".join(f"{d['scenario']} {times(d, ledger, 'never')}" for d in others),
            "with_event": ", ".join(with_event),
            "without": ", ".join(d["scenario"] for d in others if d["scenario"] not in with_event),
            "bands": bands, "fastest_total": sum(b["fastest"] for b in bands),
            "conv": convergence(conv, ledger) if conv else None}
