"""The Chapter 4 page: numbers and tables formatted here, the prose in ``report.md.j2``, the hand-written
explanations of the claims that do not hold in ``why_it_differs.md`` beside it."""
from __future__ import annotations

import math
import os
from pathlib import Path

from arm_studies.common.claims import verdict_cell
from arm_studies.common.tables import markdown_table
from arm_studies.common.templates import render

from .claims import BY_ID, CONFIRMED, lower
from .report_readings import e, p, tables
from .inputs import sampling_zero
from .probes import at, lowest, v
from .readings import LEDGER, MSE_DEFINITIONS

PROG = "python -m arm_studies.chapter4"
COMMAND = f"{PROG} --out docs/chapter4 --report docs/chapter4_report.md"


def table(header: list[str], rows: list[list]) -> str:
    return markdown_table(header, rows) + "\n"


def evidence(c: dict) -> str:
    k, d = c["claim"], c["details"]
    if k == "4.1a":
        return "; ".join(f"gain {x['gain']:g} {x['definition']}: {e(x['mse_pass2'])}" for x in d)
    if k == "4.1b":
        return "; ".join(f"gain {x['gain']:g} {x['definition']}: {e(x['mse_last'])} after {x['passes']}" for x in d)
    if k == "4.1c":
        return "; ".join(f"gain {x['gain']:g} {x['definition']}: {e(x['dynamic_pass2'])} vs {e(x['static_last'])}"
                         for x in d)
    if k == "4.2":
        return f"frozen MSE dynamic {e(d[0]['dynamic'])} vs static {e(d[0]['static'])}"
    if k == "4.3":
        return "; ".join(f"gain {x['gain']:g} {x['reference']}: RMS {e(x['dynamic'])} vs {e(x['static'])}" for x in d)
    if k == "4.4a":
        return f"settled at pass {p(d[0]['dynamic'])} (dynamic) vs {p(d[0]['static'])} (static)"
    if k == "4.4b":
        return "; ".join(f"{x['net']}: {p(x['settled'])} (claimed {x['claimed']})" for x in d)
    if k == "4.5":
        return "; ".join(f"w = {x['omega'] / math.pi:g} pi: RMS {e(x['dynamic'])} vs {e(x['static'])}" for x in d)
    return ""


def failures(solver: dict) -> str:
    parts = [f"{n}: {s['failures']} of {s['solves']} solves failed, iterations mean {s['mean_iterations']:.1f}, "
             f"max {s['max_iterations']}" for n, s in solver.items()]
    return "; ".join(parts) if parts else "-"


READING_43 = "the text's reading, with a second reference input u2 that the text does not give"


def verdict_rows(result: dict, extra: dict) -> str:
    """The verdict table: the text-reading verdict with its OCR line and the count over the readings, the
    numbers (with the baselines beside the MSE thresholds of 4.1a and 4.1b)."""
    rows = []
    for c in result["claims"]:
        cid = c["claim"]
        cell = verdict_cell(BY_ID[cid], c["verdict"], extra["alts"].get(cid),
                            **({"reading": READING_43} if cid == "4.3" else {}))
        nums = evidence(c)
        if cid in ("4.1a", "4.1b"):
            nums += f"; baselines: {extra['baselines_cell']}"
        if cid == "4.5":
            nums += f"; {extra['clipped_45']}"
        rows.append([f"({cid}) {c['statement']}", cell, nums])
    return markdown_table(["claim", "verdict", "numbers"], rows)


def tables_41(result: dict) -> dict:
    rows = []
    for r in result["example_41"]:
        for d in MSE_DEFINITIONS:
            dc, sc = r["dynamic"][d], r["static"][d]
            rows.append([f"{r['gain']:g}", d, e(dc[0]), e(at(dc, 1)), e(at(dc, 2)), e(dc[-1]), e(lowest(dc)),
                         e(at(sc, 2)), e(sc[-1]), e(lowest(sc))])
    return {"table_41": table(["gain", "MSE", "dyn pass 0", "dyn 1", "dyn 2", "dyn last", "dyn lowest", "static 2",
                               "static last", "static lowest"], rows),
            "solver_41": "; ".join(f"gain {r['gain']:g}: {failures(r['dynamic_solver'])}" for r in result["example_41"])}


def tables_42_43(result: dict, ledger) -> dict:
    r = result["example_42"]
    t42 = table(["net", "pass 0", "pass 1", "last (frozen)", "last (a-priori)", "solver"],
                [[k, e(r[k]["frozen"][0]), e(at(r[k]["frozen"], 1)), e(r[k]["frozen"][-1]), e(r[k]["a-priori"][-1]),
                  failures(r[k].get("solver", {}))] for k in ("dynamic", "static")])
    refs, skip = ledger.value("reference_43"), ledger.value("settle_skip")
    t43 = table(["gain", "reference input", "dynamic RMS", f"dynamic RMS after {skip}", "static RMS",
                 f"static RMS after {skip}", "floor hits (dyn / static)"],
                [[f"{x['gain']:g}", refs[x["reference"]], e(x["dynamic"]["rms"]), e(x["dynamic"]["rms_after"]),
                  e(x["static"]["rms"]), e(x["static"]["rms_after"]),
                  f"{x['dynamic']['floor_hits']} / {x['static']['floor_hits']}"] for x in result["example_43"]])
    return {"table_42": t42, "table_43": t43}


def tables_44_45(result: dict, ledger) -> dict:
    r, key, probes = result["example_44"], f"{ledger.value('settle_threshold'):g}", ledger.value("settle_probes")
    t44 = table(["net", f"settled ({key})"] + [f"settled ({t:g}, probe)" for t in probes]
                + ["MSE pass 0", "MSE last", "solver"],
                [[k, p(r[k]["settled"][key])] + [p(r[k]["settled"][f"{t:g}"]) for t in probes]
                 + [e(r[k]["mse"][0]), e(r[k]["mse"][-1]), failures(r[k]["solver"])] for k in ("dynamic", "static")])
    t45 = table(["w", "dynamic RMS", "dynamic max", "static RMS", "static max", "u clips (dyn / static)",
                 "floor hits (dyn / static)"],
                [[f"{x['omega'] / math.pi:g} pi", e(x["dynamic"]["rms"]), e(x["dynamic"]["max"]),
                  e(x["static"]["rms"]), e(x["static"]["max"]), f"{x['dynamic']['u_clips']} / {x['static']['u_clips']}",
                  f"{x['dynamic']['floor_hits']} / {x['static']['floor_hits']}"] for x in result["example_45"]])
    return {"table_44": t44, "table_45": t45}


def _why_41(pr: dict, ledger) -> dict:
    rows = [[x["probe"], f"{x['gain']:g}"] + [e(x["mse_pass2"][d]) for d in MSE_DEFINITIONS]
            + [e(x["mse_min"]["frozen"]), failures(x["solver"])] for x in pr.get("example_41", [])]
    fits = "; ".join(f"gain {f['gain']:g}, psi {f['psi']:g}: {e(f['linear_fit_mse'])} "
                     f"(variance of the target {e(f['target_variance'])})" for f in pr.get("example_41_static", []))
    lo, hi = ledger.value("static_mse_41") / ledger.value("about"), ledger.value("static_mse_41") * ledger.value("about")
    seeds = [[f"{x['gain']:g}", str(x["seed"])] + [e(x["static_last"][d]) for d in MSE_DEFINITIONS]
             + ["yes" if lo <= v(x["static_last"]["frozen"]) <= hi else "no"] for x in pr.get("example_41_seeds", [])]
    psi = [[f"{x['gain']:g}", d, e(x["dynamic_pass2"][d]), e(x["static_pass2"][d]), e(x["static_last"][d]),
            "yes" if lower(x["dynamic_pass2"][d], x["static_last"][d]) else "no"]
           for x in pr.get("example_41_psi_true", []) for d in MSE_DEFINITIONS]
    return {"probes_41": table(["probe", "gain", "pass 2 (frozen)", "pass 2 (a-priori)", "lowest (frozen)", "solver"],
                               rows), "fits_41": fits,
            "seeds_41": table(["gain", "seed"] + [f"MSE ({d})" for d in MSE_DEFINITIONS] + ["about 3e-3 (frozen)"],
                              seeds),
            "psi_true_41": table(["gain", "MSE", "dynamic, pass 2", "static, pass 2", "static, last",
                                  "dynamic at 2 below static at the last"], psi)}


def _why_rest(result: dict, pr: dict, ledger) -> dict:
    key, probes = f"{ledger.value('settle_threshold'):g}", ledger.value("settle_probes")
    p44 = [[label, p(x["settled"][key])] + [p(x["settled"][f"{t:g}"]) for t in probes] + [e(x["mse_last"])]
           for label, x in pr.get("example_44", {}).items()]
    T = ledger.value("period")
    return {"probes_42": table(["probe", "frozen, last", "frozen, lowest", "a-priori, last", "solver"],
                               [[x["probe"], e(x["frozen_last"]), e(x["frozen_min"]), e(x["apriori_last"]),
                                 failures(x["solver"])] for x in pr.get("example_42", [])]),
            "offline_43": table(["gain", "reference", "dynamic", "static"],
                                [[f"{x['gain']:g}", x["reference"], e(x["dynamic"]), e(x["static"])]
                                 for x in pr.get("example_43_offline", [])]),
            "probes_44": table(["probe", key] + [f"{t:g}" for t in probes] + ["last MSE"], p44),
            "offline_45": table(["w", "dynamic", "static"], [[f"{x['omega'] / math.pi:g} pi", e(x["dynamic"]),
                                                              e(x["static"])] for x in pr.get("example_45_offline", [])]),
            "clips_45": ", ".join(f"{x['dynamic']['u_clips']} / {x['static']['u_clips']}" for x in result["example_45"]),
            "half_t2": f"{T * T / 2:g}", "zero_45": f"{sampling_zero(5.0, T):.4f}"}


def why(result: dict, ledger) -> dict:
    """Which explanations the page shows (a claim that is not confirmed and has its probes), and their tables."""
    claims = {c["claim"]: c["verdict"] for c in result["claims"]}
    pr = result.get("probes") or {}
    shown = {"4.1a": claims["4.1a"] != CONFIRMED and bool(pr.get("example_41")),
             "4.1b": claims["4.1b"] != CONFIRMED and bool(pr.get("example_41_seeds")),
             "4.1c": claims["4.1c"] != CONFIRMED and bool(pr.get("example_41_psi_true")),
             "4.2": claims["4.2"] != CONFIRMED and bool(pr.get("example_42")),
             "4.3": claims["4.3"] != CONFIRMED and bool(pr.get("example_43_offline")),
             "4.5": claims["4.5"] != CONFIRMED and bool(pr.get("example_45_offline"))}
    shown["4.4"] = (claims["4.4a"] != CONFIRMED or claims["4.4b"] != CONFIRMED) and bool(pr.get("example_44"))
    return {"shown": shown, **_why_41(pr, ledger), **_why_rest(result, pr, ledger)}


def figure_folder(out: Path, report_path: Path) -> str:
    return Path(os.path.relpath(out.resolve(), report_path.parent.resolve())).as_posix()


def report_markdown(result: dict, out: Path, report_path: Path, ledger=LEDGER, rel: str | None = None) -> str:
    """The page from the study's result; ``rel``: the figures' folder as the page links it."""
    inp = result["inputs"]
    figdir = figure_folder(out, report_path) if rel is None else rel
    extra = tables(result, ledger)
    text = render(__file__, "report.md.j2", {"e": e}, e=e, command=COMMAND, inp=inp, figdir=figdir,
                  ledger=ledger.markdown(), verdicts=verdict_rows(result, extra), res=result, L=ledger.value, **extra,
                  pi=math.pi, **tables_41(result), **tables_42_43(result, ledger),
                  **tables_44_45(result, ledger), **why(result, ledger))
    return text.rstrip() + "\n"
