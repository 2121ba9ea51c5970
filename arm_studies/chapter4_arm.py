"""The arm of Chapter 4 (Sec. 4.5, Tables 4.1-4.2, Fig. 4.19) as one command.

::

    python -m arm_studies.chapter4_arm --out docs/chapter4_arm --report docs/chapter4_arm_report.md

runs, with the in-process engine (the closed loop the ROS graph runs, bit for
bit), the decentralized ``dnn`` controller with the bundled trained networks
(``arm_train_dnn``) and, on the same runs, the static-network baseline, MRAC
controls 1 and 2 and computed torque, on the training reference tracked from a
mismatched start (``dnn_mismatch``) and on the Chapter 3 motions, and writes:

* ``metrics.json``: every run's RMS and maximum end-effector error after
  0.2 s, saturations, the dnn diagnostics (floor hits, equilibrium failures,
  held commands), the verdict and the probes;
* ``dnn_mismatch_joints.png``: desired and actual joint positions under dnn
  (Fig. 4.19's content); ``<scenario>.png``: the end-effector error of every
  controller.

``--report`` writes the page. The verdict is computed by :func:`verdict` from
the metrics, against the criterion :data:`CLOSELY` stated below and on the
page. Output is deterministic (no wall times are written).
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from arm_studies.fresh_run import differs, report_check
from arm_studies.jsonable import finite
from arm_graph.plotting import plot_comparison
from arm_runtime import train_dnn
from nn_controllers.dnn import DnnConfig, default_weights_file
from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.arm import DEFAULT_EFFORT_LIMITS
from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.metrics import ee_error
from stanford_arm_sim.scenario import load_scenario

T = 0.01
JOINTS = ARM_JOINTS
AFTER = 0.2            # s: "after the first 0.2 seconds" (Sec. 4.5)
MAIN = "dnn_mismatch"
MOTIONS = ("parabolic", "step", "effective_inertia", "coupling_inertia", "unknown_load", "power_failure")
# label -> (controller type, overrides)
CONTROLLERS = {
    "dnn": ("dnn", {}),
    "dnn static": ("dnn", {"network": "static"}),
    "mrac1": ("mrac1", {}),
    "mrac2": ("mrac2", {}),
    "computed_torque": ("computed_torque", {}),
}
# Probes: on-line learning on: the dynamical nets with plain LMS (4.8)-(4.11) and with normalized LMS
# at the default step 0.01 and at 0.05; the static nets with back-propagation.
PROBES = {
    "dnn + on-line LMS, plain": ("dnn", {"online_learning": True, "normalized_lms": False}),
    "dnn + on-line LMS, normalized": ("dnn", {"online_learning": True}),
    "dnn + on-line LMS, normalized, mu = 0.05": ("dnn", {"online_learning": True, "mu1": 0.05, "mu2": 0.05,
                                                       "mu3": 0.05}),
    "dnn static + on-line backprop, normalized": ("dnn", {"network": "static", "online_learning": True}),
}
# The sensitivity probe: the same run from a start moved by this much on every joint (rad, m).
NUDGE = 1e-9
SENSITIVE = ("dnn", "dnn static", "mrac2")
# What "the joint outputs closely follow the required patterns after the first 0.2 s" is tested as,
# on dnn_mismatch: after t = 0.2 s the end-effector error stays below 10 % of the initial end-effector
# mismatch (max) and its RMS below 2 % of it, with no saturated sample after 0.2 s.
CLOSELY = {"max_fraction": 0.10, "rms_fraction": 0.02}
CLOSELY_TEXT = ("after t = 0.2 s, the maximum end-effector error is at most 10 % of the initial end-effector "
                "mismatch and its RMS at most 2 % of it, with no saturated sample after 0.2 s; "
                "confirmed if all hold, partly if the RMS condition holds but not the maximum, "
                "not confirmed otherwise")


class _Recording:
    """A dnn controller whose one-step prediction errors e(k) = q'(k) - y^(k) are kept per sample."""

    def __init__(self, law):
        self.law, self.joints, self.centralized = law, law.joints, False
        self.errors: list[float] = []

    def reset(self, obs):
        self.law.reset(obs)

    def step(self, obs):
        out = self.law.step(obs)
        self.errors.append(float(out.diagnostics["prediction_error"]))
        return out


def run(scenario: str, controller: str, overrides: dict, nudge: float = 0.0):
    """One run; ``nudge``: added to the start position of every joint (rad, m), for the sensitivity probe."""
    sc = load_scenario(scenario)
    if nudge:
        sc = dataclasses.replace(sc, initial_position=sc.initial_position + nudge)
    cs = build_controllers(controller, JOINTS, T, overrides=overrides)
    diag = {"floor_hits": 0, "equilibrium_failures": 0, "held_commands": 0}
    if controller != "dnn":
        return run_closed_loop(sc, cs), diag
    rec = [_Recording(c) for c in cs]
    log = run_closed_loop(sc, rec)
    k0 = int(round(AFTER / T))
    for c in cs:
        diag["floor_hits"] += c.floor_hits
        diag["equilibrium_failures"] += c.model.equilibrium_failures
        diag["held_commands"] += c.held_commands
    # One-step prediction error of the identified models along the run (from sample 1 on), per joint.
    with np.errstate(over="ignore"):       # a diverging probe's errors overflow: inf, not a warning
        diag["prediction_rms"] = [float(np.sqrt(np.mean(np.square(r.errors[1:])))) for r in rec]
        diag["prediction_rms_after"] = [float(np.sqrt(np.mean(np.square(r.errors[k0:])))) for r in rec]
    diag["prediction_median_after"] = [float(np.median(np.abs(r.errors[k0:]))) for r in rec]
    diag["floor_hits_per_joint"] = [c.floor_hits for c in cs]
    return log, diag


def metrics_of(log, diag: dict) -> dict:
    ok = np.all(np.isfinite(log.position), axis=1)
    ee = ee_error(log.position[ok], log.ref_position[ok])
    k0 = int(round(AFTER / T))
    after = ee[k0:]
    sat_after = int(np.sum(np.abs(log.effort[k0 + 1:]) >= 0.999 * np.array(DEFAULT_EFFORT_LIMITS[:3])))
    out = {"status": log.status, "initial_ee_error": float(ee[0]),
           "time_of_max_after": float((k0 + int(np.argmax(after))) * T) if after.size else math.nan,
           "rms_ee_after": float(np.sqrt(np.mean(after**2))) if after.size else math.nan,
           "max_ee_after": float(after.max()) if after.size else math.nan,
           "rms_ee_all": float(np.sqrt(np.mean(ee**2))), "saturations": [int(s) for s in log.saturations],
           "saturated_samples_after": sat_after,
           "max_joint_error_after": np.max(np.abs(log.position[ok][k0:] - log.ref_position[ok][k0:]),
                                           axis=0).tolist()}
    out.update(diag)
    return out


def verdict(m: dict) -> dict:
    """The claim of Sec. 4.5 on dnn_mismatch under dnn, against :data:`CLOSELY`."""
    e0 = m["initial_ee_error"]
    max_ok = m["status"] == "finished" and m["max_ee_after"] <= CLOSELY["max_fraction"] * e0
    rms_ok = m["status"] == "finished" and m["rms_ee_after"] <= CLOSELY["rms_fraction"] * e0
    sat_ok = m["saturated_samples_after"] == 0
    if max_ok and rms_ok and sat_ok:
        word = "confirmed"
    elif rms_ok:
        word = "partly"
    else:
        word = "not confirmed"
    return {"verdict": word, "max_ok": max_ok, "rms_ok": rms_ok, "no_saturation_after": sat_ok,
            "max_limit": CLOSELY["max_fraction"] * e0, "rms_limit": CLOSELY["rms_fraction"] * e0}


def plot_joints(log, path) -> None:
    from arm_graph.plotting import _save_compact
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 7), layout="constrained")
    units = ("rad", "rad", "m")
    for i, joint in enumerate(JOINTS):
        ax = fig.add_subplot(3, 1, i + 1)
        ax.plot(log.t, log.ref_position[:, i], "k--", lw=1.0, label="desired")
        ax.plot(log.t, log.position[:, i], lw=1.2, label="dnn")
        ax.axvline(AFTER, color="gray", lw=0.8, ls=":")
        ax.set_ylabel(f"{joint} ({units[i]})")
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(loc="upper right")
    ax.set_xlabel("t (s)")
    fig.suptitle("dnn on dnn_mismatch: desired and actual joint positions (cf. Fig. 4.19)")
    _save_compact(fig, path)


def study(out: Path, progress: bool = True, motions=MOTIONS) -> dict:
    """Every run; ``motions``: the Chapter 3 scenarios besides dnn_mismatch (all by default)."""
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    motions = tuple(motions)
    for scenario in (MAIN,) + motions:
        logs = {}
        for label, (ctl, ov) in list(CONTROLLERS.items()) + (list(PROBES.items()) if scenario == MAIN else []):
            log, diag = run(scenario, ctl, ov)
            results.setdefault(scenario, {})[label] = metrics_of(log, diag)
            if label in CONTROLLERS:
                logs[label] = log
            if progress:
                m = results[scenario][label]
                print(f"{scenario:18s} {label:30s} {m['status']:9s} RMS after 0.2 s {1e3 * m['rms_ee_after']:9.3f} mm",
                      file=sys.stderr)
        if scenario == MAIN:
            plot_joints(logs["dnn"], out / f"{MAIN}_joints.png")
        plot_comparison(logs, out / f"{scenario}.png", title=f"{scenario}: end-effector error")
    doc = {"after_s": AFTER, "criterion": CLOSELY_TEXT, "motions": list(motions), "controllers": {k: [c, o] for k, (c, o) in CONTROLLERS.items()},
           "probes": {k: [c, o] for k, (c, o) in PROBES.items()}, "runs": results,
           "verdict": verdict(results[MAIN]["dnn"]),
           "verdict_static": verdict(results[MAIN]["dnn static"]),
           "sensitivity": {"nudge": NUDGE, "runs": {
               sc: {label: metrics_of(*run(sc, *CONTROLLERS[label], nudge=NUDGE)) for label in SENSITIVE}
               for sc in (MAIN,) + motions}},
           "no_recurrence": no_recurrence((MAIN,) + motions)}
    (out / "metrics.json").write_text(json.dumps(finite(doc), indent=1, allow_nan=False) + "\n")
    return doc


@functools.lru_cache(maxsize=1)
def _no_recurrence_weights() -> str:
    """The weights file of the W = 0 probe (deterministic: trained once per process)."""
    config = train_dnn.config_from()
    config["w0"], config["mu"] = 0.0, (config["mu"][0], 0.0, config["mu"][2])
    return train_dnn.render(train_dnn.build_document(config))


def no_recurrence(scenarios) -> dict:
    """The probe "W = 0": the dynamical nets trained by the same command with W(0) = 0 and mu2 = 0, so
    that W stays 0 and each net is the linear map c^T B z of its inputs (output c^T u*); then the same runs."""
    text = _no_recurrence_weights()
    doc = json.loads(text)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "no_recurrence.json"
        path.write_text(text)
        runs = {sc: metrics_of(*run(sc, "dnn", {"weights_file": str(path)})) for sc in scenarios}
    return {"command": doc["command"],
            "training_mse": {j: doc["joints"][j]["training"]["dynamic"]["mse_after_training"] for j in JOINTS},
            "runs": runs}


def _mm(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{1e3 * x:.2f}"


def _why(doc: dict) -> str:
    """Probes of the verdict: where the error peaks, how well the identified models predict along the run."""
    runs = doc["runs"]
    m, st = runs[MAIN]["dnn"], runs[MAIN]["dnn static"]
    train = json.loads(default_weights_file().read_text())["joints"]
    rms_train = {kind: [math.sqrt(train[j]["training"][kind]["mse_after_training"]) for j in JOINTS]
                 for kind in ("dynamic", "static")}
    def fmt(xs, unit="rad"):
        return ", ".join(f"{x:.4f} {unit if i < 2 else unit.replace('rad', 'm')}" for i, x in enumerate(xs))

    return (f"Probes. Under dnn the largest end-effector error after 0.2 s is at t = {m['time_of_max_after']:.2f} s "
            f"(largest errors of joints 1-3 after 0.2 s: {fmt(m['max_joint_error_after'])}). The identified "
            f"models' one-step velocity prediction error along this run, RMS per joint after 0.2 s: dynamical nets "
            f"{fmt(m['prediction_rms_after'], 'rad/s')}, static nets {fmt(st['prediction_rms_after'], 'rad/s')}; on "
            f"the training data after training: dynamical {fmt(rms_train['dynamic'], 'rad/s')}, static "
            f"{fmt(rms_train['static'], 'rad/s')}; median absolute prediction error after 0.2 s: dynamical "
            f"{fmt(m['prediction_median_after'], 'rad/s')}, static {fmt(st['prediction_median_after'], 'rad/s')}; "
            f"psi floor hits per joint: dynamical {m['floor_hits_per_joint']}, static {st['floor_hits_per_joint']} "
            f"(the floor is {100 * DnnConfig().psi_min / train['joint_3']['scaling']['psi_scale']:.0f} % of joint 3's "
            "least-squares input gain psi_0: a psi^ under it is far from the data). With (4.20) the velocity error of each sample is the model's prediction "
            "error, so the ranking of the two kinds of nets in tracking follows the ranking of their prediction "
            "errors; the dissertation's finding that the dynamical network identifies better than the static one "
            "(Examples 4.1-4.5) does not carry over to the arm here, with the training of `arm_train_dnn`.")


def report(doc: dict, out: Path, path: Path, rel: str | None = None) -> str:
    """Write the page to ``path``; ``rel``: the figures' folder as the page links it (default: ``out``
    relative to the page's folder)."""
    rel = os.path.relpath(out, path.parent) if rel is None else rel
    runs = doc["runs"]
    motions = tuple(doc["motions"])
    v = doc["verdict"]
    m = runs[MAIN]["dnn"]
    lines = [
        "# Chapter 4 on the arm: the decentralized `dnn` controller (Sec. 4.5, Tables 4.1-4.2)",
        "",
        "Generated by `python -m arm_studies.chapter4_arm --out docs/chapter4_arm --report "
        "docs/chapter4_arm_report.md` (`make chapter4-arm`); every number below comes from that command, the "
        "verdict from `verdict()` in `arm_studies/chapter4_arm.py`. The networks are the bundled "
        "`nn_controllers/config/dnn_weights.json`, regenerated byte for byte by `arm_train_dnn` "
        "(`arm_train_dnn --check`).",
        "",
        "## What runs",
        "",
        "Per joint i, NN_phi_i and NN_psi_i are dynamical networks (Sec. 4.2) with the delays of Table 4.1 "
        "((2,2,0,2,2,1), (2,2,0,2,2,1), (3,2,0,3,2,1)) and the hidden nodes of Table 4.2 (2, 2, 3), identifying "
        "the joint velocity model (4.21) `q'(k+1) = phi + psi u(k)`; the control is (4.20) with the velocity "
        "reference (3.1) and the floor `psi_min`. They were trained off line by LMS (4.8)-(4.11) on the arm "
        "under computed torque along the 2.4 s reference of sin(10t/3), sin(20t/3), sin(10t) (`dnn_training`, "
        "240 samples at T = 0.01 s) with a +-5 N m random dither added to the computed torque (without it the "
        "closed-loop data do not identify psi: see `arm_runtime/train_dnn.py`). `dnn static` is the same "
        "model with 3-layer MLPs (back-propagation), trained by the same command on the same data. On-line "
        "learning is off in the bundled configuration, as on the arm in the dissertation (probes below).",
        "",
        "## The claim",
        "",
        "> \"The Stanford arm is required to follow the reference trajectories of Fig. 4.19 with an initial "
        "mismatch. After the first 0.2 seconds of the 2.4 second trajectory, the joint outputs closely follow "
        "the required patterns.\"",
        "",
        f"Tested as (fixed in the code, `CLOSELY`, before the runs of this page): {doc['criterion']}. "
        "An exploratory run of the controller on this scenario was made while the controller was developed, "
        "before the criterion was written down; the criterion is relative to the mismatch and was not changed "
        "after.",
        "",
        f"**Verdict: {v['verdict']}.** On `{MAIN}` the initial end-effector mismatch is "
        f"{_mm(m['initial_ee_error'])} mm; after 0.2 s the dnn controller's end-effector error has RMS "
        f"{_mm(m['rms_ee_after'])} mm (limit {_mm(v['rms_limit'])} mm: {'met' if v['rms_ok'] else 'not met'}) "
        f"and maximum {_mm(m['max_ee_after'])} mm (limit {_mm(v['max_limit'])} mm: "
        f"{'met' if v['max_ok'] else 'not met'}); {m['saturated_samples_after']} saturated samples after 0.2 s; "
        f"psi floor hits {m['floor_hits']}, equilibrium failures {m['equilibrium_failures']}, held commands "
        f"{m['held_commands']}. The static-network baseline under the same criterion: "
        f"**{doc['verdict_static']['verdict']}**.",
        "",
        _why(doc),
        "",
        f"![joints]({rel}/{MAIN}_joints.png)",
        "",
        "## The same runs under the other controllers",
        "",
        "RMS / max end-effector error after 0.2 s (mm); the runs are the same scenario files, the same plant and "
        "the same start. `*`: the run did not finish.",
        "",
        "| scenario | " + " | ".join(f"`{c}`" for c in CONTROLLERS) + " |",
        "|---|" + "---|" * len(CONTROLLERS),
    ]
    for scenario in (MAIN,) + motions:
        cells = []
        for c in CONTROLLERS:
            r = runs[scenario][c]
            star = "" if r["status"] == "finished" else "*"
            cells.append(f"{_mm(r['rms_ee_after'])} / {_mm(r['max_ee_after'])}{star}")
        lines.append(f"| `{scenario}` | " + " | ".join(cells) + " |")
    best = {s: min(CONTROLLERS, key=lambda c: runs[s][c]["rms_ee_after"] if runs[s][c]["status"] == "finished"
                   else math.inf) for s in (MAIN,) + motions}
    dnn_vs = {c: sum(runs[s]["dnn"]["rms_ee_after"] < runs[s][c]["rms_ee_after"] for s in (MAIN,) + motions)
              for c in CONTROLLERS if c != "dnn"}
    n = len(motions) + 1
    lines += [
        "",
        "Lowest RMS per scenario: " + ", ".join(f"`{s}` {best[s]}" for s in best) + ". "
        "The dnn controller has the lower RMS error than " + ", ".join(f"{c} on {k} of {n}" for c, k in dnn_vs.items())
        + " scenarios.",
        "",
        "dnn diagnostics per scenario (floor hits / equilibrium failures / held commands, summed over the "
        "joints): " + ", ".join(f"`{s}` {runs[s]['dnn']['floor_hits']} / {runs[s]['dnn']['equilibrium_failures']}"
                                f" / {runs[s]['dnn']['held_commands']}" for s in (MAIN,) + motions) + ".",
        "",
        "The Chapter 3 motions start with the 0.2 s learning signal and no mismatch, and they leave the "
        "training reference's range (the dissertation warns that the training trajectories must be chosen "
        "with respect to the ones to be followed): they measure how far the identified models carry.",
        "",
    ]
    for s in (MAIN,) + motions:
        lines.append(f"![{s}]({rel}/{s}.png)")
    nr = doc["no_recurrence"]
    nr_better = [sc for sc in nr["runs"] if nr["runs"][sc]["rms_ee_after"] < runs[sc]["dnn"]["rms_ee_after"]]
    static_best = sum(runs[sc]["dnn static"]["rms_ee_after"] < min(runs[sc]["dnn"]["rms_ee_after"],
                                                                  nr["runs"][sc]["rms_ee_after"]) for sc in nr["runs"])
    lines += ["", "## Probe: the dynamical nets without recurrence (W = 0)", "",
              f"The same nets trained by `{nr['command']}`: W(0) = 0 and no learning of W, so each net is the "
              "linear map c^T B z of its inputs. Prediction MSE on the training data after training "
              "(joints 1-3): " + ", ".join(f"{nr['training_mse'][j]:.2e}" for j in JOINTS) + " (with W: "
              + ", ".join(f"{json.loads(default_weights_file().read_text())['joints'][j]['training']['dynamic']['mse_after_training']:.2e}"
                          for j in JOINTS)
              + "). RMS / max end-effector error after 0.2 s (mm): " + "; ".join(
                  f"`{sc}` {_mm(nr['runs'][sc]['rms_ee_after'])} / {_mm(nr['runs'][sc]['max_ee_after'])}"
                  for sc in nr["runs"])
              + f". Without W the RMS error is lower than with it on {len(nr_better)} of {len(nr['runs'])} "
              "scenarios, so " + ("the recurrent weights help the tracking" if len(nr_better) * 2 < len(nr["runs"])
                                  else "the recurrent weights do not help the tracking")
              + f"; the static MLP is lower than both on {static_best} of {len(nr['runs'])}.", ""]
    sens = doc["sensitivity"]["runs"]

    def change(label):
        """The largest relative change of the RMS error after 0.2 s over the scenarios, and where."""
        rel = {sc: abs(sens[sc][label]["rms_ee_after"] / runs[sc][label]["rms_ee_after"] - 1.0) for sc in sens}
        worst = max(rel, key=rel.get)
        return rel[worst], worst

    cells = []
    for label in SENSITIVE:
        r, where = change(label)
        cells.append(f"{label} {100 * r:.2g} % (`{where}`)" if r > 0 else f"{label} 0 (bit-identical RMS)")
    dyn, _ = change("dnn")
    lines += ["", "## Probe: sensitivity to the start", "",
              f"Every run of the table again, with the arm's start moved by {doc['sensitivity']['nudge']:g} (rad, "
              "rad, m) on every joint. Largest relative change of the RMS end-effector error after 0.2 s over the "
              "scenarios: " + ", ".join(cells) + "."
              + (" A likely cause, not isolated here: the dynamical nets start from W(0) = I, so each hidden node "
                 "is bistable (u = g(u) + Bz has two "
                 "stable equilibria when |Bz| is small) and the relaxation from the last equilibrium gives the net "
                 "a memory: which branch a node is on can depend on digits far below any physical meaning."
                 if dyn > 1e-3 else ""), ""]
    lines += ["", "## Probes: on-line learning during control", "",
              "| run on `dnn_mismatch` | status | RMS after 0.2 s (mm) | max after 0.2 s (mm) | saturations | "
              "floor hits | equilibrium failures |", "|---|---|---|---|---|---|---|"]
    for label in ("dnn", "dnn static") + tuple(PROBES):
        r = runs[MAIN][label]
        lines.append(f"| {label} | {r['status']} | {_mm(r['rms_ee_after'])} | {_mm(r['max_ee_after'])} | "
                     f"{r['saturations']} | {r['floor_hits']} | {r['equilibrium_failures']} |")
    off = runs[MAIN]["dnn"]
    plain, norm = runs[MAIN]["dnn + on-line LMS, plain"], runs[MAIN]["dnn + on-line LMS, normalized"]
    fast = runs[MAIN]["dnn + on-line LMS, normalized, mu = 0.05"]

    def compare(r):
        if r["status"] != "finished" or not r["rms_ee_after"] <= 10 * off["rms_ee_after"]:
            return f"fails (RMS after 0.2 s {_mm(r['rms_ee_after'])} mm, saturations {r['saturations']})"
        word = "lowers" if r["rms_ee_after"] < off["rms_ee_after"] else "raises"
        return f"{word} the RMS error after 0.2 s to {_mm(r['rms_ee_after'])} mm (from {_mm(off['rms_ee_after'])})"

    lines += ["",
              "On-line learning during control, with the step sizes of the schema (mu1 = mu2 = mu3 = 0.01): plain "
              f"LMS (4.8)-(4.11) {compare(plain)}; normalized LMS (the error divided by 1 + |z|^2 of the net's "
              f"input) {compare(norm)}; normalized with mu = 0.05 {compare(fast)}. Why plain LMS fails: the nets' "
              "inputs are the regressors whitened over the training data, where |z| <= 3; during control from a "
              "mismatched start they reach |z| ~ 50-100 (the differences q(k) - q(k-1) that had little variance "
              "in training), so a fixed step has mu |z|^2 >> 2, the LMS stability bound. On-line learning stays "
              "off in the bundled configuration, as on the arm in the dissertation; the verdict above is for "
              "that configuration.",
              ""]
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m arm_studies.chapter4_arm", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("docs/chapter4_arm"))
    p.add_argument("--report", type=Path, default=None)
    p.add_argument("--motions", nargs="*", default=list(MOTIONS), help="Chapter 3 scenarios to run besides "
                   f"{MAIN} (default: all of %(default)s)")
    p.add_argument("--check", action="store_true", help="write nothing: regenerate in a temporary folder and "
                   "compare byte for byte with the files in --out and --report (exit 1 if any differs)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    if args.check:
        return _check(args)
    doc = study(args.out, progress=not args.quiet, motions=args.motions)
    if args.report is not None:
        report(doc, args.out, args.report)
    print(f"verdict: {doc['verdict']['verdict']}", file=sys.stderr)
    return 0


def _check(args) -> int:
    prog = "arm_studies.chapter4_arm"
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Path(tmp) / "out"
        doc = study(fresh, progress=False, motions=args.motions)
        names = sorted(p.name for p in fresh.iterdir())
        differ = [str(args.out / n) for n in names if differs(args.out / n, (fresh / n).read_bytes())]
        if args.report is not None:
            rel = os.path.relpath(args.out, args.report.parent)
            if differs(args.report, report(doc, fresh, Path(tmp) / "report.md", rel)):
                differ.append(str(args.report))
    return report_check(prog, differ, len(names) + (args.report is not None), args.quiet)


if __name__ == "__main__":
    raise SystemExit(main())
