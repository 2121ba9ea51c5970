"""The contract every registered supervisor meets (as test/control/test_controllers.py's for the laws).

Each is built as the ``supervisor`` node builds it (bundled parameter file), started on sample 0,
and fed a run of observations with MRAC diagnostics records - the same records the controllers
publish and the node decodes - and must answer one decision per joint per sample, for known
joints and variants, deterministically, and refuse to decide before it is started.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from arm_interfaces.diagnostics import MracDiagnostics
from arm_interfaces.signals import Observation, ReferencePoint
from rule_supervisor.base import Decision, Supervisor, variant_switches
from rule_supervisor.registry import build_supervisor, supervisor_names, supervisor_type
from stanford_arm_sim.dh import ARM_JOINTS

T = 0.01
VARIANTS = {1, 2, 3}


def samples(n=120):
    """A reference with an acceleration sign change and a load event, and drifting estimates."""
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        acc = np.full(3, 1.0 if k < 60 else -1.0)
        ref = ReferencePoint(np.full(3, 0.01 * k), np.full(3, 0.1), acc)
        obs = Observation(k=k, t=k * T, position=rng.standard_normal(3) * 1e-3, velocity=rng.standard_normal(3),
                          effort=np.zeros(3), reference=ref, reference_next=ref, power=k != 90, load=k >= 80)
        diags = {j: MracDiagnostics(variant=2, a1=1.0 + 1e-3 * rng.standard_normal(), b0=2e-3 * (1 + 0.1 * k / n),
                                    prediction_error=1e-3 * rng.standard_normal(), command=float(rng.standard_normal()),
                                    s=0.05 * rng.standard_normal())
                 for j in ARM_JOINTS}
        out.append((obs, diags))
    return out


def drive(sup: Supervisor, run) -> list[list[Decision]]:
    """As the engine drives it: the diagnostics carry the variant the decisions put in force."""
    variants = {j: 2 for j in ARM_JOINTS}
    sup.reset(run[0][0], dict(variants))
    out = []
    for obs, diags in run:
        diags = {j: MracDiagnostics(**{**dict(d), "variant": variants[j]}) for j, d in diags.items()}
        decisions = sup.decide(obs, diags)
        out.append(decisions)
        variant_switches(decisions, variants)    # in force from k+1: the next diagnostics report it
    return out


@pytest.mark.parametrize("name", supervisor_names())
def test_contract_every_supervisor_decides_every_joint_every_sample(name):
    cls = supervisor_type(name)
    assert issubclass(cls, Supervisor) and cls.name == name
    run = samples()
    first = drive(build_supervisor(name, ARM_JOINTS, T), run)
    for k, decisions in enumerate(first):
        assert sorted(d.joint for d in decisions) == sorted(ARM_JOINTS), (name, k)
        for d in decisions:
            assert isinstance(d, Decision) and d.variant in VARIANTS, (name, k, d)
            assert isinstance(d.source, str) and d.source and isinstance(d.score, float), (name, k, d)
            assert math.isnan(d.score) or math.isfinite(d.score), (name, k, d)
    again = drive(build_supervisor(name, ARM_JOINTS, T), run)
    assert [[(d.joint, d.variant, d.source) for d in ds] for ds in again] == \
        [[(d.joint, d.variant, d.source) for d in ds] for ds in first], "deterministic"


@pytest.mark.parametrize("name", supervisor_names())
def test_contract_deciding_before_reset_or_without_a_start_variant_is_refused(name):
    obs, diags = samples(1)[0]
    with pytest.raises(RuntimeError, match="before reset"):
        build_supervisor(name, ARM_JOINTS, T).decide(obs, diags)
    with pytest.raises(ValueError):
        build_supervisor(name, ARM_JOINTS, T).reset(obs, {"joint_1": 2})


@pytest.mark.parametrize("name", supervisor_names())
def test_contract_an_unknown_name_or_file_is_a_value_error(name, tmp_path):
    with pytest.raises(ValueError, match="not found"):
        build_supervisor(name, ARM_JOINTS, T, tmp_path / "missing.yaml")


def test_the_switching_rule_decided_at_k_in_force_at_k_plus_1_explicit_changes_win():
    ds = [Decision("joint_1", 3, "rule 1"), Decision("joint_2", 2, "rule 2"), Decision("joint_3", 1, "rule 3"),
          Decision("joint_1", 1, "rule 4")]
    upcoming = {"joint_1": 2, "joint_2": 2, "joint_3": 2}
    switches = variant_switches(ds, upcoming, given={"joint_3"})
    assert [(d.joint, d.variant) for d in switches] == [("joint_1", 3), ("joint_1", 1)]
    assert upcoming == {"joint_1": 1, "joint_2": 2, "joint_3": 2}
