"""The rule base of Sec. 3.4.2 (rule_supervisor.rules) on hand-built situations, and its configuration."""
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from arm_interfaces.param_file import node_parameters
from rule_supervisor.base import Decision
from rule_supervisor.registry import build_supervisor, default_params_file, supervisor_names, supervisor_type
from rule_supervisor.rules import RuleBase, RuleConfig
from arm_interfaces.signals import Observation, ReferencePoint

JOINTS = ("joint_1", "joint_2", "joint_3")
CFG = RuleConfig()  # joint 1's values of the seed: m1 = 5, m2 = 18, m3 = 12, m4 = m5 = 3


def point(acc):
    z = np.zeros(3)
    return ReferencePoint(z, z, np.full(3, float(acc)))


def obs(k, acc=1.0, acc_next=None, power=True, load=False):
    z = np.zeros(3)
    return Observation(k=k, t=0.01 * k, position=z, velocity=z, effort=z, reference=point(acc),
                       reference_next=point(acc if acc_next is None else acc_next), power=power, load=load)


def diag(variant, s=0.01, a1=1.0, b0=2e-3, eps=0.0, switched=False):
    return {"variant": variant, "a1": a1, "b0": b0, "prediction_error": eps, "command": 0.0, "s": s,
            "switched": switched}


class Loop:
    """Drives a one-joint rule base as the engine does: the decision of k is the variant of k+1."""

    def __init__(self, cfg=CFG, start=2, rule_2="jump"):
        self.sup = RuleBase({"joint_1": cfg}, rule_2=rule_2)
        self.variant = start
        self.sup.reset(obs(0), {"joint_1": start})
        self.k = 0
        self.log = []  # (k, variant in force at k, decision for k+1)

    def step(self, switched_by_us=True, **kw):
        """One sample; ``kw`` feed obs() (acc, acc_next, power, load) and diag() (s, a1, b0, eps)."""
        o = obs(self.k, **{key: kw[key] for key in ("acc", "acc_next", "power", "load") if key in kw})
        d = diag(self.variant, **{key: kw[key] for key in ("s", "a1", "b0", "eps") if key in kw},
                 switched=bool(self.log) and self.log[-1][1] != self.variant)
        (dec,) = self.sup.decide(o, {"joint_1": d})
        self.log.append((self.k, self.variant, dec))
        self.variant = dec.variant
        self.k += 1
        return dec

    def run(self, n, **kw):
        return [self.step(**kw) for _ in range(n)]


def sources(decisions):
    return [d.source for d in decisions]


# -- Rules 5 and 1 ----------------------------------------------------------------
def test_default_is_control_2_by_rule_5_after_the_start_hold():
    loop = Loop(start=2)
    out = loop.run(30)
    assert sources(out[:4]) == ["rule 1"] * 4
    assert all(d == Decision("joint_1", 2, "rule 5") or d.source == "rule 1" for d in out)
    assert {d.variant for d in out} == {2}
    assert math.isnan(out[-1].score)


def test_rule_1_holds_the_start_variant_for_m1_samples():
    loop = Loop(start=1)
    out = loop.run(8)
    # switched on at sample 0: in force on samples 0..4 (k - l1 < m1), control 2 from sample 5.
    assert [(d.variant, d.source) for d in out[:4]] == [(1, "rule 1")] * 4
    assert (out[4].variant, out[4].source) == (2, "rule 5")
    assert [v for _, v, _ in loop.log] == [1, 1, 1, 1, 1, 2, 2, 2]


def test_rule_1_blocks_a_rule_2_switch_until_m1_then_rule_2_fires():
    loop = Loop(start=2)
    loop.step()                                  # k = 0
    d1 = loop.step(acc=-6.0, acc_next=18.0)      # k = 1: discontinuity, window 2..19
    assert (d1.variant, d1.source) == (2, "rule 1")
    out = loop.run(3, acc=18.0)                  # k = 2, 3: still held; k = 4: decides sample 5
    assert sources(out) == ["rule 1", "rule 1", "rule 2"] and out[-1].variant == 1


def test_rule_1_blocks_a_rule_2_window_that_closes_before_it_lets_go():
    loop = Loop(cfg=replace(CFG, m2=2), start=2)
    loop.step()
    loop.step(acc=-6.0, acc_next=18.0)           # window 2..3, inside Rule 1's hold (samples 0..4)
    out = loop.run(5, acc=18.0)
    assert {d.variant for d in out} == {2}
    assert "rule 2" not in sources(out)


def test_rule_1_holds_after_every_switch_and_prevents_chattering():
    loop = Loop(start=2)
    loop.run(10)
    loop.step(acc=-6.0, acc_next=18.0)           # k = 10: control 1 for samples 11..28
    out = loop.run(30, acc=18.0)
    variants = [v for _, v, _ in loop.log]
    assert variants[11:29] == [1] * 18 and variants[29:] == [2] * (len(variants) - 29)
    assert sources(out[:4]) == ["rule 1"] * 4    # k = 11..14 (sample 11 switched on: hold to 15)
    assert set(sources(out[4:17])) == {"rule 2"} and out[17] == Decision("joint_1", 2, "rule 5")
    # after the switch back to 2 at sample 29: held for m1 samples
    assert sources(out[18:22]) == ["rule 1"] * 4


def test_rule_1_follows_a_switch_made_by_someone_else():
    sup = RuleBase({"joint_1": CFG})
    sup.reset(obs(0), {"joint_1": 2})
    for k in range(10):
        sup.decide(obs(k), {"joint_1": diag(2)})
    # sample 10: the controller reports variant 3 (an external --change): held on 3 for m1 samples
    out = [sup.decide(obs(k), {"joint_1": diag(3, switched=(k == 10))})[0] for k in range(10, 16)]
    assert [(d.variant, d.source) for d in out[:4]] == [(3, "rule 1")] * 4
    assert (out[4].variant, out[4].source) == (2, "rule 5")


# -- Rule 2 -------------------------------------------------------------------------
@pytest.mark.parametrize("acc, acc_next, fires", [
    (-6.4, 18.7, True),     # composite at 0.4 s
    (3.0, -3.0, True),      # a jump of 6 >= acc_jump 5
    (2.0, -2.0, False),     # a sign change of 4 < acc_jump: a smooth crossing
    (0.0, 18.0, False),     # an exact zero is not a sign change (ratio 0 / undefined)
    (-0.0, 18.0, False),
    (18.0, 0.0, False),
    (1e-12, -1e-12, False),  # tiny values
    (5.0, 30.0, False),     # a jump without a sign change
])
def test_rule_2_sign_change_reading_fires_on_a_sign_change_that_is_a_jump(acc, acc_next, fires):
    loop = Loop(start=2, rule_2="sign_change")
    loop.run(10)
    d = loop.step(acc=acc, acc_next=acc_next)
    assert (d.variant, d.source) == ((1, "rule 2") if fires else (2, "rule 5"))


@pytest.mark.parametrize("acc, acc_next, fires", [
    (-6.4, 18.7, True),     # composite at 0.4 s
    (0.0, 18.0, True),      # the step's jump from rest: a discontinuity although no sign change
    (-0.0, 18.0, True),
    (18.0, 0.0, True),
    (5.0, 30.0, True),      # a jump without a sign change
    (3.0, -3.0, True),      # 6 >= acc_jump 5
    (2.0, -2.0, False),     # 4 < acc_jump: a smooth crossing
    (10.0, 14.0, False),    # smooth growth
])
def test_rule_2_fires_on_any_acceleration_jump_of_the_threshold(acc, acc_next, fires):
    """The headline reading, the prose: "Rule 2 is fired when there is a discontinuity in acceleration"
    (OCR line 3523): |y''_d(k+1) - y''_d(k)| >= acc_jump, a jump from 0 included."""
    loop = Loop(start=2)
    loop.run(10)
    d = loop.step(acc=acc, acc_next=acc_next)
    assert (d.variant, d.source) == ((1, "rule 2") if fires else (2, "rule 5"))


def test_rule_2_reading_is_a_declared_option():
    assert RuleBase({"joint_1": CFG}).rule_2 == "jump"
    with pytest.raises(ValueError, match="rule_2 must be one of jump, sign_change"):
        RuleBase({"joint_1": CFG}, rule_2="ratio")
    with pytest.raises(ValueError, match="joint_1: rule_2 jump needs acc_jump > 0"):
        RuleBase({"joint_1": replace(CFG, acc_jump=0.0)})
    sup = build_supervisor("rules", JOINTS, 0.01, overrides={"rule_2": "sign_change"})
    assert sup.rule_2 == "sign_change"


def test_rule_2_literal_form_fires_on_any_sign_change():
    """sign_change with acc_jump = 0: y''_d(k+1) / y''_d(k) < 0 as the scan writes it, smooth crossings included."""
    literal = replace(CFG, acc_jump=0.0)
    for acc, acc_next, fires in ((2.0, -2.0, True), (1e-12, -1e-12, True), (0.0, 18.0, False), (5.0, 30.0, False)):
        loop = Loop(cfg=literal, start=2, rule_2="sign_change")
        loop.run(10)
        d = loop.step(acc=acc, acc_next=acc_next)
        assert (d.variant, d.source) == ((1, "rule 2") if fires else (2, "rule 5")), (acc, acc_next)


def test_common_selection_switches_every_joint_at_the_same_sample():
    """selection = common (Sec. 3.5.4): joint 3's Rule 2 switches all three joints; per joint only joint 3."""
    cfgs = {"joint_1": CFG, "joint_2": CFG, "joint_3": replace(CFG, acc_jump=2.5)}
    for selection in ("common", "per_joint"):
        sup = RuleBase(cfgs, selection=selection)
        variants = dict.fromkeys(JOINTS, 2)
        sup.reset(obs(0), variants)
        seen = []
        for k in range(40):
            o = obs(k, acc=-1.5, acc_next=1.5) if k == 10 else obs(k)
            ds = sup.decide(o, {j: diag(variants[j]) for j in JOINTS})
            variants = {d.joint: d.variant for d in ds}
            seen.append(tuple(variants[j] for j in JOINTS))
            if k == 10:
                at_jump = [d.source for d in ds]
        if selection == "common":
            assert all(len(set(v)) == 1 for v in seen)
            assert seen[9] == (2, 2, 2) and seen[10] == (1, 1, 1)
            assert at_jump == ["rule 2 (joint_3)"] * 3
        else:
            assert seen[10] == (2, 2, 1)
    with pytest.raises(ValueError, match="selection must be one of per_joint, common"):
        RuleBase(cfgs, selection="majority")


def test_rule_2_uses_the_joint_s_own_threshold():
    sup = RuleBase({"joint_1": CFG, "joint_3": replace(CFG, acc_jump=2.5)})
    sup.reset(obs(0), {"joint_1": 2, "joint_3": 2})
    for k in range(10):
        sup.decide(obs(k), {j: diag(2) for j in ("joint_1", "joint_3")})
    d1, d3 = sup.decide(obs(10, acc=-1.5, acc_next=1.5), {j: diag(2) for j in ("joint_1", "joint_3")})
    assert (d1.joint, d1.source, d3.joint, d3.source) == ("joint_1", "rule 5", "joint_3", "rule 2")


# -- Rule 3 and the priority order ---------------------------------------------------
def test_rule_3_power_failure_holds_control_1_m3_samples_after_the_last_failed_sample():
    loop = Loop(start=2)
    loop.run(20)
    loop.run(4, power=False)                     # samples 20..23 without power
    loop.run(20)
    variants = [v for _, v, _ in loop.log]
    assert variants[:21] == [2] * 21
    assert variants[21:36] == [1] * 15 and variants[36] == 2      # 23 + m3 = 35 is the last
    assert loop.log[20][2].source == "rule 3"
    assert {loop.log[k][2].source for k in range(25, 35)} == {"rule 3"}


def test_rule_2_beats_rule_3_beats_rule_4():
    loop = Loop(start=2)
    loop.run(10, s=0.01)
    d = loop.step(s=0.05, power=False)           # s* = 5 >= S0 and no power: Rule 3 wins
    assert (d.variant, d.source) == (1, "rule 3")
    loop = Loop(start=2)
    loop.run(10)
    d = loop.step(acc=-6.0, acc_next=18.0, power=False)
    assert (d.variant, d.source) == (1, "rule 2")


def test_rule_1_beats_rule_3():
    loop = Loop(start=2)
    d = loop.step(power=False)                   # k = 0, inside the start hold
    assert (d.variant, d.source) == (2, "rule 1")
    out = loop.run(4)
    assert sources(out) == ["rule 1", "rule 1", "rule 1", "rule 3"]   # the window 1..12 is still open


# -- Rule 4 -------------------------------------------------------------------------
def test_rule_4_fires_when_s_grows_by_s0_and_the_own_acceleration_does_not():
    loop = Loop(start=2)
    loop.run(10, s=0.01)
    loop.run(2, s=0.012)
    d = loop.step(s=0.02)                        # s(k)/s(k-3) = 2 >= 1.8, y* = 1 < 3.8
    assert (d.variant, d.source) == (1, "rule 4")


def test_rule_4_needs_both_conditions():
    loop = Loop(start=2)
    loop.run(10, s=0.01)
    assert loop.step(s=0.017).source == "rule 5"           # s* = 1.7 < S0
    loop = Loop(start=2)
    loop.run(10, s=0.01, acc=1.0)
    loop.run(2, s=0.01, acc=1.0, acc_next=2.0)
    # y''_d(k+1) = 4 against y''_d(k+1-m5) = 1 (history: 1, 2, 2, 4): y* = 4 >= Y0 -> effective inertia
    d = loop.step(s=0.03, acc=2.0, acc_next=4.0)
    assert (d.variant, d.source) == (2, "rule 5")
    loop = Loop(start=2)
    loop.run(10, s=0.01, acc=1.0)
    loop.run(2, s=0.01, acc=1.0, acc_next=2.0)
    d = loop.step(s=0.03, acc=2.0, acc_next=3.7)           # y* = 3.7 < Y0
    assert (d.variant, d.source) == (1, "rule 4")


def test_rule_4_compares_magnitudes_and_floors_the_denominators():
    loop = Loop(start=2)
    loop.run(10, s=-0.01)
    assert loop.step(s=0.02).source == "rule 4"            # |s| doubled through a sign change
    loop = Loop(start=2)
    loop.run(10, s=0.0)
    assert loop.step(s=0.008).source == "rule 5"           # 0.008 / s_floor 0.005 = 1.6 < S0
    loop = Loop(start=2)
    loop.run(10, s=0.0)
    assert loop.step(s=0.01).source == "rule 4"            # 0.01 / 0.005 = 2
    loop = Loop(start=2)
    loop.run(10, s=0.01, acc=0.0)
    d = loop.step(s=0.03, acc=0.0, acc_next=3.0)           # y* = 3 / acc_floor 1 = 3 < Y0
    assert d.source == "rule 4"


def test_rule_4_waits_for_m4_samples_of_history():
    cfg = replace(CFG, m1=1)                     # no start hold, so Rule 4 could act at once
    loop = Loop(cfg=cfg, start=2)
    out = [loop.step(s=s) for s in (0.01, 0.1, 1.0)]       # s* would be 10, 100, but only 1-3 samples seen
    assert sources(out) == ["rule 5"] * 3
    assert loop.step(s=10.0).source == "rule 4"            # k = 3: s(3) / s(0) = 1000


# -- Table 3.1 ----------------------------------------------------------------------
def test_grasping_an_unknown_load_gives_control_1_for_m_load_samples():
    loop = Loop(start=2)
    loop.run(30)
    d = loop.step(load=True)                     # k = 30: the grasp
    assert (d.variant, d.source) == (1, "load")
    loop.run(30, load=True)
    variants = [v for _, v, _ in loop.log]
    assert variants[31:49] == [1] * 18 and variants[49:] == [2] * (len(variants) - 49)
    assert {loop.log[k][2].source for k in range(35, 48)} == {"load"}


def test_releasing_the_load_counts_too_but_a_load_from_the_start_does_not():
    loop = Loop(start=2)
    loop.sup.reset(obs(0, load=True), {"joint_1": 2})
    out = loop.run(20, load=True)
    assert {d.variant for d in out} == {2}
    assert loop.step(load=False).source == "load"


@pytest.mark.parametrize("field, value, kw, after", [
    ("eps_max", 0.05, {"eps": 0.06}, {}),        # one large a-priori prediction error
    ("b0_jump", 0.2, {"b0": 2.6e-3}, {"b0": 2.6e-3}),   # b^_0 +30 % in one sample, then steady
    ("a1_jump", 0.05, {"a1": 0.9}, {"a1": 0.9}),
])
def test_a_discontinuity_in_model_parameters_gives_control_1(field, value, kw, after):
    cfg = replace(CFG, **{field: value})
    loop = Loop(cfg=cfg, start=2)
    loop.run(20)
    d = loop.step(**kw)
    assert (d.variant, d.source) == (1, "parameters")
    loop.run(20, **after)                        # no further discontinuity: the window ends
    variants = [v for _, v, _ in loop.log]
    assert variants[21:21 + cfg.m_param] == [1] * cfg.m_param and variants[-1] == 2
    # with the threshold at 0 (the bundled setting) the test is off
    loop = Loop(start=2)
    loop.run(20)
    assert loop.step(**kw).source == "rule 5"


def test_parameter_tests_wait_settle_samples_after_a_switch():
    cfg = replace(CFG, eps_max=0.05)
    loop = Loop(cfg=cfg, start=2)
    assert loop.run(10, eps=0.06)[-1].source == "rule 5"   # k = 9 < settle = 10 after the start
    assert loop.step(eps=0.06).source == "parameters"      # k = 10


def test_the_rules_are_per_joint():
    sup = RuleBase({j: CFG for j in JOINTS})
    sup.reset(obs(0), dict.fromkeys(JOINTS, 2))
    for k in range(10):
        sup.decide(obs(k), {j: diag(2) for j in JOINTS})
    out = sup.decide(obs(10), {"joint_1": diag(2), "joint_2": diag(2, s=0.05), "joint_3": diag(2)})
    assert [(d.joint, d.variant, d.source) for d in out] == [
        ("joint_1", 2, "rule 5"), ("joint_2", 1, "rule 4"), ("joint_3", 2, "rule 5")]
    with pytest.raises(ValueError, match="no diagnostics for joint 'joint_3'"):
        sup.decide(obs(11), {"joint_1": diag(2), "joint_2": diag(2)})


# -- configuration -----------------------------------------------------------------
@pytest.mark.parametrize("kw, needle", [
    ({"m1": 0}, "m1 must be at least 1"),
    ({"m2": 2.5}, "m2 must be an integer"),
    ({"m3": True}, "m3 must be an integer"),
    ({"m4": "3"}, "m4 must be an integer"),
    ({"y0": 0.0}, "y0 must be > 0"),
    ({"s0": -1.8}, "s0 must be > 0"),
    ({"y0": float("nan")}, "y0 must be a finite number"),
    ({"s_floor": float("inf")}, "s_floor must be a finite number"),
    ({"acc_jump": -1.0}, "acc_jump must be >= 0"),
    ({"eps_max": -0.1}, "eps_max must be >= 0"),
    ({"s0": "1.8"}, "s0 must be a finite number"),
    ({"a1_jump": False}, "a1_jump must be a finite number"),
])
def test_rule_config_validation(kw, needle):
    with pytest.raises(ValueError, match=needle):
        RuleConfig(**kw)


def test_rule_config_is_frozen_and_takes_ints_for_floats():
    cfg = RuleConfig(y0=4)
    assert cfg.y0 == 4.0 and isinstance(cfg.y0, float)
    with pytest.raises(Exception):
        cfg.y0 = 3.0
    assert (CFG.y0, CFG.s0, CFG.m1, CFG.m2, CFG.m3, CFG.m4, CFG.m5) == (3.80, 1.80, 5, 18, 12, 3, 3)


def test_rule_base_refuses_a_bad_setup():
    with pytest.raises(ValueError, match="at least one joint"):
        RuleBase({})
    with pytest.raises(ValueError, match="expected a RuleConfig"):
        RuleBase({"joint_1": {"y0": 3.8}})
    sup = RuleBase({"joint_1": CFG})
    with pytest.raises(RuntimeError, match="before reset"):
        sup.decide(obs(0), {"joint_1": diag(2)})
    with pytest.raises(ValueError, match="no start variant for joint"):
        sup.reset(obs(0), {})


def test_bundled_parameter_file():
    path = default_params_file()
    data = yaml.safe_load(path.read_text())
    assert set(data) == {"supervisor"}
    values = node_parameters(path, "supervisor")
    assert values["mode"] == "rules"
    sup = build_supervisor("rules", JOINTS, 0.01)
    assert isinstance(sup, RuleBase) and sup.name == "rules" and sup.joint_names == JOINTS
    # joint 1: the seed's values
    c1 = sup.configs["joint_1"]
    assert (c1.y0, c1.s0, c1.m1, c1.m2, c1.m3, c1.m4, c1.m5) == (3.80, 1.80, 5, 18, 12, 3, 3)
    # every field of every joint is in the file (nothing silently defaulted)
    for j in JOINTS:
        assert {f"{j}.{name}" for name in RuleConfig.names()} <= set(values), j
    # fixed from the training scenarios (arm_runtime/thresholds.py): joint 3's reference
    # accelerations are smaller, so is its threshold
    assert 0 < sup.configs["joint_3"].acc_jump < sup.configs["joint_1"].acc_jump
    assert values["selection"] == "per_joint" and sup.selection == "per_joint"
    assert build_supervisor(None, JOINTS, 0.01).name == "rules"   # name from the file's mode


def test_registry_and_parameter_errors(tmp_path):
    assert "rules" in supervisor_names() and supervisor_type("rules") is RuleBase
    with pytest.raises(ValueError, match="unknown supervisor 'nope'; known: .*rules"):
        build_supervisor("nope", JOINTS, 0.01)
    with pytest.raises(ValueError, match="not found"):
        build_supervisor("rules", JOINTS, 0.01, tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("supervisor:\n  ros__parameters:\n    joint_2:\n      m1: 0\n")
    with pytest.raises(ValueError, match="joint_2: m1 must be at least 1"):
        build_supervisor("rules", JOINTS, 0.01, bad)
    typo = tmp_path / "typo.yaml"
    typo.write_text("supervisor:\n  ros__parameters:\n    joint_1.yo: 3.8\n")
    with pytest.raises(ValueError, match="unknown supervisor parameter.*joint_1.yo"):
        build_supervisor("rules", JOINTS, 0.01, typo)
    flat = tmp_path / "flat.yaml"
    flat.write_text("/**:\n  ros__parameters:\n    joint_2.s0: 2.5\n    mode: rules\n    max_retries: 3\n"
                    "    joint_7.s0: 9.0\n")
    sup = build_supervisor("rules", JOINTS, 0.01, flat)
    assert sup.configs["joint_2"].s0 == 2.5 and sup.configs["joint_1"] == RuleConfig()
