"""The supervisor inside the in-process engine: composite under the rule base (issue 4)."""
import csv

import numpy as np
import pytest

from arm_runtime.engine import ParameterChange, build_controllers, decision_changes, run_closed_loop
from arm_graph.experiment import main, run_one
from stanford_arm_sim.metrics import ee_error
from arm_graph.run_io import read_run_csv, run_columns
from rule_supervisor.base import Decision, Supervisor
from rule_supervisor.registry import build_supervisor
from stanford_arm_sim.scenario import load_scenario

T = 0.01
JOINTS = ("joint_1", "joint_2", "joint_3")
FIELDS = ("t", "position", "velocity", "effort", "command", "power", "load", "saturations", "limit_hits",
          "variant")


def supervised(scenario="composite", controller="mrac2", changes=(), **kw):
    return run_closed_loop(load_scenario(scenario), build_controllers(controller, JOINTS, T),
                           changes=tuple(changes), supervisor=build_supervisor("rules", JOINTS, T), **kw)


@pytest.fixture(scope="module")
def composite():
    return supervised()


def switches(log):
    """(k, joint, variant) wherever a joint's variant in force changes from k-1 to k."""
    out = []
    for i, j in enumerate(log.joint_names):
        for k in np.nonzero(np.diff(log.variant[:, i]))[0] + 1:
            out.append((int(k), j, int(log.variant[k, i])))
    return sorted(out)


def assert_same_run(a, b):
    for f in FIELDS:
        assert getattr(a, f).tobytes() == getattr(b, f).tobytes(), f
    assert (a.status, a.message) == (b.status, b.message)


def test_composite_under_rules_is_deterministic(composite):
    again = supervised()
    assert_same_run(composite, again)
    assert composite.decisions == again.decisions
    assert composite.status == "finished"


def test_switches_happen_and_follow_the_events(composite):
    sw = switches(composite)
    by_joint = {j: [s for s in sw if s[1] == j] for j in JOINTS}
    assert all(len(v) >= 4 for v in by_joint.values()), by_joint
    assert set(composite.variant[:-1].ravel()) == {1, 2}
    assert (composite.variant[0] == 2).all()
    src = {(k, j): s for k, j, _, s, _ in composite.decisions}
    # the acceleration jumps at 0.4 s (sample 40) on joints 1 and 2: Rule 2, once Rule 1 lets go (the
    # quintic's start at 0.2 s, a change of 6.4 rad/s^2 per sample above acc_jump 6.2, fired it before)
    for j in ("joint_1", "joint_2"):
        assert "rule 2" in [src[(k, j)] for k in range(39, 39 + 5)]
        assert (composite.variant[39 + 5:57, JOINTS.index(j)] == 1).all()
    # grasp at 2.4 s (sample 240) and power failure at 3.0 s (sample 300): every joint on control 1
    for j in JOINTS:
        assert src[(240, j)] == "load" and (composite.variant[241:259, JOINTS.index(j)] == 1).all()
        # (a joint that is on control 1 already and just switched is held there by Rule 1 first)
        assert src[(300, j)] in ("rule 3", "rule 1") and (composite.variant[301:316, JOINTS.index(j)] == 1).all()
        assert "rule 3" in [src[(k, j)] for k in range(300, 306)]


def test_the_decision_log_explains_every_switch(composite):
    n = len(composite.t)
    assert len(composite.decisions) == 3 * (n - 1)          # one per joint per stepped sample
    by = {(k, j): (v, s) for k, j, v, s, _ in composite.decisions}
    for k, j, v in switches(composite):
        variant, source = by[(k - 1, j)]                      # decided on k-1, in force from k
        assert variant == v and source in ("rule 2", "rule 3", "rule 4", "rule 5", "load", "parameters")
    for k, j, v, source, score in composite.decisions:
        assert composite.variant[k + 1, JOINTS.index(j)] == v  # every decision of k is in force at k+1
        assert np.isnan(score)
        if source == "rule 1":
            assert v == composite.variant[k, JOINTS.index(j)]  # Rule 1 never switches


def test_a_supervised_run_equals_the_run_given_its_decisions_as_changes(composite):
    index = {j: i for i, j in enumerate(JOINTS)}
    changes = [ParameterChange(k + 1, j, {"variant": v}) for k, j, v, _, _ in composite.decisions
               if v != composite.variant[k, index[j]]]
    assert changes == decision_changes(composite) and len(changes) == len(switches(composite))
    plain = run_closed_loop(load_scenario("composite"), build_controllers("mrac2", JOINTS, T), changes=changes)
    assert plain.decisions == []
    assert_same_run(composite, plain)
    unsupervised = run_one("composite", "mrac2")
    assert unsupervised.position.tobytes() != composite.position.tobytes()


def test_supervision_composes_with_given_changes():
    given = [ParameterChange(100, "joint_2", {"variant": 3}), ParameterChange(150, "joint_1", {"forgetting": 0.97})]
    log = supervised(changes=given)
    # the given variant wins over the supervisor's decision of sample 99 (rule 5: control 2) ...
    assert [d[2:4] for d in log.decisions if d[:2] == (99, "joint_2")] == [(2, "rule 5")]
    assert log.variant[100, 1] == 3 and (100, "joint_2") not in {(c.k, c.joint) for c in decision_changes(log, given)}
    # ... and Rule 1 then holds it, as after any switch
    assert [d[3] for d in log.decisions if d[1] == "joint_2" and 100 <= d[0] < 104] == ["rule 1"] * 4
    plain = run_closed_loop(load_scenario("composite"), build_controllers("mrac2", JOINTS, T),
                            changes=given + decision_changes(log, given))
    assert_same_run(log, plain)


def test_unsupervised_runs_log_the_variant_and_no_decisions():
    log = run_one("composite", "mrac1", duration=0.5, changes=[ParameterChange(20, "joint_3", {"variant": 2})])
    assert log.decisions == [] and log.variant.shape == (51, 3)
    assert (log.variant[:20] == 1).all() and (log.variant[20:, 2] == 2).all() and (log.variant[:, :2] == 1).all()
    pid = run_one("composite", "pid", duration=0.2)
    assert pid.variant.shape == (21, 3) and not pid.variant.any()


@pytest.mark.parametrize("controller", ["pid", "computed_torque"])
def test_supervising_a_controller_without_variants_is_refused(controller):
    with pytest.raises(ValueError, match="no variant parameter.*supervise mrac"):
        supervised(controller=controller)


def test_a_supervisor_deciding_for_an_unknown_joint_is_an_error():
    class Bad(Supervisor):
        name = "bad"

        def reset(self, obs, variants):
            pass

        def decide(self, obs, diagnostics):
            return [Decision("joint_9", 1, "bad")]

    with pytest.raises(ValueError, match="joint 'joint_9'"):
        run_closed_loop(load_scenario("composite"), build_controllers("mrac2", JOINTS, T), steps=5, supervisor=Bad())


@pytest.mark.parametrize("reads_state", [True, False])
def test_a_unit_is_handed_the_state_only_if_it_reads_it(reads_state):
    """``Supervisor.reads_state``: a unit that does not read the plant's state is handed every
    sample without it (so the graph's supervisor need not take /joint_states), one that does, with."""
    from arm_interfaces.signals import without_state

    class Probe(Supervisor):
        name = "probe"

        def __init__(self, reads):
            self.reads_state, self.seen = reads, []

        def reset(self, obs, variants):
            self.seen.append(obs)

        def decide(self, obs, diagnostics):
            self.seen.append(obs)
            return []

    def run(unit):
        run_closed_loop(load_scenario("composite"), build_controllers("mrac2", JOINTS, T), steps=5, supervisor=unit)
        return unit.seen

    got, plant = run(Probe(reads_state)), run(Probe(True))
    assert len(got) == len(plant) == 6        # reset at sample 0, then samples 0 .. 4
    for g, obs in zip(got, plant):
        want = obs if reads_state else without_state(obs)
        assert (g.k, g.t, g.power, g.load) == (want.k, want.t, want.power, want.load)
        assert g.reference_next.acceleration.tobytes() == want.reference_next.acceleration.tobytes()
        if reads_state:
            assert g.position.tobytes() == obs.position.tobytes() and g.effort.tobytes() == obs.effort.tobytes()
        else:
            assert g.position is g.velocity is g.effort is None and obs.position is not None
    for unit in ("rules", "classifier"):
        assert build_supervisor(unit, JOINTS, T).reads_state is False


def test_rules_beat_both_fixed_controls_on_composite_with_the_applied_estimator_input():
    """With the estimators told the applied effort. Under the default (commanded) input the switch
    to control 1 at the power failure restarts its estimator just when the data lie, and the
    rule-switched run is worse than both fixed controls: docs/composite_report.md reports both."""
    def rms(log, start=0):
        e = ee_error(log.position, log.ref_position)[start:]
        return float(np.sqrt(np.mean(e**2)))

    applied = {"estimator_input": "applied"}
    def run(controller, supervisor=None):
        return run_closed_loop(load_scenario("composite"), build_controllers(controller, JOINTS, T, None, applied),
                               supervisor=supervisor)
    switched = run("mrac2", build_supervisor("rules", JOINTS, T))
    fixed = [run(c) for c in ("mrac1", "mrac2")]
    assert rms(switched) < min(rms(f) for f in fixed)
    assert rms(switched, 40) < min(rms(f, 40) for f in fixed)   # after the initial offset (0.4 s)


@pytest.mark.slow
def test_arm_experiment_with_a_supervisor_writes_variants_and_decisions(tmp_path, capsys):
    assert main(["--scenario", "composite", "--controller", "mrac2", "--supervisor", "rules", "--out", str(tmp_path),
                 "--duration", "0.6", "--drop-late-events", "--quiet"]) == 0
    folder = tmp_path / "composite" / "mrac2+rules"
    data = read_run_csv(folder / "run.csv")
    names = run_columns(JOINTS)
    assert list(data) == names + [f"variant_{j}" for j in JOINTS]   # the usual columns first, in order
    log = run_one("composite", "mrac2", duration=0.6, supervisor="rules")
    for i, j in enumerate(JOINTS):
        np.testing.assert_array_equal(data[f"variant_{j}"], log.variant[:, i])
        assert data[f"q_{j}"].tobytes() == log.position[:, i].tobytes()
    with (folder / "decisions.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["k", "joint", "variant", "source", "score", "switch"]
    assert len(rows) == len(log.decisions) == 3 * 60
    switched = [(int(r["k"]) + 1, r["joint"], int(r["variant"])) for r in rows if r["switch"] == "1"]
    assert sorted(switched) == switches(log)
    assert all(r["score"] == "" for r in rows)
    # unsupervised runs keep the old layout and write no decisions
    assert main(["--scenario", "composite", "--controller", "mrac2", "--out", str(tmp_path / "plain"),
                 "--duration", "0.1", "--drop-late-events", "--quiet"]) == 0
    assert list(read_run_csv(tmp_path / "plain" / "composite" / "mrac2" / "run.csv")) == names
    assert not (tmp_path / "plain" / "composite" / "mrac2" / "decisions.csv").exists()


@pytest.mark.parametrize("argv, needle", [
    (["--controller", "pid", "--supervisor", "rules"], "no variant parameter"),
    (["--controller", "mrac2", "--supervisor", "nope"], "unknown supervisor 'nope'"),
])
def test_arm_experiment_refuses_bad_supervision(tmp_path, capsys, argv, needle):
    assert main(["--scenario", "composite", "--out", str(tmp_path / "out"), "--duration", "0.1",
                 "--drop-late-events", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "out" / "summary.csv").exists()
