"""The dnn joint controller (nn_controllers.dnn, Sec. 4.5): weights files, the psi floor, fallbacks, training."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from arm_interfaces.signals import Observation, ReferencePoint
from arm_runtime import train_dnn
from nn_controllers.dnn import (TABLE_4_1, TABLE_4_2, Dnn, DnnConfig, WeightsError, default_weights_file,
                                read_weights)
from arm_runtime.engine import build_controllers, run_closed_loop
from stanford_arm_sim.scenario import load_scenario

T = 0.01
JOINTS = ("joint_1", "joint_2", "joint_3")
BUNDLED = json.loads(default_weights_file().read_text())


def observation(q, v, qd, vd=(0.0, 0.0, 0.0), effort=(0.0, 0.0, 0.0), k=0):
    arr = lambda x: np.array(x, dtype=float)  # noqa: E731
    ref = ReferencePoint(arr(qd), arr(vd), np.zeros(3))
    return Observation(k=k, t=k * T, position=arr(q), velocity=arr(v), effort=arr(effort),
                       reference=ref, reference_next=ref, power=True, load=False)


def write(tmp_path, doc, name="w.json"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def dnn(joint=0, path=None, **values):
    cfg = DnnConfig(weights_file=str(path) if path else "", **values)
    return Dnn(cfg, (joint,), 3, T)


# -- the bundled file --------------------------------------------------------------------------
def test_bundled_weights_have_table_4_1_delays_and_table_4_2_hidden_nodes():
    doc = read_weights(default_weights_file())
    for i, joint in enumerate(JOINTS):
        entry = doc["joints"][joint]
        assert tuple(entry["delays"]) == TABLE_4_1[i]
        assert [entry["dynamic"]["phi"]["config"]["n_hidden"], entry["dynamic"]["psi"]["config"]["n_hidden"]] \
            == list(TABLE_4_2[i])
        m1, m2, m3, m4, m5, m6 = TABLE_4_1[i]
        assert entry["dynamic"]["phi"]["config"]["n_inputs"] == 1 + (m1 + 1) + (m2 + 1) + m3
        assert entry["dynamic"]["psi"]["config"]["n_inputs"] == 1 + (m4 + 1) + (m5 + 1) + m6
        assert entry["static"]["phi"]["sizes"] == [1 + (m1 + 1) + (m2 + 1) + m3, TABLE_4_2[i][0], 1]
    assert doc["data"]["scenario"] == "dnn_training" and doc["data"]["samples"] == 240


def test_the_parameter_file_gives_every_joint_its_table_4_1_delays():
    for i, c in enumerate(build_controllers("dnn", JOINTS, T)):
        assert c.model.delays.as_tuple() == TABLE_4_1[i]


@pytest.mark.slow
def test_committed_weights_are_reproduced_byte_for_byte_by_arm_train_dnn(capsys):
    assert train_dnn.main(["--check", "--quiet"]) == 0, capsys.readouterr().err


def test_check_flags_a_file_that_differs(tmp_path, capsys):
    doc = copy.deepcopy(BUNDLED)
    doc["joints"]["joint_2"]["dynamic"]["phi"]["c"][0] += 1e-12
    path = tmp_path / "w.json"
    path.write_text(train_dnn.render(doc))
    assert train_dnn.main(["--check", "--quiet", "--out", str(path), "--passes", "0", "--static-passes", "0"]) == 1
    assert "differs" in capsys.readouterr().err


@pytest.mark.slow
def test_training_is_deterministic_and_lowers_the_prediction_error():
    data = train_dnn.collect()
    config = train_dnn.config_from(passes=2, static_passes=2)
    a = train_dnn.render(train_dnn.build_document(config, data=data))
    b = train_dnn.render(train_dnn.build_document(config, data=train_dnn.collect()))
    assert a == b
    for joint, entry in json.loads(a)["joints"].items():
        for kind in ("dynamic", "static"):
            curve = entry["training"][kind]["mse_per_pass"]
            assert len(curve) == 3 and min(curve[1:]) < curve[0], (joint, kind, curve)


# -- bad weights files: one message naming the file and the problem ------------------------------
def _mutated(fn):
    doc = copy.deepcopy(BUNDLED)
    fn(doc)
    return doc


BAD = {
    "wrong format": (lambda d: d.update(format="something else"), "not a nn_arm_control.dnn_weights"),
    "other period": (lambda d: d.update(period=0.005), "trained at T = 0.005 s, the controller runs at T = 0.01"),
    "joint missing": (lambda d: d["joints"].pop("joint_2"), "no networks for joint_2"),
    "delays differ": (lambda d: d["joints"]["joint_2"].update(delays=[3, 2, 0, 3, 2, 1]),
                      r"joint_2 was trained with delays \(m1..m6\) = \(3, 2, 0, 3, 2, 1\), the controller has "
                      r"\(2, 2, 0, 2, 2, 1\)"),
    "phi inputs do not match": (lambda d: d["joints"]["joint_2"]["dynamic"].update(
        phi=_resized(d["joints"]["joint_2"]["dynamic"]["phi"], 6)),
        r"joint_2: NN_phi has 6 inputs, the delays \(m1, m2, m3\) = \(2, 2, 0\) need 1 \+ \(2 \+ 1\) \+ \(2 \+ 1\) "
        r"\+ 0 = 7"),
    "psi inputs do not match": (lambda d: d["joints"]["joint_2"]["dynamic"].update(
        psi=_resized(d["joints"]["joint_2"]["dynamic"]["psi"], 9)), "joint_2: NN_psi has 9 inputs"),
    "weights not finite": (lambda d: d["joints"]["joint_2"]["dynamic"]["phi"].update(c=[None, 1.0]),
                           "joint_2: malformed dynamic network"),
    "scaling missing": (lambda d: d["joints"]["joint_2"].pop("scaling"), "joint_2: bad input/output scaling"),
    "scaling wrong size": (lambda d: d["joints"]["joint_2"]["scaling"]["phi_inputs"].update(offset=[0.0]),
                           "phi_inputs offset must be 6"),
}


def _resized(net: dict, n_inputs: int) -> dict:
    net = copy.deepcopy(net)
    net["config"]["n_inputs"] = n_inputs
    net["B"] = [[0.0] * n_inputs for _ in net["B"]]
    return net


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_weights_file_is_refused_naming_file_and_mismatch(tmp_path, case):
    mutate, match = BAD[case]
    path = write(tmp_path, _mutated(mutate))
    with pytest.raises(WeightsError, match=match) as info:
        dnn(1, path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_missing_and_corrupt_files_are_refused(tmp_path):
    with pytest.raises(WeightsError, match=f"weights file {tmp_path / 'absent.json'}: no such file"):
        dnn(0, tmp_path / "absent.json")
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "nn_arm_control.dnn_weights", "version": 1, "joints": {')
    with pytest.raises(WeightsError, match=f"weights file {broken}: not valid JSON"):
        dnn(0, broken)
    with pytest.raises(WeightsError, match="cannot be read"):
        dnn(0, tmp_path)                                  # a directory


def test_delays_given_as_parameters_must_match_the_file():
    with pytest.raises(WeightsError, match=r"joint_1 was trained with delays .* the controller has \(3, 2, 0"):
        dnn(0, m1=3)
    assert dnn(0, m1=2, m6=1).model.delays.as_tuple() == TABLE_4_1[0]


# -- the law ------------------------------------------------------------------------------------
def test_control_is_the_indirect_law_4_20_on_the_models_prediction():
    c = dnn(1)
    obs = observation([0.0, 0.8, 0.7], [0.0, 0.1, 0.0], [0.0, 0.81, 0.7], vd=[0.0, 0.3, 0.0])
    c.reset(obs)
    out = c.step(obs)
    d = out.diagnostics
    target = 0.3 + c.config.position_gain * (0.81 - 0.8)                       # (3.1)
    assert d["desired_velocity"] == pytest.approx(target)
    assert d["psi"] >= c.config.psi_min and not d["floored"]
    assert out.effort[0] == pytest.approx((target - d["phi"]) / d["psi"], rel=1e-12)   # (4.20)


def _low_psi_file(tmp_path):
    def shrink(doc):
        for entry in doc["joints"].values():
            entry["scaling"]["psi_scale"] = 1e-7                                 # psi^ ~ 1e-7 << psi_min
    return write(tmp_path, _mutated(shrink))


def test_a_psi_near_zero_is_held_at_the_floor_and_counted(tmp_path):
    c = dnn(0, _low_psi_file(tmp_path), psi_min=1e-3)
    obs = observation([0.0, 0.8, 0.7], [0.0, 0.0, 0.0], [0.01, 0.8, 0.7])
    c.reset(obs)
    for k in range(5):
        out = c.step(observation([0.0, 0.8, 0.7], [0.0, 0.0, 0.0], [0.01, 0.8, 0.7], k=k))
        d = out.diagnostics
        assert d["floored"] and d["floor_hits"] == k + 1
        assert d["psi"] < 1e-3
        assert out.effort[0] == pytest.approx((d["desired_velocity"] - d["phi"]) / 1e-3, rel=1e-12)


def test_a_non_finite_observation_never_gives_a_non_finite_command():
    c = dnn(2)
    good = observation([0.0, 0.8, 0.7], [0.0, 0.0, 0.0], [0.0, 0.8, 0.72])
    c.reset(good)
    u0 = c.step(good).effort[0]
    for bad in (observation([0.0, 0.8, np.nan], [0.0, 0.0, 0.0], [0.0, 0.8, 0.72], k=1),
                observation([0.0, 0.8, 0.7], [0.0, 0.0, np.inf], [0.0, 0.8, 0.72], k=2)):
        out = c.step(bad)
        assert np.all(np.isfinite(out.effort))
    assert out.diagnostics["held"] and out.diagnostics["held_commands"] >= 1
    assert np.isfinite(u0)


def test_a_non_converging_equilibrium_is_counted_and_the_last_good_one_used(tmp_path):
    def oscillate(doc):
        # NN_phi of joint 1 with no stable equilibrium: B = 0 and W = [[1, -1], [1, 1]], so u = 0 is the
        # only equilibrium, unstable, and (4.2) goes round a limit cycle (neither stage of the solver settles).
        net = doc["joints"]["joint_1"]["dynamic"]["phi"]
        assert net["config"]["n_hidden"] == 2
        net["W"] = [[1.0, -1.0], [1.0, 1.0]]
        net["B"] = [[0.0] * len(row) for row in net["B"]]
    c = dnn(0, write(tmp_path, _mutated(oscillate)))
    obs = observation([0.0, 0.8, 0.7], [0.0, 0.0, 0.0], [0.01, 0.8, 0.7])
    c.reset(obs)
    for k in range(3):
        out = c.step(observation([0.001 * k, 0.8, 0.7], [0.0, 0.0, 0.0], [0.01, 0.8, 0.7], k=k))
        assert np.all(np.isfinite(out.effort))
    assert out.diagnostics["equilibrium_failures"] == 3
    assert c.model.phi_net.eq.converged is False


def test_online_learning_changes_the_nets_and_off_leaves_them(tmp_path):
    runs = {}
    for on in (False, True):
        cs = build_controllers("dnn", JOINTS, T, overrides={"online_learning": on, "network": "static"})
        log = run_closed_loop(load_scenario("dnn_mismatch"), cs, steps=30)
        assert np.all(np.isfinite(log.command[:30]))
        runs[on] = (cs, log)
    off, on = runs[False][0][0], runs[True][0][0]
    assert off.model.phi_net.net == Dnn(off.config, (0,), 3, T).model.phi_net.net
    assert on.model.phi_net.net != off.model.phi_net.net
    assert not np.array_equal(runs[True][1].command[:30], runs[False][1].command[:30])


@pytest.mark.parametrize("online", [False, True])
def test_the_compiled_frozen_solve_gives_the_python_kernels_run_bit_for_bit(online, monkeypatch):
    """The controller's dynamical nets solve with the compiled frozen solve until they first learn, then
    with the Python kernel: a run logs what the Python kernel alone logs, learning or not."""
    from arm_networks.dynamical import DynamicalNetwork

    def nets_of(cs):
        return [n for c in cs for n in (c.model.phi_net, c.model.psi_net)]
    cs = build_controllers("dnn", JOINTS, T, overrides={"online_learning": online})
    compiled = run_closed_loop(load_scenario("dnn_mismatch"), cs, steps=60)
    # Learning leaves the frozen solve behind (the weights it was built with are gone); without, it stays.
    assert all((n._solve == n.net.output_floats) == online for n in nets_of(cs))
    monkeypatch.setattr(DynamicalNetwork, "frozen_solver", lambda net: net.output_floats)
    cs = build_controllers("dnn", JOINTS, T, overrides={"online_learning": online})
    python = run_closed_loop(load_scenario("dnn_mismatch"), cs, steps=60)
    assert all(n._solve == n.net.output_floats for n in nets_of(cs))
    for f in ("position", "velocity", "effort", "command"):
        assert np.asarray(getattr(compiled, f)).tobytes() == np.asarray(getattr(python, f)).tobytes(), f


def test_reset_restores_the_trained_networks():
    c = build_controllers("dnn", JOINTS, T, overrides={"online_learning": True, "network": "static"})
    first = run_closed_loop(load_scenario("dnn_mismatch"), c, steps=20)
    second = run_closed_loop(load_scenario("dnn_mismatch"), c, steps=20)
    np.testing.assert_array_equal(first.command, second.command)


def test_dnn_tracks_its_training_reference_from_a_mismatched_start():
    log = run_closed_loop(load_scenario("dnn_mismatch"), build_controllers("dnn", JOINTS, T))
    assert log.status == "finished"
    err = np.abs(log.position - log.ref_position)
    assert np.all(err[0] > 0.019)                                          # it starts away ...
    assert np.all(err[20:].max(axis=0) < 0.01)                             # ... and follows after 0.2 s


def test_the_static_nets_are_the_chapter_3_mlp_and_its_backprop_step():
    from nn_controllers.dnn import _StaticNet
    from arm_networks.mlp import Mlp

    rng = np.random.default_rng(4)
    mlp = Mlp.create((7, 3, 1), seed=2)
    net = _StaticNet(mlp, lr=0.1)
    for _ in range(5):
        z = rng.uniform(-1, 1, 7)
        y = net.value(z)
        assert y == pytest.approx(float(mlp.forward(z)[0]), rel=1e-13)
        err = float(rng.normal())
        net.learn(z, y, err, 0.5)
        gw, gb = mlp.gradient(z, [y + 0.5 * err])                   # E = 1/2 (y_d - y)^2, y_d - y = 0.5 err
        mlp = mlp.with_params([w - 0.1 * g for w, g in zip(mlp.weights, gw)],
                              [b - 0.1 * g for b, g in zip(mlp.biases, gb)])
        for a, b in zip(net.net.weights + net.net.biases, mlp.weights + mlp.biases):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def test_normalized_online_lms_keeps_the_loop_stable_where_plain_lms_does_not():
    """The whitened inputs leave the training range during control (|z| ~ 100); normalized LMS divides
    the step by 1 + |z|^2 (the documented probe of docs/chapter4_arm_report.md)."""
    sc = load_scenario("dnn_mismatch")
    errors = {}
    for normalized in (True, False):
        log = run_closed_loop(sc, build_controllers("dnn", JOINTS, T, overrides={
            "online_learning": True, "normalized_lms": normalized}))
        errors[normalized] = np.abs(log.position - log.ref_position)[20:].max(axis=0)
    assert np.all(errors[True] < 0.02), errors[True]
    assert errors[False].max() > 0.1, errors[False]


def test_the_net_inputs_are_the_whitened_regressors_of_4_21():
    from nn_controllers.dnn import Delays, Regressors

    d = Delays(3, 2, 0, 3, 2, 1)
    rng = np.random.default_rng(0)
    (o1, T1), (o2, T2) = (rng.normal(size=7), rng.normal(size=(7, 7))), (rng.normal(size=8), rng.normal(size=(8, 8)))
    r = Regressors(d, (o1, T1), (o2, T2))
    samples = rng.normal(size=(6, 3))
    for q, v, u in samples:
        r.push(q, v, u)
    q, v, u = samples[::-1, 0], samples[::-1, 1], samples[::-1, 2]       # newest first
    assert r.raw_phi() == [*q[:4], *v[:3]]                                 # q(k)..q(k-3), q'(k)..q'(k-2), no u
    assert r.raw_psi() == [*q[:4], *v[:3], u[0]]                           # ... and u(k-1)
    z_phi, z_psi = r.inputs()
    assert z_phi[0] == z_psi[0] == 1.0
    np.testing.assert_allclose(z_phi[1:], T1 @ (np.array(r.raw_phi()) - o1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(z_psi[1:], T2 @ (np.array(r.raw_psi()) - o2), rtol=1e-12, atol=1e-12)
