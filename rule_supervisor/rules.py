"""The rule base of Sec. 3.4.2 as a :class:`Supervisor`: per joint, control 1 or control 2.

Every sample k each joint's rules are tried in priority order (rule ordering,
Rule 1 highest) and the first that fires decides the variant of sample k+1;
the decision carries the rule's name (``Decision.source``) so that a run can
be explained afterwards. Per joint i, with ``y''_d`` the *reference*
acceleration (``Observation.reference``/``reference_next``; the modified
velocity reference (3.1) carries position feedback and is not differentiated):

1. ``rule 1`` - a control switched on at sample l_1 stays on while
   ``k - l_1 < m_1``: the variant the joint uses is kept for sample k+1 if
   ``(k+1) - l_1 < m_1``, so every control is in force for at least m_1
   samples (the start variant counts as switched on at sample 0). l_1 is read
   from the controller's diagnostics (the sample its ``variant`` last changed),
   so a switch made by someone else (``--change``) holds as well.
2. ``rule 2`` - desired acceleration discontinuous: control 1 for samples
   k+1 .. k+m_2.
3. ``rule 3`` - power failure (``obs.power`` False): control 1 for
   k+1 .. k+m_3. Re-armed on every sample the power is off, so control 1
   holds through the failure and m_3 samples after the last failed sample.
4. ``load`` (Table 3.1, "robustness when grasping unknown loads"): the load
   status changes (``obs.load``; a grasp, or a release): control 1 for
   k+1 .. k+m_load.
5. ``parameters`` (Table 3.1, "robustness to discontinuities in model
   parameters"): on a sample where the joint did not switch, the a-priori
   prediction error ``|eps(k)| >= eps_max``, or ``|b^_0(k) - b^_0(k-1)| >=
   b0_jump |b^_0(k-1)|``, or ``|a^_1(k) - a^_1(k-1)| >= a1_jump``: control 1
   for k+1 .. k+m_param. A threshold of 0 switches its test off. The tests wait
   ``settle`` samples after every switch (and after the start), and never
   compare estimates across a switch: a restarted estimator moves fast for a
   while because it restarted, not because the plant changed. The bundled
   thresholds are 0 (see ``config/supervisor.yaml`` for the measurement).
6. ``rule 4`` - ``s*(k) >= S_0`` and ``y*(k) < Y_0``: control 1.
7. ``rule 5`` - otherwise control 2.

Rules 2, 3, ``load`` and ``parameters`` set a window when their condition is
seen (whatever Rule 1 says at that sample) and fire on every sample inside it;
so a Rule 2 switch blocked by Rule 1 happens as soon as Rule 1 lets go, if the
window is still open. They all give control 1, so their mutual order only
decides which name a decision carries.

Readings of the scan (Sec. 3.4.2, p. 117-119; the conditions of Rules 1 and 3
are blank in the scan and are read from the text that explains them):

* Rule 2 (``rule_2``, the file's top-level key): the headline reading
  ``jump`` is the prose, "Rule 2 is fired when there is a discontinuity in
  acceleration" (OCR line 3523): ``|y''_d(k+1) - y''_d(k)| >= acc_jump``, any
  jump of the desired acceleration of at least the threshold, a jump from 0
  (the step's, the start of a cosine) included. ``acc_jump`` lies between the
  largest per-sample change of a smooth acceleration and the discontinuities
  (fixed from the training motions by :mod:`arm_runtime.thresholds`); it must
  be > 0 in this reading. The alternative ``sign_change`` is the scan's
  formula, ``y''_d(k+1) / y''_d(k) < 0``: a sign change of the desired
  acceleration between k and k+1, counted only if it is a jump
  (``|y''_d(k+1) - y''_d(k)| >= acc_jump``), since a smooth acceleration
  changes sign too (every cosine segment, the learning preamble). An exact
  zero on either side is not a sign change (the scan's ratio is 0 or
  undefined), so under it the step's jump from rest never fires the rule.
* Rule 4: ``s_i(k) = y'_di(k+1) - a^_i1 y'_i(k) - b^_i0 u_i(k)`` is the
  controller's diagnostic ``s``. The scan writes ``s*_i(k) = s_i(k) /
  s_i(k - m_4)``; here magnitudes are compared, ``s*(k) = |s(k)| /
  max(|s(k - m_4)|, s_floor)``: the size of the unexplained (coupling) term
  grew by S_0 in m_4 samples, whatever its sign; the floor keeps the ratio
  finite when s passes through zero (growth from below ``s_floor`` is
  measured against ``s_floor``).
* ``y*_i(k)`` is garbled in the scan (``Ydi~:tr&)``: a ratio of desired
  accelerations). Read, in parallel with s*, as ``y*(k) = |y''_d(k+1)| /
  max(|y''_d(k+1-m_5)|, acc_floor)``: how much the joint's own desired
  acceleration grew over m_5 samples. Rule 4 then says: the coupling term
  grows fast (s* >= S_0) while the joint's own acceleration does not
  (y* < Y_0), i.e. the change is coupling, not effective inertia - control 1,
  as Table 3.1 pairs rapidly varying coupling with control 1 and rapidly
  varying effective inertia with control 2. Rule 4 fires only once the joint
  has m_4 (resp. m_5) samples of history.
* Table 3.1's other rows (fast convergence, effective inertia, both fast
  convergence and coupling, the default) all give control 2: Rule 5.

Rule 2's literal form (``sign_change`` with ``acc_jump = 0``): any sign change
of the desired acceleration, as the scan writes it (``y''_d(k+1) / y''_d(k) <
0``), smooth crossings included.

Selection (``selection``, the file's top-level key or the node parameter):
``per_joint`` - each joint's rules decide its own control; ``common`` - one
selection for all joints together, as the composite task of Sec. 3.5.4 makes
it ("all three joints were required to make the same selection of adaptive
control algorithm at any given instant"): every joint's rules are evaluated
(their windows opened on their own facts), and if Rule 1 holds any joint the
controls stay, else control 1 if any joint's rules ask for it, else control 2.
All joints then switch at the same sample.

Thresholds are per joint (:class:`RuleConfig`); the seed gives joint 1's for
one task (Y_0 = 3.80, S_0 = 1.80, m_1..m_5 = 5, 18, 12, 3, 3); the others are
fixed from the training scenarios alone by :mod:`arm_runtime.thresholds`,
which writes the bundled ``config/supervisor.yaml``.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields

from arm_interfaces.signals import Observation

from .base import Decision, Supervisor

CONTROL_1, CONTROL_2 = 1, 2
SELECTIONS = ("per_joint", "common")
RULE_2_READINGS = ("jump", "sign_change")   # the prose (headline), the scan's formula
WINDOW_RULES = ("rule 2", "rule 3", "load", "parameters")  # window rules, in priority order


@dataclass(frozen=True)
class RuleConfig:
    """Thresholds of the rule base for one joint (validated on construction).

    Accelerations in rad/s^2 (m/s^2 for a prismatic joint), s in rad/s (m/s) per
    sample, counts in samples. Defaults: joint 1's values of the seed, with this
    project's readings of the thresholds the scan does not give.
    """

    y0: float = 3.80          # Y_0 of Rule 4
    s0: float = 1.80          # S_0 of Rule 4
    m1: int = 5               # Rule 1: least number of samples a control stays on
    m2: int = 18              # Rule 2: samples of control 1 after an acceleration discontinuity
    m3: int = 12              # Rule 3: samples of control 1 after a power failure
    m4: int = 3               # Rule 4: s* compares s(k) with s(k - m4)
    m5: int = 3               # Rule 4: y* compares y''_d(k+1) with y''_d(k+1 - m5)
    acc_jump: float = 5.0     # Rule 2: least jump of y''_d per sample that is a discontinuity (sign_change: 0 any)
    acc_floor: float = 1.0    # Rule 4: floor of y*'s denominator
    s_floor: float = 0.005    # Rule 4: floor of s*'s denominator
    m_load: int = 18          # load: samples of control 1 after the load status changes
    m_param: int = 12         # parameters: samples of control 1 after a parameter discontinuity
    eps_max: float = 0.0      # parameters: |prediction error| that counts (0: off)
    b0_jump: float = 0.0      # parameters: relative one-sample change of b^_0 that counts (0: off)
    a1_jump: float = 0.0      # parameters: one-sample change of a^_1 that counts (0: off)
    settle: int = 10          # parameters: samples after a switch (and the start) before the tests apply

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type in ("int", int):
                if isinstance(v, bool) or not isinstance(v, int):
                    raise ValueError(f"{f.name} must be an integer number of samples, got {v!r}")
                if v < 1:
                    raise ValueError(f"{f.name} must be at least 1 sample, got {v}")
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ValueError(f"{f.name} must be a finite number, got {v!r}")
                object.__setattr__(self, f.name, float(v))
        for name in ("y0", "s0", "acc_floor", "s_floor"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("eps_max", "b0_jump", "a1_jump", "acc_jump"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0 switches the test off), got {getattr(self, name)}")

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


class _JointState:
    """What the rules remember about one joint."""

    def __init__(self, cfg: RuleConfig, variant: int, load: bool):
        self.variant = variant        # in force at the last sample seen
        self.since = 0                # l_1: the sample it came into force
        self.until = dict.fromkeys(WINDOW_RULES, -1)   # last sample of each rule's window
        self.load = load
        self.s = deque(maxlen=cfg.m4 + 1)              # s(k - m4) .. s(k)
        self.acc = deque(maxlen=cfg.m5 + 1)            # y''_d(k+1-m5) .. y''_d(k+1)
        self.estimates = None          # (variant, a1, b0) of the last sample
        self.last_switch = -10         # sample of the last switch seen in the diagnostics


class RuleBase(Supervisor):
    """Rules 1-5 and Table 3.1 of Sec. 3.4.2, one :class:`RuleConfig` per joint."""

    name = "rules"
    reads_state = False     # the sample index, the reference, power, load and the diagnostics

    def __init__(self, configs: dict, period: float = 0.01, selection: str = "per_joint", rule_2: str = "jump"):
        if not configs:
            raise ValueError("the rule base needs the RuleConfig of at least one joint")
        for joint, cfg in configs.items():
            if not isinstance(cfg, RuleConfig):
                raise ValueError(f"{joint}: expected a RuleConfig, got {type(cfg).__name__}")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ValueError(f"period must be a positive number of seconds, got {period!r}")
        if selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {selection!r}")
        if rule_2 not in RULE_2_READINGS:
            raise ValueError(f"rule_2 must be one of {', '.join(RULE_2_READINGS)}, got {rule_2!r}")
        if rule_2 == "jump":
            for joint, cfg in configs.items():
                if cfg.acc_jump <= 0:
                    raise ValueError(f"{joint}: rule_2 jump needs acc_jump > 0 (every sample would be a "
                                     f"discontinuity), got {cfg.acc_jump}")
        self.selection = selection
        self.rule_2 = rule_2
        self.configs = dict(configs)
        self.joint_names = tuple(configs)
        self.period = float(period)
        self.state: dict[str, _JointState] = {}

    @classmethod
    def from_parameters(cls, joint_names, period: float, values: dict) -> "RuleBase":
        """Build from flat node parameters ``<joint>.<field>``, as the ``supervisor`` node reads
        them; a field a joint's section leaves out takes the default. Names without a dot
        (``mode`` and the node's own settings) and sections of joints the arm does not have
        are not the rule base's and are ignored, except ``selection``; an unknown
        ``<joint>.<field>`` is an error."""
        known = set(RuleConfig.names())
        per_joint = {j: {} for j in joint_names}
        unknown = []
        for key, value in values.items():
            joint, dot, name = key.partition(".")
            if not dot:
                continue
            if name not in known:
                unknown.append(key)
            elif joint in per_joint:
                per_joint[joint][name] = value
        if unknown:
            raise ValueError(f"unknown supervisor parameter(s) {', '.join(sorted(unknown))}; "
                             f"expected <joint>.<name> with name one of {', '.join(RuleConfig.names())}")
        configs = {}
        for joint, kw in per_joint.items():
            try:
                configs[joint] = RuleConfig(**kw)
            except ValueError as exc:
                raise ValueError(f"{joint}: {exc}") from None
        return cls(configs, period, values.get("selection", "per_joint"), values.get("rule_2", "jump"))

    def reset(self, obs: Observation, variants: dict[str, int]) -> None:
        missing = [j for j in self.joint_names if j not in variants]
        if missing:
            raise ValueError(f"no start variant for joint(s) {', '.join(missing)}")
        self.state = {j: _JointState(self.configs[j], int(variants[j]), bool(obs.load)) for j in self.joint_names}

    def decide(self, obs: Observation, diagnostics: dict[str, dict]) -> list[Decision]:
        if not self.state:
            raise RuntimeError("RuleBase.decide before reset")
        out = []
        for i, joint in enumerate(self.joint_names):
            try:
                diag = diagnostics[joint]
            except KeyError:
                raise ValueError(f"no diagnostics for joint {joint!r} at sample {obs.k}") from None
            variant, source = self._decide_joint(obs, i, self.configs[joint], self.state[joint], diag,
                                                 self.rule_2 == "jump")
            out.append(Decision(joint, variant, source))
        if self.selection == "common":
            out = self._common(out)
        return out

    @staticmethod
    def _common(per_joint: list[Decision]) -> list[Decision]:
        """One selection for all joints: Rule 1 of any joint holds them all, else control 1 if any
        joint's rules ask for it, else control 2; the source names the joint whose rule decided."""
        held = next((d for d in per_joint if d.source == "rule 1"), None)
        if held is not None:
            variant, why = held.variant, held
        else:
            why = next((d for d in per_joint if d.variant == CONTROL_1), per_joint[0])
            variant = why.variant
        return [Decision(d.joint, variant, f"{why.source} ({why.joint})") for d in per_joint]

    # -- one joint ------------------------------------------------------------
    @staticmethod
    def _decide_joint(obs: Observation, i: int, cfg: RuleConfig, st: _JointState, diag: dict,
                      jump: bool = True) -> tuple[int, str]:
        RuleBase._observe(obs, i, cfg, st, diag, jump)
        return RuleBase._choose(obs.k + 1, cfg, st)

    @staticmethod
    def _observe(obs: Observation, i: int, cfg: RuleConfig, st: _JointState, diag: dict, jump: bool = True) -> None:
        """The facts of sample k: the variant in force, the windows opened, the histories of s and y''_d."""
        k = obs.k
        variant = int(diag["variant"])
        if variant != st.variant or diag.get("switched", False):
            if variant != st.variant:
                st.variant, st.since = variant, k
            st.last_switch = k

        # Facts of sample k: open the windows whatever Rule 1 says now.
        a_now = float(obs.reference.acceleration[i])
        a_next = float(obs.reference_next.acceleration[i])
        step = abs(a_next - a_now)
        if (step >= cfg.acc_jump if jump
                else a_next * a_now < 0 and (cfg.acc_jump == 0 or step >= cfg.acc_jump)):
            st.until["rule 2"] = k + cfg.m2
        if not obs.power:
            st.until["rule 3"] = k + cfg.m3
        if bool(obs.load) != st.load:
            st.load = bool(obs.load)
            st.until["load"] = k + cfg.m_load
        a1, b0 = float(diag["a1"]), float(diag["b0"])
        if k - st.since >= cfg.settle and k - st.last_switch > 1 and st.estimates is not None \
                and st.estimates[0] == variant:
            _, a1_prev, b0_prev = st.estimates
            eps = abs(float(diag["prediction_error"]))
            if ((cfg.eps_max > 0 and eps >= cfg.eps_max)
                    or (cfg.b0_jump > 0 and abs(b0 - b0_prev) >= cfg.b0_jump * abs(b0_prev))
                    or (cfg.a1_jump > 0 and abs(a1 - a1_prev) >= cfg.a1_jump)):
                st.until["parameters"] = k + cfg.m_param
        st.estimates = (variant, a1, b0)
        st.s.append(float(diag["s"]))
        st.acc.append(a_next)

    @staticmethod
    def _choose(n: int, cfg: RuleConfig, st: _JointState) -> tuple[int, str]:
        """The decision for sample n = k+1, rules in priority order."""
        variant = st.variant
        if n - st.since < cfg.m1:
            return variant, "rule 1"
        for rule in WINDOW_RULES:
            if n <= st.until[rule]:
                return CONTROL_1, rule
        if len(st.s) == st.s.maxlen and len(st.acc) == st.acc.maxlen:
            s_star = abs(st.s[-1]) / max(abs(st.s[0]), cfg.s_floor)
            y_star = abs(st.acc[-1]) / max(abs(st.acc[0]), cfg.acc_floor)
            if s_star >= cfg.s0 and y_star < cfg.y0:
                return CONTROL_1, "rule 4"
        return CONTROL_2, "rule 5"
