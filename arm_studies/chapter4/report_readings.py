"""The tables of the Chapter 4 page that issue 23 added: the claims under every reading of the inputs,
the evidence per reading, the baselines beside every MSE threshold, the start state, the settled pass
over thresholds and caps, and the upper bounds of the learned rows (prose in ``report.md.j2``)."""
from __future__ import annotations

import math

from arm_studies.common.claims import sensitivity_table
from arm_studies.common.tables import markdown_table
from arm_studies.common.windows import CONVERGED, UpperBound, diagnosis, upper_bound_table

from .claims import NOT_EVALUABLE, lower, verdict
from .probes import v
from .readings import LEDGER

SPAN = "; "


def e(x) -> str:
    """A number for the page; None (non-finite in metrics.json) is inf."""
    if isinstance(x, int) and not isinstance(x, bool):
        return str(x)
    x = v(x)
    return "inf" if not math.isfinite(x) else f"{x:.2e}"


def p(x) -> str:
    """A pass number; None: never."""
    return "never" if x is None else str(x)


def alternatives(result: dict, ledger=LEDGER) -> dict:
    """Each claim's verdict per reading (the text's reading first), for the verdict cells' counts."""
    rd = result["readings"]
    out = {"4.1a": dict(rd["verdicts_41a"])}
    for cid in ("4.1b", "4.1c", "4.3"):
        out[cid] = {r["label"]: r["verdicts"][cid] for r in rd["rows"]}
    for cid in ("4.4a", "4.4b"):
        out[cid] = {r["label"].split(",")[0]: r["verdicts"][cid] for r in rd["rows"] if cid in r["verdicts"]}
    ex42 = result["example_42"]
    out["4.2"] = {"evaluable_42 = False (the text gives no input, no steps)": NOT_EVALUABLE,
                  f"evaluable_42 = True, steps {ledger.value('dyn_mu_41')}":
                      verdict([{"holds": lower(ex42["dynamic"]["frozen"][-1], ex42["static"]["frozen"][-1])}])}
    for x in (result.get("probes") or {}).get("example_42", []):
        out["4.2"][f"evaluable_42 = True, {x['probe']}"] = verdict([{"holds": lower(x["frozen_last"],
                                                                                    ex42["static"]["frozen"][-1])}])
    return out


def evidence_table(result: dict) -> str:
    rows = [[x["example"], x["reading"], x["form"] or "-", f"{x['span'][0]:.3g} .. {x['span'][1]:.3g}",
             ", ".join(x["above_nyquist"]) or "-", ", ".join(x["vanishing"]) or "-", x["distinct_values"],
             "-" if x["period"] is None else x["period"]] for x in result["readings"]["evidence"]]
    return markdown_table(["example", "r_k", "Example 4.1's last term", "r_k spans", "terms above Nyquist",
                           "terms 0 at every sample", "distinct input values", "period (samples)"], rows)


def readings_table(result: dict) -> str:
    """The claims that depend on the input readings, one row per reading, with the numbers behind them."""
    rows = []
    for r in result["readings"]["rows"]:
        vs = r["verdicts"]
        nums = SPAN.join(f"gain {g}: dynamic pass 2 {e(x['frozen'])} / {e(x['a-priori'])}, static last "
                         f"{e(r['static_last'][g])}" for g, x in r["pass2"].items())
        if "settled_44" in r:
            nums += f"{SPAN}4.4 settled {p(r['settled_44']['dynamic'])} / {p(r['settled_44']['static'])}"
        rows.append([r["label"], vs["4.1b"], vs["4.1c"], vs["4.3"], vs.get("4.4a", "(as the product row)"),
                     vs.get("4.4b", "(as the product row)"), nums])
    return markdown_table(["reading", "(4.1b)", "(4.1c)", "(4.3)", "(4.4a)", "(4.4b)",
                           "numbers (MSE frozen / a-priori; settled dynamic / static)"], rows)


def starts_table(result: dict) -> str:
    """Example 4.1's dynamic net at pass 2 under every reading and start state, with its baselines."""
    rows = []
    for r in result["readings"]["starts_41"]:
        b = r["baselines"]
        rows.append([r["reading"], r["form"], f"{r['gain']:g}", f"{r['u0']:g}", e(r["frozen"][2]), e(r["a-priori"][2]),
                     e(b["repeat_last"]), e(b["least_squares"]["frozen"]), e(b["least_squares"]["a-priori"][-1]),
                     f"{r['solver']['failures']} of {r['solver']['solves']}"])
    return markdown_table(["r_k", "last term", "gain", "u(0)", "dynamic pass 2 (frozen)", "(a-priori)",
                           "repeat last", "least squares (frozen)", "least squares (a-priori, pass 2)",
                           "failed solves"], rows)


def text_baselines(result: dict, ledger=LEDGER) -> dict:
    """The baselines of the text's reading (u(0) = 0) per gain, and the verdict rows' sentence of them."""
    rk, form = ledger.value("r_k"), ledger.value("input_form_41")
    out = {}
    for r in result["readings"]["starts_41"]:
        if r["reading"] == rk and r["form"] == form and r["u0"] == ledger.value("start_states")[0]:
            out[f"{r['gain']:g}"] = r["baselines"]
    cells = SPAN.join(f"gain {g}: repeat last {e(b['repeat_last'])}, least squares {e(b['least_squares']['frozen'])} "
                      f"(frozen) / {e(b['least_squares']['a-priori'][-1])} (a-priori, pass 2)" for g, b in out.items())
    rows = [[g, e(b["repeat_last"]), e(b["least_squares"]["frozen"]), e(b["least_squares"]["a-priori"][0]),
             e(b["least_squares"]["a-priori"][-1]), b["n_parameters"]] for g, b in out.items()]
    table = markdown_table(["gain", "repeat last", "least squares (frozen)", "least squares (a-priori, pass 1)",
                            "(a-priori, pass 2)", "parameters"], rows)
    other = SPAN.join(f"{r['reading']}, gain {r['gain']:g}: {e(r['baselines']['least_squares']['frozen'])}"
                      for r in result["readings"]["starts_41"] if r["reading"] != rk and r["form"] == form
                      and r["u0"] == ledger.value("start_states")[0])
    target = ledger.value("mse_target_41")
    below = SPAN.join(f"{r['reading']}, {r['form']}, gain {r['gain']:g}: {e(r['baselines']['repeat_last'])}"
                      for r in result["readings"]["starts_41"]
                      if r["u0"] == ledger.value("start_states")[0] and r["baselines"]["repeat_last"] < target)
    return {"baselines_cell": cells, "baselines_table": table, "ls_other": other, "trivial_below": below}


def upper_bounds_41(result: dict, ledger=LEDGER) -> dict:
    conv, target = result["readings"]["converged"], ledger.value("mse_target_41")
    learned, bounds, passing = {}, {}, []
    for r in result["example_41"]:
        g = f"{r['gain']:g}"
        for kind, p in (("dynamic", 2), ("static", len(r["static"]["frozen"]) - 1)):
            c = conv[f"4.1 {kind} {g}"]
            label = f"{kind}, gain {g}, pass {p}"
            learned[label] = {"frozen": v(r[kind]["frozen"][p]), "a-priori": v(r[kind]["a-priori"][p])}
            note = f"{'stopped' if c['stopped'] else 'cap'} at pass {c['passes']}, lowest a-priori at {c['lowest_at']}"
            bounds[label] = [UpperBound(CONVERGED, {"frozen": v(c["frozen_last"]), "a-priori": v(c["apriori_lowest"])},
                                        note)]
            if kind == "dynamic":
                passing.append(diagnosis(min(learned[label].values()) < target,
                                         min(bounds[label][0].values.values()) < target))
    return {"upper_41": upper_bound_table(["frozen", "a-priori"], learned, bounds, fmt=e),
            "diagnosis_41": SPAN.join(f"gain {r['gain']:g}: {d}" for r, d in zip(result["example_41"], passing))}


def upper_bounds_44(result: dict) -> str:
    conv, r = result["readings"]["converged"], result["example_44"]
    learned, bounds = {}, {}
    for kind in ("dynamic", "static"):
        c = conv[f"4.4 {kind}"]
        label = f"{kind}, cap {r[kind]['passes']}"
        learned[label] = {"passes": r[kind]["passes"], "MSE": v(r[kind]["mse"][-1]), "weight change": r[kind]["changes"][-1]}
        bounds[label] = [UpperBound(CONVERGED, {"passes": c["passes"], "MSE": v(c["frozen_last"]),
                                                "weight change": c["change_last"]},
                                    f"{'error stopped falling' if c['stopped'] else 'cap reached, still falling'}")]
    return upper_bound_table(["passes", "MSE", "weight change"], learned, bounds,
                             fmt=lambda x: str(x) if isinstance(x, int) else f"{x:.2e}")


def settling_tables(result: dict, ledger=LEDGER) -> dict:
    """Example 4.4's settled pass over thresholds and caps, the start state, and the relative weight change
    at some passes (how far from the threshold the settled pass is)."""
    st, r = result["readings"]["settled_table"], result["example_44"]
    rows = [[kind, cap] + [p(s) for s in row.values()] for kind, table in st.items() for cap, row in table.items()]
    ths = [f"{t:g}" for t in ledger.value("settle_thresholds")]
    for s in result["readings"]["starts_44"]:
        rows += [[f"dynamic, u(0) = {s['u0']:g}", cap] + [p(x) for x in row.values()] for cap, row in s["settled"].items()]
    n = len(r["dynamic"]["changes"])
    marks = sorted({p for p in (1, 2, 5, 10, 14, 25, 50, 55, 100, 150, 190, 194, 195, 199, 200) if p <= n} | {n})
    changes = [[f"{p}"] + [f"{r[k]['changes'][p - 1]:.2e}" for k in ("dynamic", "static")]
               + [e(r[k]["mse"][p]) for k in ("dynamic", "static")] for p in marks]
    dyn = r["dynamic"]["changes"]
    above = [i + 1 for i, c in enumerate(dyn) if c >= ledger.value("settle_threshold")]
    return {"settled_grid": markdown_table(["net", "cap"] + [f"threshold {t}" for t in ths], rows),
            "changes_44": markdown_table(["pass", "weight change, dynamic", "static", "MSE, dynamic", "static"],
                                         changes),
            "last_above_44": above[-1] if above else 0, "above_count_44": len(above)}


def verdict_numbers_45(result: dict, ledger=LEDGER) -> str:
    K = ledger.value("samples_42")
    return SPAN.join(f"w = {x['omega'] / math.pi:g} pi: command at the limit in {100 * x['dynamic']['u_clips'] / K:.0f} % "
                     f"(dynamic) and {100 * x['static']['u_clips'] / K:.0f} % (static) of the samples"
                     for x in result["example_45"])


def sensitivity(alts: dict, cid: str) -> str:
    return sensitivity_table(alts[cid])


def tables(result: dict, ledger=LEDGER) -> dict:
    """Every table and number of the readings sections, for the template."""
    alts = alternatives(result, ledger)
    return {"alts": alts, "evidence_table": evidence_table(result), "readings_table": readings_table(result),
            "starts_table": starts_table(result), "sensitivity_41a": sensitivity(alts, "4.1a"),
            "sensitivity_42": sensitivity(alts, "4.2"), "upper_44": upper_bounds_44(result),
            "clipped_45": verdict_numbers_45(result, ledger), **text_baselines(result, ledger),
            **upper_bounds_41(result, ledger), **settling_tables(result, ledger)}
