"""``arm_fix_thresholds``: the rule base's thresholds fixed from the training scenarios alone.

::

    arm_fix_thresholds [--actuator dc_motor|torque] [--out FILE] [--check]

writes ``rule_supervisor/config/supervisor.yaml`` (``--out`` elsewhere) from
runs of the training scenarios of :data:`arm_runtime.train_classifier.TRAINING`
(one per row of Table 3.1) and nothing else, on the text's plant (the DC
motors of (2.32)-(2.33), armature voltages, MRAC with
:data:`nn_controllers.mrac.DC_MOTOR_SETTINGS`, as the Chapter 3 report;
``--actuator torque``: the torque-driven plant, the alternative reading, to
be written with ``--out`` elsewhere): the held-out scenarios (the
composite task of Figs. 3.19-3.21 among them) are never loaded, so the
composite result measured with these thresholds is a test, not a fit
(``test/runtime/test_thresholds.py`` fails if the procedure loads any other
scenario). Deterministic: ``--check`` regenerates in memory and exits 1 if the
file differs.

The procedure (fixed before the composite task was run with its output;
docs/decisions.md, "Rule-base thresholds from the training scenarios"), per joint:

1. Y_0, S_0 and m_1 .. m_5: the seed's values (Sec. 3.4.2: "Y_0 = 3.80,
   S_0 = 1.80, m_1 = 5, m_2 = 18, m_3 = 12, m_4 = 3, m_5 = 3"), the only ones
   the text gives, for every joint.
2. ``acc_jump`` (Rule 2, read as the prose: any jump of y''_d of at least
   it): :data:`MARGIN` times the largest per-sample change of y''_d on the
   training motions outside their discontinuities. A discontinuity is told
   from a smooth change by resampling the reference :data:`REFINE` times finer
   (it is defined for any period): a smooth change splits over the finer
   steps, a jump does not, so a finer step whose change is more than
   :data:`ISOLATED` times both its neighbours' holds a jump, and the sample
   interval around it is a discontinuity (the step's at 0.4 s, the
   effective-inertia motion's at 0.85 s, the start of a cosine segment). The
   m_2 sample intervals after a discontinuity are left out too: Rule 2's window
   holds control 1 over them whatever the rule sees there (the step's
   reference model falls off its jump by up to 30 rad/s^2 per sample, a change
   no threshold could tell from the other motions' jumps).
3. ``acc_floor``: :data:`FLOOR_FRACTION` of the median over the training
   motions of the joint's peak |y''_d|; ``s_floor``: :data:`FLOOR_FRACTION` of
   the median |s(k)| of the control-2 runs after the learning signal.
4. ``m_load`` = m_2 and ``m_param`` = m_3 (a grasp and a parameter jump are
   discontinuities like those of Rules 2 and 3); ``settle`` = 2 m_1.
5. The "changes in the model parameters" rule (Table 3.1): ``eps_max``,
   ``b0_jump``, ``a1_jump`` are :data:`MARGIN` times the largest |eps(k)|,
   one-sample relative change of b^_0 and change of a^_1 of the fixed-control
   runs (control 1 and control 2 alone) of the training motions without a
   parameter event (no grasp, no power failure), ``settle`` samples after the
   start. The rule is then switched on if the rule base with it has a lower
   summed RMS end-effector error over all training scenarios than without it,
   else its thresholds are written as 0 (off).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from arm_interfaces.yaml_io import load_yaml_text
from arm_interfaces.generated_file import out_problem

from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.metrics import tracking_metrics
from nn_controllers.mrac import plant_settings
from stanford_arm_sim.plant import PlantConfig
from stanford_arm_sim.scenario import load_scenario

from rule_supervisor.registry import default_params_file
from rule_supervisor.rules import RuleBase, RuleConfig

from .train_classifier import TRAINING

PROG = "arm_fix_thresholds"
ACTUATORS = ("dc_motor", "torque")   # the text's plant first, then the alternative
RULE_2 = "jump"                      # the reading written to the file (rule_supervisor.rules)
JOINTS = ARM_JOINTS
SEED = {"y0": 3.80, "s0": 1.80, "m1": 5, "m2": 18, "m3": 12, "m4": 3, "m5": 3}   # Sec. 3.4.2, joint 1
MARGIN = 1.5
FLOOR_FRACTION = 0.1
REFINE = 8          # the finer resampling that tells a discontinuity of y''_d from a smooth change
ISOLATED = 4.0      # a finer step holds a jump when its change exceeds this times both neighbours'
TINY = 1e-6         # rad/s^2 (m/s^2): changes below this are no jump (rounding where y''_d stands still)
EVENTS = ("grasp", "release", "power_failure")


def training_scenarios() -> list[str]:
    """The only scenarios the procedure reads."""
    return [name for name, _ in TRAINING]


class _Recorder:
    """Keeps every joint controller's diagnostics of every sample (the run is unchanged)."""

    def __init__(self, inner):
        self.inner, self.joints = inner, inner.joints
        self.centralized = False
        self.diag = []

    def reset(self, obs):
        self.inner.reset(obs)

    def step(self, obs):
        out = self.inner.step(obs)
        self.diag.append(out.diagnostics)
        return out


def _run(scenario, controller: str, plant: PlantConfig, supervisor=None, duration=None):
    sc = load_scenario(scenario)
    if duration is not None:
        sc = dataclasses.replace(sc, duration=min(sc.duration, duration))
    controllers = build_controllers(controller, JOINTS, plant.control_period, None,
                                    plant_settings(plant.actuator) or None)
    recs = controllers if supervisor is not None else [_Recorder(c) for c in controllers]
    log = run_closed_loop(sc, recs, plant, supervisor=supervisor)
    return sc, log, recs


def _rule_base(values: dict, period: float) -> RuleBase:
    return RuleBase({j: RuleConfig(**values[j]) for j in JOINTS}, period, rule_2=RULE_2)


def default_plant(actuator: str = ACTUATORS[0]) -> PlantConfig:
    """The plant the procedure runs on: the text's (DC motors) unless told otherwise."""
    return PlantConfig(actuator=actuator).validate()


def acceleration_changes(sc, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Per sample interval k (rows k, k+1 at ``period``) and joint: |y''_d(k+1) - y''_d(k)|, and whether
    the interval holds a discontinuity (see the module text, step 2)."""
    a = sc.reference(period).acceleration[:sc.steps(period) + 1]
    fine = np.abs(np.diff(sc.reference(period / REFINE).acceleration[:REFINE * sc.steps(period) + 1], axis=0))
    padded = np.pad(fine, ((1, 1), (0, 0)))
    jump = (fine > TINY) & (fine > ISOLATED * padded[:-2]) & (fine > ISOLATED * padded[2:])
    return np.abs(np.diff(a, axis=0)), jump.reshape(-1, REFINE, a.shape[1]).any(axis=1)


def fix(plant: PlantConfig | None = None, duration: float | None = None) -> dict:
    """Run the procedure; {"values": {joint: RuleConfig fields}, "evidence": {...}}.
    ``duration`` shortens every run (tests only)."""
    plant = (plant or default_plant()).validate()
    names = training_scenarios()
    period = plant.control_period
    seed = dict(SEED)
    settle = 2 * seed["m1"]
    smooth = {j: [] for j in JOINTS}
    jumps = {j: [] for j in JOINTS}
    peaks = {j: [] for j in JOINTS}
    s_abs = {j: [] for j in JOINTS}
    stats = {j: {"eps": 0.0, "b0": 0.0, "a1": 0.0} for j in JOINTS}
    for name in names:
        for controller in ("mrac1", "mrac2"):
            sc, log, recs = _run(name, controller, plant, duration=duration)
            if controller == "mrac1":
                a = log.ref_acceleration
                change, jump = acceleration_changes(sc, period)
                # intervals k with a discontinuity in k - m_2 .. k: inside Rule 2's window
                after = np.cumsum(np.vstack([np.zeros((1, jump.shape[1])), jump]), axis=0)
                held = (after[1:] - after[np.maximum(np.arange(1, len(after)) - seed["m2"], 0)]) > 0
                for i, j in enumerate(JOINTS):
                    if (~held[:, i]).any():
                        smooth[j].append(float(change[~held[:, i], i].max()))
                    jumps[j] += [float(x) for x in change[jump[:, i], i]]
                    peaks[j].append(float(np.abs(a[:, i]).max()))
            after = int(round(sc.preamble / period))
            quiet = not any(ev["type"] in EVENTS for ev in sc.events_spec)
            for i, j in enumerate(JOINTS):
                d = recs[i].diag
                if controller == "mrac2":
                    s_abs[j] += [abs(float(x["s"])) for x in d[after:]]
                if quiet and len(d) > settle + 1:
                    eps = np.abs([float(x["prediction_error"]) for x in d[settle:]])
                    b0 = np.array([float(x["b0"]) for x in d[settle - 1:]])
                    a1 = np.array([float(x["a1"]) for x in d[settle - 1:]])
                    st = stats[j]
                    st["eps"] = max(st["eps"], float(eps.max()))
                    st["b0"] = max(st["b0"], float((np.abs(np.diff(b0)) / np.abs(b0[:-1])).max()))
                    st["a1"] = max(st["a1"], float(np.abs(np.diff(a1)).max()))
    values = {}
    for j in JOINTS:
        values[j] = dict(seed, acc_jump=MARGIN * max(smooth[j]),
                         acc_floor=FLOOR_FRACTION * float(np.median(peaks[j])),
                         s_floor=FLOOR_FRACTION * float(np.median(s_abs[j])),
                         m_load=seed["m2"], m_param=seed["m3"],
                         eps_max=MARGIN * stats[j]["eps"], b0_jump=MARGIN * stats[j]["b0"],
                         a1_jump=MARGIN * stats[j]["a1"], settle=settle)
    off = {j: dict(v, eps_max=0.0, b0_jump=0.0, a1_jump=0.0) for j, v in values.items()}
    totals = {}
    for key, vals in (("on", values), ("off", off)):
        total = 0.0
        for name in names:
            _, log, _ = _run(name, "mrac2", plant, _rule_base(vals, period), duration=duration)
            total += tracking_metrics(log.t, log.position, log.ref_position)["rms_ee_error"]
        totals[key] = total
    parameter_rule = totals["on"] < totals["off"]
    candidate = {j: {k: values[j][k] for k in ("eps_max", "b0_jump", "a1_jump")} for j in JOINTS}
    return {"values": values if parameter_rule else off,
            "evidence": {"scenarios": names, "actuator": plant.actuator, "rule_2": RULE_2,
                         "parameter_rule": parameter_rule,
                         "summed_rms_ee_error": totals,
                         "largest_smooth_change": {j: max(smooth[j]) for j in JOINTS},
                         "discontinuities": {j: {"count": len(jumps[j]), "smallest": min(jumps[j], default=None),
                                                 "above_acc_jump": sum(x >= values[j]["acc_jump"] for x in jumps[j])}
                                             for j in JOINTS},
                         "quiet_run_maxima": stats, "candidate_parameter_thresholds": candidate,
                         "duration": duration}}


def _fmt(x) -> str:
    return repr(round(float(x), 6)) if isinstance(x, float) else str(x)


def render(result: dict) -> str:
    """The supervisor parameter file (ROS 2 --params-file format), with how each value was fixed."""
    ev = result["evidence"]
    lines = [
        "# Rule-based decision unit of Sec. 3.4.2 (rule_supervisor/rules.py), node `supervisor`",
        "# (ROS 2 --params-file format). Generated by `arm_fix_thresholds` (arm_runtime/thresholds.py);",
        "# do not edit: `arm_fix_thresholds --check` regenerates it byte for byte. Every value comes from",
        "# runs of the training scenarios alone (" + ", ".join(ev["scenarios"]) + "); the held-out",
        "# scenarios, the composite task among them, are never read. The procedure is in the module",
        "# docstring and in docs/decisions.md. Plant: " + (
            "the DC motors (armature voltages), the text's reading." if ev["actuator"] == "dc_motor"
            else f"{ev['actuator']} (an alternative reading; the bundled file is the DC motor plant's)."),
        "# `mode` picks the supervisor type; `selection`: per_joint (each joint its own control) or common",
        "# (one selection for all joints, Sec. 3.5.4); `rule_2`: jump (any jump of y''_d of at least",
        "# acc_jump, the prose) or sign_change (the scan's formula).",
        "# * Y_0, S_0, m_1..m_5: the seed's (joint 1 of one task), for every joint.",
        f"# * acc_jump: {MARGIN:g} x the largest change of y''_d per sample on the training motions outside",
        "#   their discontinuities and the m_2 samples after each (" + ", ".join(f"{j} {_fmt(v)}" for j, v in ev["largest_smooth_change"].items())
        + ");",
        "#   discontinuities of the training motions that fire Rule 2 (of all found): "
        + ", ".join(f"{j} {d['above_acc_jump']} of {d['count']}" for j, d in ev["discontinuities"].items()) + ".",
        f"# * acc_floor, s_floor: {FLOOR_FRACTION:g} x the median peak |y''_d| of the motions and the median",
        "#   |s| of the control-2 runs after the learning signal; m_load = m_2, m_param = m_3, settle = 2 m_1.",
        "# * The parameter-discontinuity rule: thresholds "
        f"{MARGIN:g} x the largest values of the fixed-control runs",
        "#   without events ("
        + "; ".join(f"{j} " + ", ".join(f"{k} {_fmt(v)}" for k, v in c.items())
                    for j, c in ev["candidate_parameter_thresholds"].items()) + ");",
        "#   " + ("ON" if ev["parameter_rule"] else "OFF (written as 0)")
        + ": summed RMS end-effector error of the rule base over the training scenarios",
        f"#   with it {1e3 * ev['summed_rms_ee_error']['on']:.3f} mm, without it "
        f"{1e3 * ev['summed_rms_ee_error']['off']:.3f} mm.",
        "supervisor:",
        "  ros__parameters:",
        "    mode: rules",
        "    selection: per_joint",
        f"    rule_2: {ev['rule_2']}",
    ]
    for j in JOINTS:
        lines.append(f"    {j}:")
        for name in RuleConfig.names():
            lines.append(f"      {name}: {_fmt(result['values'][j][name])}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description="Fix the rule base's thresholds from the training "
                                "scenarios alone and write the supervisor parameter file.")
    p.add_argument("--actuator", choices=ACTUATORS, default=ACTUATORS[0], help="the plant the training runs "
                   "use: dc_motor (the text's, default) or torque (the alternative reading; give --out)")
    p.add_argument("--out", type=Path, default=None, help="file to write (default: the bundled supervisor.yaml)")
    p.add_argument("--check", action="store_true", help="exit 1 if the file differs from what would be written")
    args = p.parse_args(argv)
    out = args.out or default_params_file()
    problem = None if args.check else out_problem(out)
    if problem:
        print(f"{PROG}: error: {problem}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    text = render(fix(default_plant(args.actuator)))
    load_yaml_text(text, "the rendered supervisor parameter file")   # valid YAML, no key twice
    if args.check:
        same = out.is_file() and out.read_text() == text
        print(f"{PROG}: {out} {'is' if same else 'is NOT'} reproduced byte for byte "
              f"({time.perf_counter() - start:.1f} s)", file=sys.stderr)
        return 0 if same else 1
    try:
        out.write_text(text)
    except OSError as exc:
        print(f"{PROG}: error: cannot write {out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"{PROG}: wrote {out} in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
