"""Scenarios as data (stanford_arm_sim.scenario): bundled files, sampled references, events, errors."""
import copy
import re
from pathlib import Path

import numpy as np
import pytest

from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.kinematics import forward_position
from stanford_arm_sim.plant import ArmSimulation
from stanford_arm_sim.scenario import ScenarioError, _scenario_files, list_scenarios, load_scenario, parse_scenario

T = 0.01
NAMES = sorted(_scenario_files())


def test_most_scenarios_start_with_the_learning_signal():
    with_preamble = [n for n in NAMES if load_scenario(n).preamble > 0]
    assert len(with_preamble) >= 7 and "composite" in with_preamble
    assert all(load_scenario(n).preamble == pytest.approx(0.2) for n in with_preamble)


def test_list_scenarios_names_every_bundled_file():
    listed = list_scenarios()
    assert [name for name, _ in listed] == NAMES
    assert len(NAMES) >= 10
    for name, description in listed:
        assert description and "\n" not in description, name
    expected = {"composite", "coupling_inertia", "effective_inertia", "parabolic", "power_failure", "step",
                "unknown_load", "mismatched_start", "cartesian_goal", "learning_preamble"}
    assert expected <= set(NAMES)


@pytest.fixture(params=NAMES)
def bundled(request):
    return load_scenario(request.param)


def test_reference_shape_and_start(bundled):
    ref = bundled.reference(T)
    n = bundled.steps(T)
    assert n == round(bundled.duration / T)
    for arr in (ref.position, ref.velocity, ref.acceleration):
        assert arr.shape == (n + 2, 3)
        assert np.all(np.isfinite(arr))
    np.testing.assert_allclose(ref.position[0], bundled.start, atol=1e-12)
    np.testing.assert_allclose(ref.velocity[0], 0.0, atol=1e-12)
    # The reference stays inside the joint limits (with the stroke of joint 3 most at risk).
    assert np.all(ref.position[:, 2] >= 0.3048) and np.all(ref.position[:, 2] <= 1.27)
    # point(k) clamps past the end.
    np.testing.assert_array_equal(ref.point(n + 50).position, ref.position[-1])


def test_reference_derivatives_are_consistent(bundled):
    """Trapezoidal integration of velocity gives position, and of acceleration gives velocity.

    Checked on a fine resampling of the same scenario (the reference is defined for any period),
    where the smooth-part error is negligible. The velocity tolerance allows for the acceleration
    jumps (parabolic and step profiles, the ends of the learning signal): the trapezoid is then
    off by at most h |jump| / 2 over the one interval that holds the jump.
    """
    h = 0.0005
    ref = bundled.reference(h)
    p, v, a = ref.position, ref.velocity, ref.acceleration
    if bundled.preamble == 0 and all(seg["type"] == "hold" for seg in bundled.segments):
        # A regulation task (Ch. 5: the reference stands at the goal): it must stand exactly still.
        assert np.all(p == p[0]) and not np.any(v) and not np.any(a)
        return
    dp = np.diff(p, axis=0)
    dv = np.diff(v, axis=0)
    trap_p = 0.5 * h * (v[1:] + v[:-1])
    trap_v = 0.5 * h * (a[1:] + a[:-1])
    vmax, amax = np.abs(v).max(), np.abs(a).max()
    assert vmax > 0.1 and amax > 0.1                          # something moves in every scenario
    tol_p = 1e-3 * h * vmax
    tol_v = 0.5 * h * np.abs(np.diff(a, axis=0)) + 1e-2 * h * amax
    assert np.all(np.abs(dp - trap_p) <= tol_p), np.max(np.abs(dp - trap_p) / tol_p)
    assert np.all(np.abs(dv - trap_v) <= tol_v), np.max(np.abs(dv - trap_v) / tol_v)
    # Jumps are rare events, not the rule: the velocity is integrable from acceleration almost everywhere.
    assert np.mean(np.abs(dv - trap_v) <= 1e-2 * h * amax) > 0.99
    # The sampling at T is the same function.
    coarse = bundled.reference(T)
    rows = len(coarse.position) - 1                           # the fine run ends before coarse row N+1
    np.testing.assert_allclose(coarse.position[:rows], p[::20][:rows], atol=1e-9)
    np.testing.assert_allclose(coarse.velocity[:rows], v[::20][:rows], atol=1e-9)


@pytest.mark.parametrize("name", [n for n in NAMES if load_scenario(n).preamble > 0])
def test_preamble_returns_to_the_start_at_rest(name):
    bundled = load_scenario(name)
    ref = bundled.reference(T)
    k = int(round(bundled.preamble / T))
    assert np.ptp(ref.position[:k], axis=0).min() > 0            # every joint moves during the preamble
    np.testing.assert_allclose(ref.position[k], bundled.start, atol=1e-12)
    np.testing.assert_allclose(ref.velocity[k], 0.0, atol=1e-12)


def test_events_land_on_their_samples(bundled):
    events = bundled.events(T)
    assert [e.k for e in events] == sorted(e.k for e in events)
    for e, spec in zip(events, sorted(bundled.events_spec, key=lambda s: s["time"])):
        assert e.k == round(spec["time"] / T) and e.kind == spec["type"]
    sim = ArmSimulation(bundled)
    grasps = {e.k for e in events if e.kind == "grasp"}
    failures = {k for e in events if e.kind == "power_failure" for k in range(e.k, e.k + e.samples)}
    load = False
    for k in range(sim.steps + 1):
        load = load or k in grasps
        assert sim.state.k == k
        assert sim.state.load == load, k
        assert sim.state.power == (k not in failures), k
        if sim.done:
            break
        sim.state.velocity[:] = 0.0                              # no control: freeze the arm, only events matter
        sim.advance(sim.arm.gravity(sim.state.position))


def test_composite_task_timeline():
    sc = load_scenario("composite")
    assert [(e.kind, e.k) for e in sc.events(T)] == [("grasp", 240), ("power_failure", 300)]
    assert sc.events(T)[1].samples == 4 and sc.events(T)[0].mass == 5.4
    assert not np.allclose(sc.initial_position, sc.start)        # mismatched start
    assert sc.duration == pytest.approx(3.6)


def test_cartesian_goal_ends_on_the_goal():
    sc = load_scenario("cartesian_goal")
    ref = sc.reference(T)
    np.testing.assert_allclose(forward_position(ref.position[-1]), [0.3, 0.5, 0.5], atol=1e-9)
    np.testing.assert_allclose(forward_position(sc.start), [0.5, 0.2, 0.9], atol=1e-9)


def test_load_by_path_equals_load_by_name():
    path = _scenario_files()["step"]
    a, b = load_scenario("step"), load_scenario(str(path))
    for x, y in zip((a.reference(T).position, a.start), (b.reference(T).position, b.start)):
        np.testing.assert_array_equal(x, y)


def test_segments_follow_one_another_without_gaps():
    sc = parse_scenario(dict(name="x", duration=1.0, start=[0.0, 0.8, 0.6], segments=[
        {"type": "quintic", "duration": 0.3, "to": [0.2, 1.0, 0.7]},
        {"type": "hold", "duration": 0.2},
        {"type": "parabolic", "duration": 0.4, "to": [0.0, 0.8, 0.6]}]))
    ref = sc.reference(T)
    np.testing.assert_allclose(ref.position[30:50], np.tile([0.2, 1.0, 0.7], (20, 1)), atol=1e-12)
    np.testing.assert_allclose(ref.position[90:], np.tile([0.0, 0.8, 0.6], (len(ref.position) - 90, 1)), atol=1e-12)
    np.testing.assert_array_equal(ref.velocity[90:], 0.0)


# -- malformed scenarios -----------------------------------------------------------------
BASE = dict(name="bad", duration=1.0, start=[0.0, 0.8, 0.6],
            segments=[{"type": "quintic", "duration": 1.0, "to": [0.2, 1.0, 0.7]}])


def without(key):
    d = copy.deepcopy(BASE)
    del d[key]
    return d


def with_(**changes):
    d = copy.deepcopy(BASE)
    d.update(changes)
    return d


MALFORMED = {
    "not a mapping": ([1, 2, 3], "mapping"),
    "missing name": (without("name"), "missing key 'name'"),
    "missing duration": (without("duration"), "missing key 'duration'"),
    "missing segments": (without("segments"), "missing key 'segments'"),
    "missing start": (without("start"), "missing key 'start'"),
    "zero duration": (with_(duration=0), "duration must be positive"),
    "text duration": (with_(duration="long"), "duration"),
    "unknown segment": (with_(segments=[{"type": "spline", "duration": 1.0}]), "segment 0: type must be one of"),
    "segment without duration": (with_(segments=[{"type": "hold"}]), re.escape("segment 0 (hold): duration")),
    "segments not a list": (with_(segments=5), "segments must be a list"),
    "segment not a mapping": (with_(segments=["hold"]), "segment 0"),
    "segment missing argument": (with_(segments=[{"type": "quintic", "duration": 1.0}]), "'to'"),
    "segment unknown argument": (with_(segments=[{"type": "hold", "duration": 1.0, "speed": 2}]), "speed"),
    "segment target wrong joint count": (with_(segments=[{"type": "quintic", "duration": 1.0, "to": [0.2, 1.0]}]),
                                         "quintic 'to' must be one number or 3"),
    "segment non-finite target": (with_(segments=[{"type": "quintic", "duration": 1.0, "to": [0.2, np.nan, 1]}]),
                                  "finite"),
    "start wrong joint count": (with_(start=[0.0, 0.8]), "start must be 3"),
    "start six joints": (with_(start=[0.0] * 6), "start must be 3"),
    "start not numbers": (with_(start="up"), "start must be 3"),
    "initial wrong joint count": (with_(initial_position=[0.0, 0.8, 0.6, 0.0]), "initial_position must be 3"),
    "preamble amplitude wrong count": (with_(preamble={"duration": 0.2, "amplitude": [0.01, 0.01]}),
                                       "preamble amplitude"),
    "negative preamble": (with_(preamble={"duration": -0.2}), "preamble duration"),
    "unknown event": (with_(events=[{"type": "earthquake", "time": 0.5}]), "event 0: type must be one of"),
    "event not a mapping": (with_(events=["grasp"]), "event 0"),
    "event after the run": (with_(events=[{"type": "release", "time": 1.5}]), "outside the run"),
    "event before the run": (with_(events=[{"type": "release", "time": -0.01}]), "outside the run"),
    "event without time": (with_(events=[{"type": "release"}]), re.escape("missing ['time']")),
    "grasp without side": (with_(events=[{"type": "grasp", "time": 0.5, "mass": 5.4}]), re.escape("missing ['side']")),
    "grasp of nothing": (with_(events=[{"type": "grasp", "time": 0.5, "mass": 0.0, "side": 0.1}]), "positive"),
    "power failure of no samples": (with_(events=[{"type": "power_failure", "time": 0.5, "samples": 0}]),
                                    "samples"),
    "power failure of fractional samples": (with_(events=[{"type": "power_failure", "time": 0.5, "samples": 2.5}]),
                                            "samples"),
    "unreachable start": (dict(without("start"), start_cartesian=[0.1, 0.1, 0.1]), "start_cartesian.*shoulder offset"),
    "unreachable initial": (with_(initial_cartesian=[0.1, 0.1, 0.1]), "initial_cartesian"),
    "unreachable goal": (with_(segments=[{"type": "quintic", "duration": 1.0, "to_cartesian": [3.0, 0.0, 0.0]}]),
                         r"segment 0 \(quintic\).*joint_3"),
    "bad step frequency": (with_(segments=[{"type": "step", "duration": 1.0, "to": 0.5, "at": 0.1,
                                            "natural_frequency": 0.0}]), "natural_frequency"),
    # Issue 8: each of these gave a traceback (ValueError, IndexError, MemoryError) or was accepted.
    "text amplitude": (with_(preamble={"duration": 0.2, "amplitude": "big"}),
                       re.escape("preamble amplitude must be one number or 3 finite numbers (one per joint), got 'big'")),
    "text cycles": (with_(segments=[{"type": "cosine", "duration": 1.0, "amplitude": 0.1, "cycles": "abc"}]),
                    re.escape("segment 0 (cosine): cycles must be one number or 3 finite numbers")),
    "blank description": (with_(description="  "), "description must be a non-blank line of text"),
    "boolean duration": (with_(duration=True), "duration must be a finite number, got True"),
    "huge duration": (with_(duration=1e9, segments=[{"type": "hold", "duration": 1e9}]),
                      "duration must be at most 3600 s, got 1000000000.0"),
    "start above a limit": (with_(start=[0.0, 0.8, 2.0]), "start: joint_3 = 2 m is above its upper limit 1.27 m"),
    "start below a limit": (with_(start=[-4.0, 0.8, 0.6]),
                            "start: joint_1 = -4 rad is below its lower limit -2.96706 rad"),
    "initial outside a limit": (with_(initial_position=[0.0, 0.8, 2.0]),
                                "initial_position: joint_3 = 2 m is above its upper limit 1.27 m"),
    "target outside a limit": (with_(segments=[{"type": "quintic", "duration": 1.0, "to": [0.0, 0.8, 0.1]}]),
                               re.escape("segment 0 (quintic): to: joint_3 = 0.1 m is below its lower limit 0.3048 m")),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_scenario_raises_scenario_error_naming_the_problem(case):
    data, match = MALFORMED[case]
    with pytest.raises(ScenarioError, match=match):
        parse_scenario(data, source="case.yaml")
    with pytest.raises(ScenarioError, match="case.yaml"):     # and says which file
        parse_scenario(data, source="case.yaml")


def test_the_base_of_the_malformed_cases_is_valid():
    parse_scenario(copy.deepcopy(BASE))


def test_unknown_name_lists_the_known_ones():
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'.*composite"):
        load_scenario("nope")


def test_non_yaml_path_is_refused(tmp_path):
    path = tmp_path / "scenario.txt"
    path.write_text("name: x\n")
    with pytest.raises(ScenarioError, match="yaml"):
        load_scenario(str(path))


def test_missing_yaml_file_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="unknown scenario"):
        load_scenario(str(tmp_path / "absent.yaml"))


def test_invalid_yaml_is_refused(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(str(path))


def test_a_file_that_is_not_utf8_is_refused_naming_it(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes(b"name: caf\xe9\nduration: 1.0\n")
    with pytest.raises(ScenarioError, match=re.escape(f"{path}: not UTF-8 text (byte 9")):
        load_scenario(str(path))


def test_valid_file_by_path(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nduration: 0.5\nstart: [0.0, 0.8, 0.6]\n"
                    "segments:\n  - {type: hold, duration: 0.5}\n")
    sc = load_scenario(str(path))
    assert sc.name == "mine" and sc.steps(T) == 50 and sc.source == str(path)
    assert Path(sc.source).is_file()


# -- the sum-of-sines segment (Sec. 4.5) -------------------------------------------------
def test_sines_segment_is_the_sum_of_its_sinusoids():
    w = [10 / 3, 20 / 3, 10.0]
    amp = [[0.15, 0.15, -0.15], [0.1, -0.2, 0.1], [0.09, 0.0, -0.03]]
    sc = parse_scenario(dict(name="s", duration=2.4, start=[0.0, 0.8, 0.7],
                             segments=[{"type": "sines", "duration": 2.4, "angular_frequency": w,
                                        "amplitude": amp}]))
    ref = sc.reference(T)
    t = np.arange(240) * T
    for i in range(3):
        q = sc.start[i] + sum(a * np.sin(wj * t) for a, wj in zip(amp[i], w))
        np.testing.assert_allclose(ref.position[:240, i], q, atol=1e-12)
        np.testing.assert_allclose(ref.velocity[:240, i], sum(a * wj * np.cos(wj * t) for a, wj in zip(amp[i], w)),
                                   atol=1e-12)
        np.testing.assert_allclose(ref.acceleration[:240, i],
                                   -sum(a * wj**2 * np.sin(wj * t) for a, wj in zip(amp[i], w)), atol=1e-12)


def test_sines_amplitudes_of_one_row_apply_to_every_joint():
    sc = parse_scenario(dict(name="s", duration=1.0, start=[0.0, 0.8, 0.7],
                             segments=[{"type": "sines", "duration": 1.0, "angular_frequency": [2.0, 4.0],
                                        "amplitude": [0.02, -0.01]}]))
    ref = sc.reference(T)
    np.testing.assert_allclose(ref.position[:100] - sc.start, np.tile((ref.position[:100] - sc.start)[:, :1], 3),
                               atol=1e-15)
    np.testing.assert_allclose(ref.velocity[0], 0.0, atol=1e-15)      # 0.02 * 2 - 0.01 * 4


@pytest.mark.parametrize("segment, match", [
    ({"angular_frequency": [1.0, 2.0], "amplitude": [[0.1, 0.1], [0.1, 0.1]]}, "sines 'amplitude'"),
    ({"angular_frequency": [1.0, 2.0], "amplitude": [0.1, 0.1, 0.1]}, "sines 'amplitude'"),
    ({"angular_frequency": [1.0, -2.0], "amplitude": [0.1, 0.1]}, "angular_frequency"),
    ({"angular_frequency": [], "amplitude": []}, "angular_frequency"),
    ({"angular_frequency": [1.0, float("nan")], "amplitude": [0.1, 0.1]}, "angular_frequency"),
    ({"angular_frequency": [1.0], "amplitude": [float("inf")]}, "sines 'amplitude'"),
    ({"amplitude": [0.1]}, "angular_frequency"),
])
def test_malformed_sines_segment_is_refused(segment, match):
    data = with_(segments=[dict(type="sines", duration=1.0, **segment)])
    with pytest.raises(ScenarioError, match=match):
        parse_scenario(data, source="case.yaml")


def test_the_dnn_training_reference_is_the_dissertations():
    """240 samples at T of sin(10t/3), sin(20t/3), sin(10t) per joint, starting at rest; the
    mismatched run has the same reference and starts elsewhere."""
    train, run = load_scenario("dnn_training"), load_scenario("dnn_mismatch")
    assert train.steps(T) == 240 and run.steps(T) == 240
    seg = train.segments[0]
    assert seg["type"] == "sines"
    np.testing.assert_array_equal(seg["args"]["angular_frequency"], [10 / 3, 20 / 3, 10.0])
    np.testing.assert_array_equal(train.reference(T).position, run.reference(T).position)
    np.testing.assert_array_equal(train.initial_position, train.start)
    assert np.all(np.abs(run.initial_position - run.start) > 0.01)
    np.testing.assert_allclose(train.reference(T).velocity[0], 0.0, atol=1e-15)


@pytest.mark.parametrize("name", ["effective_inertia", "unknown_load"])
def test_the_effective_inertia_motion_is_the_texts(name):
    """Sec. 3.3.3 (OCR lines 3141-3161): "this 1.2 second motion", a learning signal "during the first
    0.2 sec.", and "the marked deviation at t = 0.85 sec. which is caused by a discontinuity in
    acceleration at that instant": one jump of the desired acceleration, at 0.85 s, smooth elsewhere.
    The unknown-load task follows the same trajectories (line 3246)."""
    sc = load_scenario(name)
    assert sc.duration == pytest.approx(1.2) and sc.preamble == pytest.approx(0.2)
    h = 0.0005
    ref = sc.reference(h)
    n = sc.steps(h) + 1                                     # rows 0 .. N: the run's samples
    jumps = np.abs(np.diff(ref.acceleration[:n], axis=0)) > 2.0   # smooth changes are < 0.2 per h
    rows = np.nonzero(jumps.any(axis=1))[0]
    assert len(rows) == 1 and (rows[0] + 1) * h == pytest.approx(0.85), rows * h
    assert jumps[rows[0]].all()                             # every joint's acceleration jumps there
    # and the effective inertia H11 changes significantly (the scenario's purpose)
    arm = StanfordArm(joints=sc.joints)
    h11 = [arm.mass_matrix(q)[0, 0] for q in ref.position[:n:20]]
    assert max(h11) > 2 * min(h11)


def test_the_reference_checked_at_load_is_handed_on_once_and_equals_a_fresh_one():
    """parse_scenario checks the reference at T = 0.01 and hands that computation to the first caller at
    that period: bit for bit what the scenario computes anew, never shared by two callers, not pickled."""
    import pickle

    import numpy as np

    from stanford_arm_sim.scenario import load_scenario

    sc = load_scenario("composite")
    first, again = sc.reference(0.01), sc.reference(0.01)
    assert first is not again and not np.shares_memory(first.position, again.position)
    for name in ("position", "velocity", "acceleration"):
        assert getattr(first, name).tobytes() == getattr(again, name).tobytes()
    other = load_scenario("composite")
    assert other.reference(0.02).position.shape != first.position.shape       # another period: computed
    assert "_checked_reference" not in pickle.loads(pickle.dumps(load_scenario("composite"))).__dict__
