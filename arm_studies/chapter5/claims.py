"""The claims of Chapter 5, fixed before the runs: each a predicate over the measured numbers with its
thresholds read from the ledger. ``evaluate_*`` return the verdict row's numbers as well; a claim's
verdict is *confirmed* if it holds in every case, *partly confirmed* in some, *not confirmed* in none."""
from __future__ import annotations

import numpy as np

from arm_studies.common.claims import Claim

from .readings import ADAPTIVE_ROWS, ALL_NN_ROW, BUNDLED_STAGE, LEDGER, NN_P_ROW

VERDICTS = ("confirmed", "partly confirmed", "not confirmed")


def verdict(oks: list[bool]) -> str:
    if oks and all(oks):
        return "confirmed"
    return "partly confirmed" if any(oks) else "not confirmed"


def mm(x) -> str:
    return "n/a" if x is None else f"{1e3 * x:.3f} mm"


def _fig53(sim, th):
    oks, parts = [], []
    for rho in th["rho_53"]:
        tot = [r["total"] for r in sim[rho] if r["k"] <= th["k_53"]]
        oks.append(all(b <= a + 1e-12 for a, b in zip(tot, tot[1:])))
        parts.append(f"rho0 = {rho:g}: T(1) = {tot[0]:.2f} s, least T = {min(tot):.2f} s at k = "
                     f"{int(np.argmin(tot)) + 1}, T({len(tot)}) = {tot[-1]:.2f} s")
    return verdict(oks), "; ".join(parts)


def _fig55(sim, th):
    rho, k_max = th["rho_55"], th["k_max"]

    def spread(k):
        v = [sim[r][k - 1]["dT"] for r in rho]
        return max(v) / min(v)

    s2, s50 = spread(2), spread(k_max)
    return (verdict([s50 < s2, s50 <= th["close"]]),
            f"max/min of dT across rho0: {s2:.2f} at k = 2, {s50:.2f} at k = {k_max}")


def _theorem(grid, th):
    ok = grid["clear_agree"] == grid["clear_total"]
    return (verdict([ok, grid["agree"] == grid["total"]]),
            f"exact flows agree with (5.17) in {grid['agree']}/{grid['total']} cases, "
            f"{grid['clear_agree']}/{grid['clear_total']} where its two sides differ by {th['clear']:g}x or more")


def _schedule_end(probe, th):
    oks = [p["final_rho"] <= th["epsilon"] * th["end_tolerance"] for p in probe]
    worst = max(p["ratio_to_epsilon"] for p in probe)
    ratios = ", ".join(f"{p['ratio_to_epsilon']:.1f}" for p in probe)
    rhos = ", ".join(f"{p['rho0']:g}" for p in probe)
    return verdict(oks), f"final distance / epsilon: {ratios} (rho0 = {rhos}; worst {worst:.1f})"


def _regulation_fastest(reg, th):
    times = {k: v["settle_time"] for k, v in reg.items()}
    a = times["adaptive"]
    ok = a is not None and all(o is None or a < o for k, o in times.items() if k != "adaptive")
    return verdict([ok]), ", ".join(f"{k}: {'never' if v is None else f'{v:.2f} s'}" for k, v in times.items())


def _two_lines(reg, th):
    ks = [j["lines"] for j in reg["adaptive"]["joints"]]
    return verdict([k == th["lines"] for k in ks]), f"k per joint: {ks}"


def _share(reg, th):
    sh = [j["sliding_share"] for j in reg["adaptive"]["joints"]]
    return verdict([s >= th["share"] for s in sh]), "share per joint: " + ", ".join(f"{100 * s:.0f} %" for s in sh)


def _chattering(reg, th):
    oks, parts = [], []
    for c in (1, 5):     # the regulation reading's pairs: p = 5 and p = 1 on the same line c
        tb, ts = sum(reg[f"p=5, c={c}"]["u_total_variation"]), sum(reg[f"p=1, c={c}"]["u_total_variation"])
        oks.append(tb > ts)
        parts.append(f"c = {c}: TV(u) {tb:.0f} (p = 5) vs {ts:.0f} (p = 1)")
    return verdict(oks), "; ".join(parts)


def _load(load, th):
    before = load["adaptive"]["max_ee_after_event"]
    fixed = [v["max_ee_after_event"] for k, v in load.items() if k not in ADAPTIVE_ROWS]
    oks = []
    for row in (NN_P_ROW, ALL_NN_ROW):
        nn = load[row]["max_ee_after_event"]
        oks.append(nn < before and all(nn < f for f in fixed))
    return verdict(oks), "max EE error after the grasp: " + ", ".join(
        f"{k} {mm(load[k]['max_ee_after_event'])}" for k in load)


def _following(fol, th):
    c = fol[next(iter(th["following"]))]["after_reaching"]["rms"]
    oks = [fol[k]["after_reaching"]["rms"] < c for k in ADAPTIVE_ROWS]
    return verdict(oks), "RMS EE error after reaching: " + ", ".join(
        f"{k} {mm(fol[k]['after_reaching']['rms'])}" for k in fol)


def _stage_order(first: str, th) -> list[str]:
    """The rows of a training-stage comparison in order: the law without NN_p, each stage, the bundled NN_p."""
    return [first, *th["nn_stages"], BUNDLED_STAGE]


def _trained(stages, th):
    """M1: along the stages (the fixed line without NN_p, then each NN_p stage), each error below the one
    before it (RMS EE error over the whole run, one window for every row)."""
    keys = _stage_order(next(iter(th["following"])), th)
    rms = {k: stages[k]["windows"]["whole run"]["rms"] for k in keys}
    oks = [rms[b] < rms[a] for a, b in zip(keys, keys[1:])]
    return verdict(oks), "RMS EE error over the whole run: " + " -> ".join(f"{k} {mm(v)}" for k, v in rms.items())


def _phase_trained(stages, th):
    """T3: on tracking, joint ``phase_joint``'s RMS distance from the origin of the phase plane after the grasp
    falls with every training stage (the adaptive law without NN_p first)."""
    window, j = th["windows"][0], th["phase_joint"] - 1
    keys = _stage_order("adaptive", th)
    d = {k: stages[k]["windows"][window]["phase_rms"][j] for k in keys}
    oks = [d[b] < d[a] for a, b in zip(keys, keys[1:])]
    return verdict(oks), f"joint {j + 1}, RMS |(e1, e2)| {window}: " + " -> ".join(f"{k} {v:.4f}" for k, v in d.items())


def _networks_cut(stages, th):
    """N1: the adaptive law with NN_p against without it (rows ``adaptive + NN_p`` and ``adaptive``), on each task:
    the reaching time (the latest joint's) is shorter, and on every joint that slides in both runs the chattering
    while sliding is smaller."""
    oks, parts = [], []
    for task in ("load", "tracking", "following"):
        law, nn = stages[task]["adaptive"], stages[task][NN_P_ROW]
        oks.append(nn["reached"] < law["reached"])
        part = f"{task}: reaching {nn['reached']:.2f} s (law {law['reached']:.2f} s)"
        for i, (a, b) in enumerate(zip(law["joints"], nn["joints"])):
            if min(a["sliding_share"], b["sliding_share"]) >= th["slides"]:
                oks.append(b["tv_u_sliding_per_s"] < a["tv_u_sliding_per_s"])
                part += f", joint {i + 1} TV(u)/s sliding {b['tv_u_sliding_per_s']:.0f} (law {a['tv_u_sliding_per_s']:.0f})"
            else:
                part += (f", joint {i + 1} not compared (sliding {100 * b['sliding_share']:.0f} % with NN_p, "
                         f"{100 * a['sliding_share']:.0f} % without)")
        parts.append(part)
    return verdict(oks), "; ".join(parts)


def _exact(runs, th):
    """E1: with no model error (inertia_error 0) and p = p_small, every joint reaches its line and slides for at
    least e of the time after reaching, on regulation and model following."""
    oks, parts = [], []
    for task in ("regulation", "following"):
        m = runs[task]
        js = m["joints"]
        oks += [j["reaching_time"] is not None and j["sliding_share"] >= th["share"] for j in js]
        parts.append(f"{task}: reaching " + " / ".join("never" if j["reaching_time"] is None else
                                                       f"{j['reaching_time']:.2f} s" for j in js) +
                     ", sliding " + " / ".join(f"{100 * j['sliding_share']:.0f} %" for j in js) +
                     f", final EE {mm(m['final_ee'])}")
    return verdict(oks), "; ".join(parts)


def _order(tr, th, rows=(ALL_NN_ROW, NN_P_ROW, "adaptive"), window=None):
    window = window or th["windows"][0]
    oks, parts = [], []
    for key in rows:
        m = tr[key]["windows"][window]
        oks.append(m["max"] <= th["order_of"] and m["rms"] <= th["order_of"])
        parts.append(f"{key}: RMS {mm(m['rms'])}, max {mm(m['max'])}")
    w = tr[rows[0]]["windows"][window]
    return verdict(oks), f"{window} [{w['from']:g}, {w['to']:g}] s: " + "; ".join(parts)


def _tracking_best(tr, th, rows=ADAPTIVE_ROWS, window=None):
    window = window or th["windows"][0]
    fixed = min(tr[k]["windows"][window]["rms"] for k in th["tracking"])
    oks = [tr[a]["windows"][window]["rms"] < fixed for a in rows]
    w = tr[rows[0]]["windows"][window]
    return verdict(oks), f"RMS EE error, {window} [{w['from']:g}, {w['to']:g}] s: " + ", ".join(
        f"{k} {mm(tr[k]['windows'][window]['rms'])}" for k in tr)


def _claim(id, statement, ocr, rule, thresholds=()):
    claim = Claim(id, statement, ocr, lambda m, th: rule(m, th)[0], tuple(thresholds), VERDICTS)
    RULES[id] = rule
    return claim


RULES: dict = {}
CLAIMS = (
    _claim("S1", "Fig. 5.3: the larger k, the smaller the total time T = k dT + (k-1) dt.",
           "As it is seen from the graph, the larger the k gets, the smaller is the tot.al convergence time.",
           _fig53, ("rho_53", "k_53")),
    _claim("S2", "Fig. 5.5: although rho0 varies widely ({rho_lo:g} to {rho_hi:g}), the dT(k) curves stay "
           "very close as k grows (here: within a factor {close} at k = {k_max}).",
           "although the initial p's vary very largely, the curves stay very close to one other as k increases",
           _fig55, ("rho_55", "k_max", "close")),
    _claim("S3", "Theorem 5.2 (5.17): the steeper line reaches the epsilon neighbourhood first iff "
           "ln(rho0/eps)/(c1 c2) > x10/p.", "For two motions starting from the same initial position and continuing "
           "on two different sliding lines, with slopes Cl and C2, as depicted in Fig. 5.1,", _theorem, ("clear",)),
    _claim("S4", "The planned k lines of (5.19)-(5.20) bring the simplified system within epsilon of the origin.",
           "the sliding time until the system trajectories get to an € neighborhood of the origin",
           _schedule_end, ("epsilon", "end_tolerance")),
    _claim("R1", "Regulation (Figs. 5.10-5.11): the adaptive slope and gain bring the tool to the goal faster "
           "than the four fixed (p, c) (time to stay within {band_mm:g} mm).",
           "a plot of the enor profiles for the entire trajectory in the above five cases, shown in Fig. 5.11.a, "
           "conclusively demonstrates the advantages of the present scheme", _regulation_fastest, ("band",)),
    _claim("R2", "With e = 80 %, k = 2 sliding lines for these initial conditions.",
           "A parameter value for e of 80% was selected and the conesponding number of switching surfaces for "
           "these initial conditions is found to be k = 2.", _two_lines, ("lines",)),
    _claim("R3", "The adaptive run slides (Definition 5.1) for at least e = 80 % of the time after first "
           "reaching its line (Definition 5.2).", "A parameter value for e of 80% was selected", _share,
           ("share",)),
    _claim("R4", "Large gains chatter more (Sec. 5.2): p = 5 gives a larger total variation of u than p = 1 on "
           "the same line.", "This is not a desirable approach since large control gains yield excessive chattering "
           "around the sliding manifold.", _chattering, ("regulation",)),
    _claim("L1", "Robustness to the unknown 5.4 kg load at t = 2 s (Fig. 5.12): after NN training the adaptive "
           "law keeps the tool closer to the goal than before training and than the fixed (p, c).",
           "Figures 5.12.a aJld 5.12.b respectively show the phase plane trajectories before and after the neural "
           "network training is completed for these cases, once again conclusively demonstrating the superior "
           "performance features of the present algorithm.", _load),
    _claim("M1", "Model following (5.26) on the constant slope c = 2.2 (Figs. 5.13a-c): the controller improves "
           "as NN_p is trained (RMS EE error falls from the law without NN_p through each training stage to the "
           "bundled NN_p).", "Figures 5.13.a,b, and c show the performance of the controller as the training "
           "process progresses.", _trained, ("following", "nn_stages")),
    _claim("M2", "Model following (5.26): the adaptive law follows the sinusoidal reference models more closely "
           "than the constant slope c = 2.2 (not the text's claim: the comparison the study made for M1 before).",
           "In Fig. 5.14.a, b and care shown the corresponding phase-plane "
           "trajectories for a selected constant sliding slope of c = 2.2.", _following, ("following",)),
    _claim("T1", "Tracking (Fig. 5.16): the adaptive scheme's errors are of the order of 1e-3 m (stated here: RMS "
           "and max end-effector error below 10^-2.5 m = {order_mm:.2f} mm in the common window).",
           "It may be noted that the errors resulting from the adaptive scheme are almost negligible (of the "
           "order of 1O-3m).", _order, ("order_of", "windows")),
    _claim("T2", "Tracking: the adaptive scheme beats the fixed (p, lambda) = (8, 15) and (22, 3) (RMS EE error in the "
           "common window).",
           "the three cases of Pi = 8 and ni = 15 (ni being the sliding manifold parameter), Pi = 22 and n i = 3, "
           "and both Pi and nj's adaptively varied", _tracking_best, ("tracking", "windows")),
    _claim("T3", "Tracking (Fig. 5.17a-c): the phase plane improves as NN_p is trained (joint {phase_joint}'s RMS "
           "distance from the origin after the grasp falls from the law without NN_p through each training stage).",
           "Fig. 5.17.a, b and c show the performance on the phase-plane as the training progresses.",
           _phase_trained, ("nn_stages", "windows", "phase_joint")),
    _claim("N1", "The networks cut the reaching time and the chattering (adaptive law with NN_p against without, on "
           "regulation with the load, tracking and model following; chattering as TV(u) per second while sliding, "
           "on joints that slide at least {slides_pc:g} % of the time in both runs).",
           "This, in turn, reduces both the reaching time to the sliding manifold and the amplitude of chattering.",
           _networks_cut, ("slides",)),
    _claim("E1", "With an exact model a small p is enough (p = p_small, no inertia error: every joint reaches its "
           "line and slides at least e = 80 % of the time after reaching, on regulation and model following).",
           "If the identification of af(·,·) and bf(·) functions is exact, any small positive control gain, Pi, "
           "would be sufficient to steer the system trajectories into the sliding manifold, making the motion "
           "stable.", _exact, ("share", "p_small")),
)
BY_ID = {c.id: c for c in CLAIMS}


def statement(claim: Claim, ledger=LEDGER) -> str:
    """The claim's statement with the ledger's numbers filled in."""
    rho = ledger.value("rho_55")
    return claim.statement.format(rho_lo=rho[0], rho_hi=rho[-1], close=ledger.value("close"),
                                  k_max=ledger.value("k_max"), band_mm=ledger.value("band") * 1e3,
                                  order_mm=ledger.value("order_of") * 1e3, phase_joint=ledger.value("phase_joint"),
                                  slides_pc=100 * ledger.value("slides"))


def evaluate(claim_id: str, measured, ledger=LEDGER, **rows) -> dict:
    """The verdict row of one claim: ``id``, ``text``, ``verdict`` (through :meth:`Claim.judge`), ``numbers``;
    ``rows``: options of the rule, e.g. the rows or the window a tracking claim is judged on."""
    claim = BY_ID[claim_id]
    word, numbers = RULES[claim_id](measured, claim.threshold_values(ledger), **rows)
    if not rows:
        word = claim.judge(measured, ledger)
    return {"id": claim_id, "text": statement(claim, ledger), "verdict": word, "numbers": numbers}
