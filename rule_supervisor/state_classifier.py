"""Beyond the dissertation: a classifier given the inputs the rules depend on.

The dissertation's net (:mod:`.classifier`, 11-11-20-1, inputs the reference at
k+1 and the power and load status) has no memory, while the rule base decides
from its windows (Rule 1's hold, the windows of Rules 2 and 3, of the load and
the parameter rules) and from the controller's s(k) (Rule 4); so it cannot copy
them (docs/composite_report.md). Here each joint's net sees the rule base's own
state, kept by the rule base's fact-keeping step (:meth:`.rules.RuleBase._observe`,
the same code, so the same windows), as :data:`FEATURES`:

* Rule 1: samples since the variant in force was switched on, in units of m_1
  (capped at 2), and that variant (1 or 2);
* each window rule: samples left in its window over the window's length,
  clipped to [-1, 1] (> 0: open);
* Rule 4: log(s* / S_0) and log(Y_0 / y*), clipped to [-3, 3] (-3 before m_4,
  m_5 samples of history): both > 0 when Rule 4 fires.

What is learnt is the rules' *decision* (their priority order and thresholds
on these quantities), from the same teacher runs as the dissertation's net.
One net :data:`SIZES` per joint, RLS (3.34)-(3.36) as the dissertation trains
its net, deterministic from the seed. It is a study of what the inputs allow,
not a replacement of the rule base: it keeps the rule base's state machine, so
it cannot decide faster than the rules (it does their fact-keeping and then
evaluates a net instead of the priority list); the composite report measures
both times.
"""
from __future__ import annotations

import math

import numpy as np

from arm_networks.mlp import InputScaler, Mlp
from arm_networks.training import RlsTrainer

from .base import Decision, Supervisor
from .rules import CONTROL_1, CONTROL_2, WINDOW_RULES, RuleBase, _JointState

SIZES = (8, 8, 1)
THRESHOLD = 1.5
FEATURES = ("since switch / m1", "variant in force") + tuple(f"{r} window left" for r in WINDOW_RULES) + (
    "log(s*/S0)", "log(Y0/y*)")
_WINDOW_LENGTH = {"rule 2": "m2", "rule 3": "m3", "load": "m_load", "parameters": "m_param"}


def state_features(n: int, cfg, st: _JointState) -> list[float]:
    """The inputs of one joint's net for the decision of sample n = k+1 (after ``_observe`` of k)."""
    x = [min((n - st.since) / cfg.m1, 2.0), float(st.variant)]
    for rule in WINDOW_RULES:
        left = (st.until[rule] - n + 1) / getattr(cfg, _WINDOW_LENGTH[rule])
        x.append(max(-1.0, min(1.0, left)))
    if len(st.s) == st.s.maxlen and len(st.acc) == st.acc.maxlen:
        s_star = abs(st.s[-1]) / max(abs(st.s[0]), cfg.s_floor)
        y_star = abs(st.acc[-1]) / max(abs(st.acc[0]), cfg.acc_floor)
        a = math.log(max(s_star, 1e-12) / cfg.s0)
        b = math.log(cfg.y0 / max(y_star, 1e-12))
        x += [max(-3.0, min(3.0, a)), max(-3.0, min(3.0, b))]
    else:
        x += [-3.0, -3.0]
    return x


class StateClassifierSupervisor(Supervisor):
    """Per joint, a net on :func:`state_features` decides control 1 (score < threshold) or 2."""

    name = "state_classifier"
    reads_state = False     # the sample index, the reference, power, load and the diagnostics

    def __init__(self, rules: RuleBase, nets: dict, threshold: float = THRESHOLD):
        if rules.selection != "per_joint":
            raise ValueError("the state classifier copies the per-joint rule base")
        missing = [j for j in rules.joint_names if j not in nets]
        if missing:
            raise ValueError(f"no net for joint(s) {', '.join(missing)}")
        self.rules, self.nets, self.threshold = rules, dict(nets), float(threshold)
        self.joint_names = rules.joint_names

    def reset(self, obs, variants):
        self.rules.reset(obs, variants)

    def features(self, obs, diagnostics) -> list[list[float]]:
        """Advance the rule state by sample k; every joint's inputs for the decision of k+1."""
        out = []
        for i, joint in enumerate(self.joint_names):
            cfg, st = self.rules.configs[joint], self.rules.state[joint]
            RuleBase._observe(obs, i, cfg, st, diagnostics[joint], self.rules.rule_2 == "jump")
            out.append(state_features(obs.k + 1, cfg, st))
        return out

    def decide(self, obs, diagnostics) -> list[Decision]:
        xs = self.features(obs, diagnostics)
        out = []
        for joint, x in zip(self.joint_names, xs):
            score = float(self.nets[joint].forward(np.asarray(x))[0])
            if not math.isfinite(score):
                variant = self.rules.state[joint].variant
            else:
                variant = CONTROL_1 if score < self.threshold else CONTROL_2
            out.append(Decision(joint, variant, "state classifier", score))
        return out


class FeatureTeacher(Supervisor):
    """The rule base deciding (its decisions applied), with every sample's state features recorded
    from a second rule state fed the same samples: the data set of the state classifier."""

    name = "rules"

    def __init__(self, rules: RuleBase, shadow: RuleBase):
        self.rules, self.shadow = rules, shadow
        self.x, self.y = [], []

    def reset(self, obs, variants):
        self.rules.reset(obs, variants)
        self.shadow.reset(obs, variants)

    def decide(self, obs, diagnostics):
        decisions = self.rules.decide(obs, diagnostics)
        row = []
        for i, joint in enumerate(self.shadow.joint_names):
            cfg, st = self.shadow.configs[joint], self.shadow.state[joint]
            RuleBase._observe(obs, i, cfg, st, diagnostics[joint], self.shadow.rule_2 == "jump")
            row.append(state_features(obs.k + 1, cfg, st))
        self.x.append(row)
        self.y.append([d.variant for d in decisions])
        return decisions


def train(X: np.ndarray, Y: np.ndarray, joints, seed: int = 0, epochs: int = 20, lam: float = 0.99,
          p0: float = 100.0) -> dict:
    """One net per joint on (X[:, j, :], Y[:, j]) with RLS; X (n, joints, features), Y (n, joints) of 1/2."""
    nets = {}
    for i, joint in enumerate(joints):
        x, y = X[:, i, :], Y[:, i].astype(float)
        net = Mlp.create(SIZES, seed=seed, scaler=InputScaler.fit(x, "range"))
        trainer = RlsTrainer(net, lam=lam, p0=p0, order="shuffle", seed=seed)
        for _ in range(epochs):
            trainer.epoch(x, y)
        nets[joint] = trainer.net
    return nets


def classify(nets: dict, X: np.ndarray, joints, threshold: float = THRESHOLD) -> np.ndarray:
    """Decisions (n, joints) of the nets on recorded features (teacher forced)."""
    out = np.empty(X.shape[:2], dtype=int)
    for i, joint in enumerate(joints):
        scores = np.array([float(nets[joint].forward(x)[0]) for x in X[:, i, :]])
        out[:, i] = np.where(scores < threshold, CONTROL_1, CONTROL_2)
    return out
