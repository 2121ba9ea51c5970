"""The Chapter 5 page: numbers and tables formatted here, the prose in ``report.md.j2`` and the
hand-written explanations of the claims that do not hold in ``why_it_differs.md`` beside it."""
from __future__ import annotations

import numpy as np

from arm_studies.common.claims import verdict_cell
from arm_studies.common.tables import markdown_table
from arm_studies.common.windows import ORACLE, UpperBound, diagnosis, upper_bound_rows
from arm_studies.common.templates import render

from .claims import BY_ID, evaluate, mm
from .readings import ADAPTIVE_ROWS, ALL_NN_ROW, BUNDLED_STAGE, DYNAMICAL_STAGE, LEDGER, NN_P_ROW

PROG = "python -m arm_studies.chapter5"
COMMAND = f"{PROG} --out docs/chapter5 --report docs/chapter5_report.md"


def _t(x):
    return "never" if x is None else f"{x:.2f}"


def _slashed(xs, fmt) -> str:
    return " / ".join(fmt(x) for x in xs)


def run_table(metrics: dict, band: float, after_event: bool = False, after_reach: bool = False) -> str:
    header = ["run", "RMS EE", "max EE", "final EE", f"settled ({band * 1e3:g} mm), s"]
    if after_event:
        header += ["max EE after grasp"]
    if after_reach:
        header += ["from (s)", "RMS after reaching", "max after reaching"]
    header += ["reaching time per joint (s)", "lines k", "sliding share", "sign changes of s /s", "TV(u)"]
    rows = []
    for name, m in metrics.items():
        row = [name, mm(m["rms_ee"]), mm(m["max_ee"]), mm(m["final_ee"]), _t(m["settle_time"])]
        if after_event:
            row.append(mm(m.get("max_ee_after_event")))
        if after_reach:
            ar = m["after_reaching"]
            row += [f"{ar['from']:.2f}", mm(ar["rms"]), mm(ar["max"])]
        js = m.get("joints")
        if js:
            row += [_slashed(js, lambda j: _t(j["reaching_time"])), _slashed(js, lambda j: str(j["lines"])),
                    _slashed(js, lambda j: f"{100 * j['sliding_share']:.0f} %"),
                    _slashed(js, lambda j: f"{j['s_sign_changes_per_s']:.0f}")]
        else:
            row += ["-", "-", "-", "-"]
        row.append(_slashed(m["u_total_variation"], lambda x: f"{x:.0f}"))
        rows.append(row)
    return markdown_table(header, rows)


def _gains(g) -> str:
    return "; ".join(f"{t} {'/'.join(f'{p:g}' for p in v)}" for t, v in g.items())


def _sensitivity(res: dict, ledger) -> tuple[dict, str]:
    """L1, T1, T2 under each reading of p_line (the adaptive rows rerun with it) and, for T1 and T2, each
    common window: each claim's verdict per reading, and the table behind the counts."""
    sens = res["sensitivity"]
    first = ledger.value("windows")[0]
    verdicts = {"L1": {k.rsplit("; ", 1)[0]: v["verdicts"]["L1"] for k, v in sens.items() if k.endswith(first)},
                "T1": {k: v["verdicts"]["T1"] for k, v in sens.items()},
                "T2": {k: v["verdicts"]["T2"] for k, v in sens.items()}}
    rows = []
    for label, v in sens.items():
        load = ", ".join(f"{mm(x)}" for x in v["numbers"]["load"].values())
        trk = ", ".join(f"{mm(x['rms'])} / {mm(x['max'])}" for x in v["numbers"]["tracking"].values())
        rows.append([label, _gains(v["p_line"]), " / ".join(v["verdicts"][c] for c in ("L1", "T1", "T2")),
                     load, trk])
    rows_named = " / ".join(ADAPTIVE_ROWS)
    table = markdown_table(["reading", "p_line (joints 1/2/3)", "verdict (L1 / T1 / T2)",
                            f"max EE after the grasp, regulation + load ({rows_named})",
                            f"tracking RMS / max EE in the window ({rows_named})"], rows)
    return verdicts, table


# The trainer readings behind the NN_p rows: the static MLP's (stages, the NN_a/NN_b rows' NN_p), the dynamical
# network's (the row adaptive + NN_p), NN_a/NN_b's.
_NN_P = ("nn_seed", "nn_p_sizes", "general_surfaces", "general_p", "general_excitation", "general_epochs", "general_lr",
         "specialized_passes", "specialized_tasks", "specialized_lr")
_DYN = ("dyn_hidden", "dyn_mu", "dyn_specialized_mu")
_ID = ("id_inputs", "id_hidden", "id_passes", "id_mu")
# The readings behind each claim's runs, beyond the thresholds the claim names (Claim.thresholds).
_SCHEDULE = ("period", "c1", "p_max", "push_time", "share", "epsilon", "c_max", "k_max", "p_line", "p_small",
             "reach_gain", "sliding_band")
_RUNS = {"S1": ("c1", "push_time", "p_max", "epsilon", "c_max", "k_max"), "S2": ("c1", "push_time", "p_max", "epsilon"),
         "S3": ("theorem_grid", "epsilon"), "S4": ("c1", "push_time", "p_max", "share", "c_max"),
         "R1": _SCHEDULE + ("regulation",), "R2": _SCHEDULE, "R3": _SCHEDULE, "R4": ("regulation", "period"),
         "L1": _SCHEDULE + ("regulation", "load_event", "nn_rows", "ab_nn_p", "nn_p_network") + _NN_P + _DYN + _ID,
         "M1": ("following", "nn_stages", "nn_rows", "period") + _NN_P,
         "M2": _SCHEDULE + ("nn_rows", "ab_nn_p", "nn_p_network") + _NN_P + _DYN + _ID,
         "T1": _SCHEDULE + ("lam1", "lam_per_slope", "tracking_event", "nn_rows", "ab_nn_p", "nn_p_network") + _NN_P
         + _DYN + _ID,
         "T2": _SCHEDULE + ("lam1", "lam_per_slope", "tracking_event", "nn_rows", "ab_nn_p", "nn_p_network",
                            "comparison") + _NN_P + _DYN + _ID,
         "T3": _SCHEDULE + ("lam1", "lam_per_slope", "tracking_event", "nn_stages", "oracle_row") + _NN_P,
         "N1": _SCHEDULE + ("nn_rows", "nn_p_network", "load_event", "tracking_event") + _NN_P[:-1] + _DYN,
         "E1": ("regulation", "following", "period")}


def rests_on(claim_id: str) -> list[str]:
    """The ledger readings a claim's verdict rests on: its thresholds and the readings of its runs."""
    out = list(BY_ID[claim_id].thresholds)
    return out + [n for n in _RUNS.get(claim_id, ()) if n not in out]


def _verdicts(res: dict, ledger) -> tuple[str, str, str]:
    """The verdict table (each claim's count over every reading it was judged under), the p_line and window
    table, and the table of the readings judged one at a time."""
    sens, table = _sensitivity(res, ledger)
    text = {c["id"]: c["verdict"] for c in res["claims"]}
    for label, verdicts in res["one_at_a_time"].items():
        for cid, word in verdicts.items():
            sens.setdefault(cid, {"the text's reading": text[cid]})[label] = word
    rows = [[f"({c['id']}) {c['text']}", verdict_cell(BY_ID[c["id"]], c["verdict"], sens.get(c["id"])),
             c["numbers"], ", ".join(f"`{n}`" for n in rests_on(c["id"]))] for c in res["claims"]]
    one = markdown_table(["reading", "verdicts (the text's reading's in brackets)"],
                         [[label, ", ".join(f"{cid} {word} ({text[cid]})" for cid, word in v.items())]
                          for label, v in res["one_at_a_time"].items()])
    return markdown_table(["claim", "verdict", "numbers", "readings it rests on"], rows), table, one


def _simple_tables(res: dict, ledger) -> str:
    shares, ch = ledger.value("shares"), res["chosen"]
    return markdown_table(["rho0"] + [f"e = {e:g}" for e in shares],
                          [[f"{rho:g}"] + [f"k = {ch[str(rho)][str(e)]['k']}, dT = {ch[str(rho)][str(e)]['dT']:.3f} s"
                                           for e in shares] for rho in ledger.value("rho_55")])


def _identification(idn: dict) -> str:
    return markdown_table(["joint", "MSE first / last pass", "RMS measured y''", "RMS prediction error",
                           "mean b^p (NN_b)", "mean 1/H_ii (model)"],
                          [[j, f"{idn['meta']['mse_per_pass'][j][0]:.3g} / {idn['meta']['mse_per_pass'][j][-1]:.3g}",
                            f"{r['rms_measured']:.3g}", f"{r['rms_error']:.3g}", f"{r['mean_b_nn']:.3f}",
                            f"{r['mean_b_model']:.3f}"] for j, r in idn["replay"].items()])


def _probe_table(pr: dict) -> str:
    return markdown_table(["run", "window", "median v (1/2/3)", "95 % v (1/2/3)", "median p (1/2/3)"],
                          [[r["run"], r["window"], _slashed(r["joints"], lambda j: f"{j['median_v']:.2f}"),
                            _slashed(r["joints"], lambda j: f"{j['p95_v']:.2f}"),
                            _slashed(r["joints"], lambda j: f"{j['median_p']:.1f}")] for r in pr["disturbance"]])


def _stage_columns(ledger) -> list[str]:
    first, fixed = ledger.value("windows")[0], next(iter(ledger.value("following")))
    return ["regulation + load: max EE after the grasp", f"tracking: RMS EE {first}", f"tracking: max EE {first}",
            "model following, adaptive: RMS EE", f"model following, {fixed}: RMS EE"]


def _stage_values(st: dict, row: str, cols: list[str], ledger, fixed_row: str | None = None) -> dict:
    """The stage table's numbers of ``row`` (``st``: the stage metrics per task, as ``nn_p_stages``)."""
    first = ledger.value("windows")[0]
    return {cols[0]: st["load"][row]["max_ee_after_event"], cols[1]: st["tracking"][row]["windows"][first]["rms"],
            cols[2]: st["tracking"][row]["windows"][first]["max"],
            cols[3]: st["following"][row]["windows"]["whole run"]["rms"],
            cols[4]: st["following, fixed line"][fixed_row or row]["windows"]["whole run"]["rms"]}


def _step_table(res: dict, ledger) -> str:
    """The rows specialized learning made, under the ledger's ``specialized_lr`` and each alternative: the stage
    table's numbers of the static MLP's stages, and the NN_a/NN_b row's (its NN_p trained at that step)."""
    cols = _stage_columns(ledger)
    first = ledger.value("windows")[0]
    readings = {f"specialized_lr = {ledger.value('specialized_lr'):g} (the ledger's)":
                (res["nn_p_stages"], {t: res[t][ALL_NN_ROW] for t in ("load", "tracking", "following")})}
    readings.update({k: (v["stages"], v["ab"]) for k, v in res["specialized_lr"].items()})
    keys = [label for label, k in ledger.value("nn_stages").items() if k > 0] + [BUNDLED_STAGE]
    rows = []
    for reading, (st, ab) in readings.items():
        rows += [[reading, k] + [mm(x) for x in _stage_values(st, k, cols, ledger).values()] for k in keys]
        rows.append([reading, ALL_NN_ROW, mm(ab["load"]["max_ee_after_event"]),
                     mm(ab["tracking"]["windows"][first]["rms"]), mm(ab["tracking"]["windows"][first]["max"]),
                     mm(ab["following"]["rms_ee"]), "-"])
    return markdown_table(["reading", "row", *cols], rows)


def _stage_tables(res: dict, ledger) -> tuple[str, str, dict]:
    """NN_p at each training stage against its oracle (upper_bound_rows), the nets on the oracle's inputs, and
    the numbers of the closing note."""
    st = res["nn_p_stages"]
    oracle = next(iter(ledger.value("oracle_row")))
    fixed = next(iter(ledger.value("following")))
    cols = _stage_columns(ledger)

    def values(row, fixed_row=None):
        return _stage_values(st, row, cols, ledger, fixed_row)

    stages = list(ledger.value("nn_stages")) + [BUNDLED_STAGE]
    bundled = BUNDLED_STAGE
    head = [["before NN training (the law alone)", "no NN_p"] + [mm(v) for v in values("adaptive", fixed).values()]]
    head += [[k, "learned"] + [mm(v) for v in values(k).values()] for k in (*stages[:-1], DYNAMICAL_STAGE)]
    rows = head + upper_bound_rows(cols, {bundled: values(stages[-1])},
                                   {bundled: [UpperBound(ORACLE, values(oracle), "w = r + p sgn(s)")]}, fmt=mm)
    table = markdown_table(["run", "kind", *cols], rows)
    against = st["against_oracle"]
    prow = []
    for task, per_stage in against.items():
        for label, joints in per_stage.items():
            prow.append([task, label, _slashed(joints, lambda j: f"{j['mean']:+.2f} ({j['oracle_mean']:+.2f})"),
                         _slashed(joints, lambda j: f"{j['d_w_d_r']:+.2f}"),
                         _slashed(joints, lambda j: f"{j['d_w_d_yd']:+.2f}"),
                         _slashed(joints, lambda j: f"{j['rms_difference']:.2f}")])
    probe = markdown_table(["task", "NN_p", "mean w (oracle's) 1/2/3", "d w / d r (oracle: +1)",
                            "d w / d y_d (oracle: -1)", "RMS difference from the oracle's w"], prow)
    diff = {label: sum(j["rms_difference"] for t in against.values() for j in t[label]) /
            sum(len(t[label]) for t in against.values()) for label in stages}
    closed = {label: values(label) for label in stages}
    approaches = all(b < a for a, b in zip(list(diff.values()), list(diff.values())[1:]))
    wrong = [(task, i + 1, j["mean"], j["oracle_mean"]) for task, t in against.items()
             for i, j in enumerate(t[BUNDLED_STAGE]) if j["mean"] * j["oracle_mean"] < 0]
    ov = values(oracle)
    best = [c for c in cols[:4] if all(ov[c] < closed[k][c] for k in stages) and ov[c] < values("adaptive", fixed)[c]]
    d_r = {label: np.mean([j["d_w_d_r"] for t in against.values() for j in t[label]]) for label in stages}
    joint1 = {label: [t[label][0]["d_w_d_r"] for t in against.values()] for label in stages}
    # L1 and T1 on the NN_p row: the bundled net, and the oracle in its place (windows.diagnosis)
    load = {**res["load"], NN_P_ROW: st["load"][BUNDLED_STAGE]}
    load_o = {**res["load"], NN_P_ROW: st["load"][oracle]}
    tr_o = {**res["tracking"], NN_P_ROW: st["tracking"][oracle]}
    l1 = [_nn_p_beats(m, ledger) for m in (load, load_o)]
    tr_l = {**res["tracking"], NN_P_ROW: st["tracking"][BUNDLED_STAGE]}
    t1 = [evaluate("T1", m, ledger, rows=(NN_P_ROW,))["verdict"] == "confirmed" for m in (tr_l, tr_o)]
    note = {"approaches": approaches, "diff": diff, "closed": closed, "cols": cols, "oracle": ov,
            "wrong_sign": wrong, "best": best, "d_r": d_r, "joint1": joint1, "names": NAMES,
            "l1": diagnosis(*l1), "t1": diagnosis(*t1),
            "j3": (against["load"][BUNDLED_STAGE][2]["mean"], against["load"][BUNDLED_STAGE][2]["oracle_mean"],
                   against["tracking"][BUNDLED_STAGE][2]["oracle_mean"]),
            "autocorr": st["training_r_autocorrelation"]}
    return table, probe, note


NAMES = {"NN_p, general learning only": "general learning only", "NN_p, 2 specialized passes": "2 passes",
         BUNDLED_STAGE: "bundled"}


def _nn_p_beats(load: dict, ledger) -> bool:
    """L1's case for the NN_p row alone: closer after the grasp than the law before training and every fixed row."""
    nn = load[NN_P_ROW]["max_ee_after_event"]
    return nn < load["adaptive"]["max_ee_after_event"] and all(
        nn < load[k]["max_ee_after_event"] for k in ledger.value("regulation"))


def _least_excited(res) -> dict | None:
    """The numbers of a sentence if the joint with the least torque in the training record is the one NN_b
    gets worst (None otherwise)."""
    idn = res["identification"]
    scales = idn["meta"]["u_scale"]
    off = {j: abs(r["mean_b_nn"] / r["mean_b_model"] - 1.0) for j, r in idn["replay"].items()}
    least, worst = min(scales, key=scales.get), max(off, key=off.get)
    if least != worst:
        return None
    return {"least": least, "scale": f"{scales[least]:.1f}", "off": f"{100 * off[least]:.0f}",
            "others": ", ".join(f"{v:.1f}" for j, v in scales.items() if j != least)}


def report(res: dict, figdir: str, ledger=LEDGER) -> str:
    verdicts, sensitivity, one_at_a_time = _verdicts(res, ledger)
    dist = _probe_table(res["probes"])
    stage_table, stage_probe, stage_note = _stage_tables(res, ledger)
    step_table = _step_table(res, ledger)
    failed = {c["id"] for c in res["claims"] if c["verdict"] != "confirmed"}
    dist_by = {r["run"] + r["window"]: r["joints"] for r in res["probes"]["disturbance"]}
    ranked = sorted(res["tracking"].items(), key=lambda kv: kv[1]["after_reaching"]["rms"])
    rp = res["identification"]["replay"]
    text = render(__file__, "report.md.j2", {"mm": mm}, res=res, figdir=figdir, command=COMMAND,
                  ledger=ledger.markdown(), verdicts=verdicts, sensitivity=sensitivity,
                  one_at_a_time=one_at_a_time, failed=failed,
                  period=ledger.value("period"), c1=ledger.value("c1"), lam1=ledger.value("lam1"),
                  p_max=f"{ledger.value('p_max'):g}", share=f"{100 * ledger.value('share'):g}",
                  p_line=_gains(res["p_line"]), push_time=ledger.value("push_time"),
                  band_mm=f"{ledger.value('band') * 1e3:g}",
                  sliding_band=f"{ledger.value('sliding_band'):g}", before_event=ledger.value("before_event"),
                  sens=res["sensitivity"], S=res["simple"]["settings"],
                  NN_P_ROW=NN_P_ROW, ALL_NN_ROW=ALL_NN_ROW, simple_table=_simple_tables(res, ledger),
                  regulation=run_table(res["regulation"], ledger.value("band")),
                  load=run_table(res["load"], ledger.value("band"), after_event=True),
                  following=run_table(res["following"], ledger.value("band"), after_reach=True),
                  tracking=run_table(res["tracking"], ledger.value("band"), after_event=True, after_reach=True),
                  ranked=ranked, identification=_identification(res["identification"]), dist=dist, ledger_phase_joint=ledger.value("phase_joint"), oracle_label=next(iter(ledger.value("oracle_row"))),
                  order_mm=f"{ledger.value('order_of') * 1e3:.3f}", stage_table=stage_table, step_table=step_table, stage_probe=stage_probe, stage_note=stage_note,
                  after=dist_by["tracking, adaptive[0.6, 2) s"], rp=rp,
                  low=[j for j, r in rp.items() if r["mean_b_nn"] < r["mean_b_model"]],
                  least_excited=_least_excited(res))
    return text.rstrip() + "\n"
