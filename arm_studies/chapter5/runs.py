"""The runs of the Chapter 5 study, every setting from the ledger: the sliding-mode law ``vsc``
(:mod:`nn_controllers.vsc`) in the in-process engine's closed loop (the one the ROS graph runs), the
simplified second-order system (5.13) of Figs. 5.3-5.5 and Theorem 5.2, NN_a/NN_b replayed on their
training record (Fig. 5.7), and the probes (Theorem 5.1's disturbance, the schedule's end)."""
from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from arm_runtime.engine import build_controllers, run_closed_loop
from arm_studies.common.windows import in_window, rms_in
from nn_controllers import sliding
from stanford_arm_sim.metrics import ee_error
from stanford_arm_sim.scenario import load_scenario

from .readings import BUNDLED_STAGE, DYNAMICAL_STAGE, LEDGER, NN_P_ROW

JOINTS = ("joint_1", "joint_2", "joint_3")
SCHEDULE = {"p_max": "p_max", "share": "share", "push_time": "push_time", "epsilon": "epsilon", "max_lines": "k_max",
            "c_max": "c_max", "reach_gain": "reach_gain", "lam_per_slope": "lam_per_slope"}   # vsc parameter -> reading


class Recorder:
    """A controller that keeps every step's diagnostics (the engine sees only joints/reset/step)."""

    def __init__(self, inner):
        self.inner, self.joints, self.rows = inner, inner.joints, []
        self.centralized = getattr(inner, "centralized", False)

    def reset(self, obs):
        self.inner.reset(obs)

    def step(self, obs):
        out = self.inner.step(obs)
        self.rows.append(out.diagnostics)
        return out

    def series(self, key) -> np.ndarray:
        return np.array([float(r[key]) for r in self.rows])


def simple(ledger=LEDGER) -> dict:
    """The simplified system's settings (Fig. 5.5's dt and p_max, c1 of Sec. 5.5.2)."""
    return {"c1": ledger.value("c1"), "dt": ledger.value("push_time"), "p_max": ledger.value("p_max"),
            "epsilon": ledger.value("epsilon"), "c_max": ledger.value("c_max")}


def line_gains(task: str, ledger=LEDGER) -> tuple[float, ...]:
    """p on the lines of ``task``, per joint: the ledger's ``p_line`` (a number, or per task a value per
    joint), held within [p_small, p_max]."""
    value, lo, hi = ledger.value("p_line"), ledger.value("p_small"), ledger.value("p_max")
    if isinstance(value, str):
        raise ValueError(f"p_line {value!r} is measured by the study, not a gain: replace it by the gains first")
    per = value[task] if isinstance(value, Mapping) else (value,) * len(JOINTS)
    return tuple(min(hi, max(lo, float(x))) for x in per)


def bundled_weights(name: str):
    """A weight file of nn_controllers/config by its name (the ledger names them, not machine paths)."""
    from nn_controllers.p_network import bundled_path

    return bundled_path().with_name(name)


def rows(ledger=LEDGER) -> dict:
    """Each task's runs as data: ``task -> {row label: vsc overrides}`` (the schedule's from the ledger;
    ``p_line`` a gain per joint)."""
    base = {key: ledger.value(name) for key, name in SCHEDULE.items()}
    line = {"adaptive": True, "c": ledger.value("c1")}
    integral = {"surface": "integral", "adaptive": True, "lam": ledger.value("lam1")}
    nn = ledger.value("nn_rows")

    inputs = ledger.value("id_inputs")
    ab_file = ledger.value("ab_nn_p")
    if inputs != "all" and ab_file == "vsc_nn_p_ab.json":    # the NN_p trained with these identifiers
        ab_file = f"vsc_nn_p_ab_{inputs}.json"
    ab = {"nn_weights": str(bundled_weights(ab_file)), "identifier_inputs": inputs}
    dyn = {"nn_weights": str(bundled_weights(ledger.value("nn_p_network")))}

    def task(name, fixed, adaptive, with_nn=True):
        adaptive = {**adaptive, "p_line": line_gains(name, ledger)}
        out = {**fixed, "adaptive": adaptive}
        if with_nn:
            out.update({k: {**adaptive, **v, **(ab if v.get("source") == "nn" else dyn)} for k, v in nn.items()})
        return {k: {**base, **v} for k, v in out.items()}

    return {"regulation": task("regulation", ledger.value("regulation"), line, with_nn=False),
            "load": task("load", ledger.value("regulation"), line),
            "following": task("following", ledger.value("following"), line),
            "tracking": task("tracking", ledger.value("tracking"), integral)}


def _joint_overrides(overrides: dict | None, i: int) -> dict | None:
    """Joint i's overrides: a tuple value is one value per joint."""
    if overrides is None:
        return None
    return {k: (v[i] if isinstance(v, tuple) else v) for k, v in overrides.items()}


def run(scenario: str, controller: str, overrides: dict | None = None, ledger=LEDGER):
    period = ledger.value("period")
    if overrides and any(isinstance(v, tuple) for v in overrides.values()):
        built = [build_controllers(controller, JOINTS, period, overrides=_joint_overrides(overrides, i))[i]
                 for i in range(len(JOINTS))]
    else:
        built = build_controllers(controller, JOINTS, period, overrides=overrides)
    ctrls = [Recorder(c) for c in built]
    log = run_closed_loop(load_scenario(scenario), ctrls)
    return log, ctrls


def settle_time(t, ee, band):
    above = np.flatnonzero(ee > band)
    if not len(above):
        return 0.0
    return None if above[-1] + 1 >= len(t) else float(t[above[-1] + 1])


def _joint(r, n: int, period: float, factor: float, u: np.ndarray) -> dict:
    s, p, w = r.series("s"), r.series("p"), r.series("w")
    k = sliding.reaching_sample(s)
    band = factor * np.maximum(p, np.abs(w)) * period
    on = sliding.sliding_samples(s, band)
    after = n - (k if k is not None else n)
    inner = r.inner
    # chattering while sliding: |u(k+1) - u(k)| summed over the steps whose both ends slide, per second of them
    both = on[:-1] & on[1:]
    steps = np.abs(np.diff(u[:n]))[both[:n - 1]]
    return {"reaching_time": None if k is None else float(k * period),
            "sliding_share": float(on.sum() / after) if after else 0.0,
            "tv_u_sliding_per_s": float(steps.sum() / (len(steps) * period)) if len(steps) else None,
            "s_sign_changes_per_s": sliding.sign_changes_per_second(s, period),
            "lines": int(inner.lines), "final_slope": float(inner.slope),
            "planned": None if inner.schedule is None else {
                "k": inner.schedule.k, "dT": inner.schedule.dT, "share": inner.schedule.share,
                "rho0": inner.schedule.rho0},
            "b_floor_hits": int(inner.b_floor_hits), "nonfinite": int(inner.nonfinite)}


def vsc_metrics(log, recs, event_time=None, ledger=LEDGER, windows=None) -> dict:
    """The run's numbers (Definitions 5.1, 5.2 on the samples; chattering); ``windows``: name -> (start, end)
    (s), the comparison's common windows, each with the RMS and max EE error inside it."""
    period = ledger.value("period")
    ee = ee_error(log.position, log.ref_position)
    n = len(log.t) - 1
    out = {"status": log.status, "rms_ee": float(np.sqrt(np.mean(ee ** 2))), "max_ee": float(ee.max()),
           "final_ee": float(ee[-1]), "settle_time": settle_time(log.t, ee, ledger.value("band")),
           "saturations": [int(x) for x in log.saturations],
           "u_total_variation": [sliding.total_variation(log.command[:n, i]) for i in range(3)]}
    if recs and recs[0].rows and "slope" in recs[0].rows[0]:   # a vsc run (MRAC reports an s too)
        factor = ledger.value("sliding_band")
        joints = [_joint(r, n, period, factor, log.command[:, i]) for i, r in enumerate(recs)]
        out["joints"] = joints
        reach = [j["reaching_time"] for j in joints]
        out["reached"] = None if any(x is None for x in reach) else max(reach)
    if windows:
        out["windows"] = {name: {"from": w[0], "to": w[1], "rms": rms_in(log.t, ee, w),
                                 "max": float(ee[in_window(log.t, w)].max())} for name, w in windows.items()}
        if "joints" in out:       # the phase plane (e1, e2) per joint: RMS distance from the origin in the window
            t = log.t[:n]
            for name, w in windows.items():
                out["windows"][name]["phase_rms"] = [
                    rms_in(t, np.hypot(r.series("e1"), r.series("e2")), w) for r in recs]
    if event_time is not None:
        ke = int(round(event_time / period))
        k0 = max(0, ke - int(round(ledger.value("before_event") / period)))
        out["rms_ee_before_event"] = float(np.sqrt(np.mean(ee[k0:ke] ** 2)))
        out["max_ee_after_event"] = float(ee[ke:].max())
        out["rms_ee_after_event"] = float(np.sqrt(np.mean(ee[ke:] ** 2)))
    return out


def after_reaching(log, start: float, ledger=LEDGER) -> dict:
    ee = ee_error(log.position, log.ref_position)
    k = int(round(start / ledger.value("period")))
    return {"from": start, "rms": float(np.sqrt(np.mean(ee[k:] ** 2))), "max": float(ee[k:].max())}


def disturbance_probe(recs, t0: float, t1: float, ledger=LEDGER) -> list[dict]:
    """Theorem 5.1's bound seen on the arm: v(k) = (s(k+1) - s(k))/T + w(k) on samples whose surface
    did not change; median and 95th percentile of |v| in [t0, t1) against the gain in force."""
    period = ledger.value("period")
    out = []
    for r in recs:
        s, w, slope, p = r.series("s"), r.series("w"), r.series("slope"), r.series("p")
        v = (s[1:] - s[:-1]) / period + w[:-1]
        same = slope[1:] == slope[:-1]
        k0, k1 = int(round(t0 / period)), int(round(t1 / period))
        sel = np.abs(v[k0:k1][same[k0:k1]])
        out.append({"median_v": float(np.median(sel)) if len(sel) else None,
                    "p95_v": float(np.percentile(sel, 95)) if len(sel) else None,
                    "median_p": float(np.median(p[k0:k1]))})
    return out


# -- the simplified system (Figs. 5.3-5.5, Theorem 5.2) ------------------------------------
def simple_schedules(ledger=LEDGER) -> dict:
    S = simple(ledger)
    out = {}
    for rho in sorted(set(ledger.value("rho_53") + ledger.value("rho_54") + ledger.value("rho_55"))):
        out[rho] = []
        for k in range(1, ledger.value("k_max") + 1):
            sch = sliding.line_schedule(k, rho, S["c1"], S["dt"], S["p_max"], S["epsilon"], S["c_max"])
            out[rho].append({"k": k, "dT": sch.dT, "total": sch.total_time, "share": sch.share,
                             "slopes": list(sch.slopes)})
    return out


def chosen(rho: float, share: float, ledger=LEDGER):
    S = simple(ledger)
    return sliding.choose_lines(rho, S["c1"], S["dt"], S["p_max"], S["epsilon"], share, ledger.value("k_max"),
                                S["c_max"])


def theorem_grid(ledger=LEDGER) -> dict:
    grid, eps, clear = ledger.value("theorem_grid"), ledger.value("epsilon"), ledger.value("clear")
    agree, total, clear_agree, clear_total = 0, 0, 0, 0
    for x10 in grid["x10"]:
        for c1, c2 in grid["c"]:
            for p in grid["p"]:
                lhs = math.log(x10 / eps) / (c1 * c2)
                rhs = x10 / p
                t1 = sliding.total_time_one_line(x10, 0.0, c1, p, eps)
                t2 = sliding.total_time_one_line(x10, 0.0, c2, p, eps)
                ok = (t2 < t1) == sliding.theorem_5_2(x10, x10, c1, c2, p, eps)
                agree += ok
                total += 1
                if max(lhs, rhs) >= clear * min(lhs, rhs):
                    clear_agree += ok
                    clear_total += 1
    return {"agree": agree, "total": total, "clear_agree": clear_agree, "clear_total": clear_total}


def schedule_end_probe(ledger=LEDGER) -> list[dict]:
    """Where the planned motion really ends: the schedule assumes rho_{i,1} = rho_{i+1,0}."""
    S = simple(ledger)
    out = []
    for rho in ledger.value("rho_55"):
        sch = chosen(rho, ledger.value("share"), ledger)
        _, x1, x2, _ = sliding.simulate_schedule(sch, S["p_max"], 1e-9, S["c_max"])
        out.append({"rho0": rho, "k": sch.k, "final_rho": float(math.hypot(x1[-1], x2[-1])),
                    "ratio_to_epsilon": float(math.hypot(x1[-1], x2[-1]) / S["epsilon"])})
    return out


def _state(row, joint: int, inputs: str):
    """(positions, velocities) of one sample of :func:`arm_runtime.train_vsc.identification_data` (``own``: the
    joint's alone, the other joints' zeros, which its identifier does not read)."""
    if inputs == "all":
        n = (len(row) - 1) // 2
        return row[1:1 + n], row[1 + n:]
    q, v = np.zeros(len(JOINTS)), np.zeros(len(JOINTS))
    q[joint], v[joint] = row[1], row[2]
    return q, v


def identification_replay(ledger=LEDGER) -> dict:
    """The bundled NN_a, NN_b replayed (frozen) on the computed-torque record they were trained on:
    the predicted acceleration a^p + b^p u against the measured one, and b^p against 1/H_ii (Fig. 5.7)."""
    from arm_runtime.train_vsc import identification_data
    from nn_controllers.vsc_identifiers import JointIdentifier, load_identifiers
    from stanford_arm_sim.arm import StanfordArm

    period, inputs = ledger.value("period"), ledger.value("id_inputs")
    data = identification_data(inputs)
    ids = load_identifiers(None, inputs)
    arm = StanfordArm()
    q_all = np.column_stack([data[j][0][:, 1 + (i if inputs == "all" else 0)] for i, j in enumerate(JOINTS)])
    inv_h = np.array([1.0 / np.diag(arm.mass_matrix(q)) for q in q_all])
    out = {}
    for i, name in enumerate(JOINTS):
        Y, U = data[name]
        ji = JointIdentifier(*ids[name], period, i, inputs)
        pred, b = [], []
        for k in range(len(U) - 1):
            ak, bk = ji.terms(*_state(Y[k], i, inputs))
            pred.append(ak + bk * U[k])
            b.append(bk)
            ji.applied(U[k])
        pred, b = np.array(pred), np.array(b)
        meas = Y[1:, 0]
        out[name] = {"t": (np.arange(len(meas)) * period).tolist(), "measured": meas.tolist(),
                     "predicted": pred.tolist(), "b_nn": b.tolist(), "b_model": inv_h[:-1, i].tolist(),
                     "rms_measured": float(np.sqrt(np.mean(meas ** 2))),
                     "rms_error": float(np.sqrt(np.mean((meas - pred) ** 2))),
                     "mean_b_nn": float(b.mean()), "mean_b_model": float(inv_h[:-1, i].mean())}
    return out


# -- NN_p against its oracle (training stages, the closed-form ideal output) --------------
def stage_rows(task: str, ledger=LEDGER, base: str = "adaptive") -> dict:
    """The NN_p rows of ``task`` at each training stage, then the bundled NN_p's and the oracle's:
    ``label -> vsc overrides`` (those of the task's row ``base``: the adaptive schedule, or a fixed line)."""
    from arm_runtime.train_vsc import stage_path
    from nn_controllers.p_network import bundled_path

    adaptive = rows(ledger)[task][base]
    nn = ledger.value("nn_rows")[NN_P_ROW]
    out = {label: {**adaptive, **nn, "nn_weights": str(stage_path(bundled_path(), k))}
           for label, k in ledger.value("nn_stages").items()}
    out[BUNDLED_STAGE] = {**adaptive, **nn}
    out[DYNAMICAL_STAGE] = {**adaptive, **nn, "nn_weights": str(bundled_weights("vsc_nn_p_dyn.json"))}
    out.update({label: {**adaptive, **v} for label, v in ledger.value("oracle_row").items()})
    return out


class _FeatureVsc:
    """Wraps a vsc: records NN_p's inputs (s, r, y_d, slope) and the switching term used, per sample."""

    def __init__(self, inner):
        self.inner, self.features = inner, []
        original = inner.switching_term

        def switching_term(s, e1, e2, w_law):
            f = inner.features(s)
            w = original(s, e1, e2, w_law)
            self.features.append((f[0], f[1], -w_law, f[2], w))
            return w

        inner.switching_term = switching_term


def nn_p_against_oracle(task: str, scenario: str, ledger=LEDGER) -> dict:
    """Each NN_p stage evaluated on the inputs the oracle run visits, per joint: its mean output against the
    oracle's, the RMS difference, and its slope in the residual, d w / d r (the oracle's: 1) and in the desired
    rate, d w / d y_d (the oracle's: -1), by central differences of +-0.5."""
    from arm_runtime.train_vsc import stage_path
    from nn_controllers.p_network import DynamicalNnP, FastNet, bundled_path, fast_output, load_networks

    over = stage_rows(task, ledger)[next(iter(ledger.value("oracle_row")))]
    ctrls = [build_controllers("vsc", JOINTS, ledger.value("period"), overrides=_joint_overrides(over, i))[i]
             for i in range(len(JOINTS))]
    wraps = [_FeatureVsc(c) for c in ctrls]
    run_closed_loop(load_scenario(scenario), ctrls)
    p_max = ledger.value("p_max")
    stages = {**{label: stage_path(bundled_path(), k) for label, k in ledger.value("nn_stages").items()},
              BUNDLED_STAGE: bundled_path(), DYNAMICAL_STAGE: bundled_weights("vsc_nn_p_dyn.json")}
    out = {}
    for label, path in stages.items():
        nets = load_networks(path)
        per = []
        for name, wrap in zip(JOINTS, wraps):
            X = np.array(wrap.features)
            net = nets[name]
            fn = net if isinstance(net, DynamicalNnP) else FastNet(net)

            def f(x):
                return fast_output(fn, x, p_max)

            y = np.array([f(x[:4]) for x in X])
            d_r = np.mean([f((x[0], x[1] + 0.5, x[2], x[3])) - f((x[0], x[1] - 0.5, x[2], x[3])) for x in X])
            d_y = np.mean([f((x[0], x[1], x[2] + 0.5, x[3])) - f((x[0], x[1], x[2] - 0.5, x[3])) for x in X])
            per.append({"mean": float(y.mean()), "oracle_mean": float(X[:, 4].mean()),
                        "rms_difference": float(np.sqrt(np.mean((y - X[:, 4]) ** 2))),
                        "oracle_rms": float(np.sqrt(np.mean(X[:, 4] ** 2))), "d_w_d_r": float(d_r),
                        "d_w_d_yd": float(d_y)})
        out[label] = per
    return out


def training_residual_autocorrelation(ledger=LEDGER) -> dict:
    """Per joint, the lag-1 autocorrelation of NN_p's residual input r on its general-learning record (the
    trainer's own data, :func:`arm_runtime.train_vsc.general_data`): how well r(k) predicts r(k+1)."""
    from arm_runtime import train_vsc

    data = train_vsc.general_data(ledger.value("general_excitation")[0], ledger.value("nn_seed"))
    return {j: float(np.corrcoef(X[:-1, 1], X[1:, 1])[0, 1]) for j, (X, _) in data.items()}


def exact_rows(ledger=LEDGER) -> dict:
    """The runs of "with an exact model a small p is enough": the fixed lines of regulation and model following
    with p = p_small and no inertia error, ``task -> (scenario, overrides)``."""
    small = {"p": ledger.value("p_small"), "inertia_error": 0.0}
    reg = dict(ledger.value("regulation")[next(k for k, v in ledger.value("regulation").items()
                                               if v["p"] == ledger.value("p_small"))])
    fol = dict(next(iter(ledger.value("following").values())))
    return {"regulation": ("vsc_regulation", {**reg, **small}), "following": ("vsc_model_following", {**fol, **small})}
