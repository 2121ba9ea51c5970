"""NN_p of Chapter 5 (nn_controllers/p_network.py, arm_runtime/train_vsc.py)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from arm_runtime import train_vsc
from arm_runtime.engine import build_controllers, run_closed_loop
from arm_networks.mlp import InputScaler, Mlp
from nn_controllers.p_network import FEATURES, FastNet, fast_output, hard_limit, load_networks, nn_p_output
from stanford_arm_sim.scenario import load_scenario

JOINTS = ("joint_1", "joint_2", "joint_3")


def test_hard_limiter():
    assert hard_limit(25.0, 20.0) == 20.0 and hard_limit(-1e300, 20.0) == -20.0 and hard_limit(3.5, 20.0) == 3.5


@pytest.mark.parametrize("which", ["bundled", "random"])
def test_nn_p_output_stays_within_limits_for_any_finite_input(which):
    rng = np.random.default_rng(11)
    if which == "bundled":
        nets = list(load_networks().values())
    else:    # large weights: the limiter, not the training, must keep the output in range
        nets = [Mlp.create((4, 8, 1), seed=s, init_range=50.0, scaler=InputScaler.identity(4)) for s in range(3)]
    extremes = [0.0, -0.0, 1e-300, -1e-300, 1.0, -1.0, 1e6, -1e6, 1e300, -1e300,
                np.finfo(float).max, -np.finfo(float).max]
    inputs = [rng.normal(0, 10, 4) for _ in range(300)]
    inputs += [rng.choice(extremes, 4) for _ in range(300)]
    inputs += [10.0 ** rng.uniform(-300, 300, 4) * rng.choice([-1, 1], 4) for _ in range(300)]
    for p_max in (0.5, 20.0, 1e4):
        for net in nets:
            fast = FastNet(net)          # what the law evaluates in the loop
            for x in inputs:
                w = nn_p_output(net, x, p_max)
                assert w is not None and math.isfinite(w) and -p_max <= w <= p_max, (x, w)
                v = fast_output(fast, x, p_max)
                assert v is not None and -p_max <= v <= p_max and abs(v - w) <= 1e-9 * max(1.0, abs(w)), (x, v, w)
    assert nn_p_output(nets[0], [math.nan, 0.0, 0.0, 1.0], 20.0) is None   # not finite in: reported
    assert fast_output(FastNet(nets[0]), [math.nan, 0.0, 0.0, 1.0], 20.0) is None


def test_bundled_file_has_one_net_per_joint_and_its_learning_curves():
    nets = load_networks()
    assert sorted(nets) == list(JOINTS)
    assert all(n.sizes == train_vsc.SIZES and n.config.n_inputs == len(FEATURES) for n in nets.values())
    from nn_controllers.p_network import bundled_path
    meta = json.loads(bundled_path().read_text())["meta"]
    curves = meta["curves"]
    for key in ("general_mse", "nn_error_mse"):
        for j in JOINTS:
            assert len(curves[key][j]) == meta["general_epochs"] + 1
            assert curves[key][j][-1] < curves[key][j][0]       # general learning learnt something
    assert all(len(curves["specialized_rms_e_o"][j]) == meta["specialized_passes"] * len(meta["tasks"])
               for j in JOINTS)


def test_nn_gain_source_runs_finite_and_reports_the_switching_term():
    cs = build_controllers("vsc", JOINTS, 0.01, overrides={"gain_source": "nn", "adaptive": True, "c": 0.6})
    log = run_closed_loop(load_scenario("vsc_tracking"), cs, steps=80)
    assert np.all(np.isfinite(log.command[:80]))
    assert all(c.net is not None and abs(c.last_w) <= c.config.p_max for c in cs)


def test_specialized_learning_does_not_undo_general_learning_on_its_own_tasks():
    """Fig. 5.6's specialized learning is meant to improve NN_p: on the regulation task with the load that it
    trains on, the bundled NN_p (6 passes) keeps the tool at least as close after the grasp as NN_p after
    general learning only (with a gain on the lines that satisfies (5.10), as the Chapter 5 study runs it)."""
    from arm_runtime.train_vsc import stage_path
    from nn_controllers.p_network import bundled_path
    from stanford_arm_sim.metrics import ee_error

    def worst_after_grasp(weights):
        over = {"gain_source": "nn", "adaptive": True, "c": 0.6, "nn_weights": str(weights)}
        cs = [build_controllers("vsc", JOINTS, 0.01, overrides={**over, "p_line": p})[i]
              for i, p in enumerate((1.0, 5.8, 1.5))]
        log = run_closed_loop(load_scenario("vsc_regulation_load"), cs)
        return float(ee_error(log.position, log.ref_position)[200:].max())

    general, bundled = worst_after_grasp(stage_path(bundled_path(), 0)), worst_after_grasp(bundled_path())
    assert bundled <= general, (bundled, general)


def test_the_dynamical_nn_p_runs_in_the_law_finite_within_p_max_and_the_same_twice():
    """NN_p as Chapter 4's dynamical network (vsc_nn_p_dyn.json): its hidden state relaxes from the last
    sample's equilibrium, and a reset restarts it, so two runs of the same controllers are bit for bit equal."""
    from nn_controllers.p_network import DynamicalNnP, bundled_path

    path = bundled_path().with_name("vsc_nn_p_dyn.json")
    nets = load_networks(path)
    assert all(isinstance(n, DynamicalNnP) and n.net.config.n_inputs == len(FEATURES) + 1 for n in nets.values())
    over = {"gain_source": "nn", "adaptive": True, "c": 0.6, "nn_weights": str(path)}
    cs = build_controllers("vsc", JOINTS, 0.01, overrides=over)
    a = run_closed_loop(load_scenario("vsc_tracking"), cs, steps=120)
    b = run_closed_loop(load_scenario("vsc_tracking"), cs, steps=120)
    assert np.all(np.isfinite(a.command[:120])) and np.array_equal(a.command, b.command, equal_nan=True)
    assert all(abs(c.last_w) <= c.config.p_max for c in cs)


def test_bad_weight_file_is_refused_clearly(tmp_path):
    bad = tmp_path / "w.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="not an NN_p weight file"):
        build_controllers("vsc", JOINTS, 0.01, overrides={"gain_source": "nn", "nn_weights": str(bad)})
    with pytest.raises(ValueError, match="cannot read NN_p weights"):
        load_networks(tmp_path / "missing.json")


@pytest.mark.slow
def test_training_is_byte_for_byte_deterministic_and_check_detects_a_change(tmp_path, capsys):
    out, out_ab = tmp_path / "w.json", tmp_path / "ab.json"
    args = ["--epochs", "1", "--passes", "1", "--id-passes", "1", "--out", str(out), "--out-ab", str(out_ab)]
    assert train_vsc.main(args) == 0
    first = out.read_text()
    assert json.loads(out_ab.read_text())["meta"]["passes"] == 1
    assert train_vsc.main(args + ["--check"]) == 0
    out.write_text(first.replace('"seed": 5', '"seed": 6'))
    assert train_vsc.main(args + ["--check"]) == 1
    assert "differs" in capsys.readouterr().err
    assert train_vsc.main(["--epochs", "-1"]) == 2


# -- NN_a, NN_b (source nn) ------------------------------------------------------------------
def test_bundled_identifiers_learnt_and_are_used_by_the_law():
    from nn_controllers.vsc_identifiers import bundled_path as ab_path, load_identifiers

    ids = load_identifiers()
    assert sorted(ids) == list(JOINTS)
    meta = json.loads(ab_path().read_text())["meta"]
    for j in JOINTS:
        curve = meta["mse_per_pass"][j]
        assert len(curve) == meta["passes"] + 1 and curve[-1] < 0.5 * curve[0]
    cs = build_controllers("vsc", JOINTS, 0.01, overrides={"source": "nn"})
    model = build_controllers("vsc", JOINTS, 0.01)
    sc = load_scenario("vsc_tracking")
    log = run_closed_loop(sc, cs, steps=60)
    assert np.all(np.isfinite(log.command[:60]))
    assert all(c.identifier is not None and c.nonfinite == 0 for c in cs)
    ref = run_closed_loop(sc, model, steps=60)
    assert not np.array_equal(log.command[:60], ref.command[:60])     # the nets, not the model, are in use


def test_identifiers_see_every_joints_state_or_only_their_own():
    """(5.21), (5.28): a^p_i, b^p_i of every joint's state; the own-joint alternative ignores the others."""
    from nn_controllers.vsc_identifiers import JointIdentifier, bundled_path as ab_path, load_identifiers

    q, v = np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.1, -0.1])
    moved = q + np.array([0.0, 0.0, 0.05])         # another joint than joint 1 moves
    for inputs, differs in (("all", True), ("own", False)):
        nets = load_identifiers(None, inputs)["joint_1"]
        terms = []
        for pos in (q, moved):
            ji = JointIdentifier(*nets, 0.01, 0, inputs)
            ji.terms(pos, v)
            ji.applied(1.0)
            terms.append(ji.terms(pos, v))
        assert (terms[0] != terms[1]) == differs, (inputs, terms)
        assert json.loads(ab_path(inputs).read_text())["meta"]["inputs"] == inputs
    with pytest.raises(ValueError, match="see 'own' joint inputs, the law asks for 'all'"):
        build_controllers("vsc", JOINTS, 0.01, overrides={"source": "nn", "nn_identifiers": str(ab_path("own"))})
    own = build_controllers("vsc", JOINTS, 0.01, overrides={"source": "nn", "identifier_inputs": "own"})
    every = build_controllers("vsc", JOINTS, 0.01, overrides={"source": "nn"})
    sc = load_scenario("vsc_tracking")
    a, b = run_closed_loop(sc, own, steps=40), run_closed_loop(sc, every, steps=40)
    assert np.all(np.isfinite(a.command[:40])) and not np.array_equal(a.command[:40], b.command[:40])


@pytest.mark.parametrize("inputs", ["all", "own"])
def test_the_identifier_in_the_loop_is_the_identification_model_bit_for_bit(inputs):
    """JointIdentifier keeps its nets' inputs as shifted tuples; the definition is Chapter 4's
    IdentificationModel (history, regressors (4.21), evaluation) with learning off, as the law used
    it: the same a^p, b^p on a random walk of states and commands, with resets and non-finite
    commands and states along the way."""
    from nn_controllers.vsc_identifiers import JointIdentifier, build_model, load_identifiers, sample

    rng = np.random.default_rng(5)
    ids = load_identifiers(None, inputs)
    for joint, name in enumerate(JOINTS):
        net_a, net_b, u_scale = ids[name]
        ji = JointIdentifier(net_a, net_b, u_scale, 0.01, joint, inputs)
        model, v_last = None, None
        q, v = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        for k in range(200):
            q, v = q + 0.01 * v, v + rng.normal(0, 0.3, 3)
            if k % 70 == 0:
                model = build_model(net_a.copy(), net_b.copy(), inputs=inputs)
                model.reset(sample(0.0, q, v, joint, inputs))
                v_last = float(v[joint])
                ji.reset(q, v)
            elif k == 150:
                v[1] = math.nan             # a non-finite state: both fail the same way
            # The former JointIdentifier.terms: observe y(k) (also right after a reset), evaluate.
            model.observe(sample((float(v[joint]) - v_last) / 0.01, q, v, joint, inputs), learn=False)
            v_last = float(v[joint])
            phi, psi = model.evaluate()
            got = ji.terms(q, v)
            want = (float(phi), float(psi) / u_scale)
            assert [x.hex() for x in got] == [x.hex() for x in want], (inputs, joint, k)
            u = math.inf if k == 30 else float(rng.normal(0, 20))
            ji.applied(u)
            model.apply(u / u_scale if math.isfinite(u) else 0.0)
            if k == 150:
                v[1] = 0.0


def test_a_failing_identifier_falls_back_to_the_model_for_that_sample():
    cs = build_controllers("vsc", JOINTS, 0.01, overrides={"source": "nn"})
    for c in cs:
        c.identifier.terms = lambda q, v: (math.nan, 0.3)
    log = run_closed_loop(load_scenario("vsc_tracking"), cs, steps=10)
    ref = run_closed_loop(load_scenario("vsc_tracking"), build_controllers("vsc", JOINTS, 0.01), steps=10)
    assert np.array_equal(log.command[:10], ref.command[:10]) and all(c.nonfinite == 10 for c in cs)


def _loop_forward(fast, x):
    """NN_p's forward pass as plain loops (the definition FastNet's unrolled kernel follows)."""
    h = []
    for xi, o, sc in zip(x, fast.offset, fast.scale):
        v = (xi - o) / sc
        h.append(1e6 if v > 1e6 else (-1e6 if v < -1e6 else v))
    for layer, (w, b) in enumerate(fast.layers):
        out = []
        for row, bias in zip(w, b):
            a = bias
            for wi, hi in zip(row, h):
                a += wi * hi
            out.append(a if layer == len(fast.layers) - 1 else math.tanh(0.5 * a))
        h = out
    return h[0]


@pytest.mark.parametrize("sizes", [(4, 8, 1), (3, 5, 4, 1)])
def test_fast_net_kernel_equals_the_loop_definition_bit_for_bit(sizes):
    rng = np.random.default_rng(5)
    nets = list(load_networks().values()) if sizes == (4, 8, 1) else []
    nets.append(Mlp.create(sizes, seed=2, init_range=3.0, scaler=InputScaler(rng.normal(0, 1, sizes[0]),
                                                                             rng.uniform(0.5, 2, sizes[0]))))
    inputs = [rng.normal(0, 5, sizes[0]).tolist() for _ in range(500)]
    inputs += [[1e300, -1e300, 0.0, -0.0][:sizes[0]], [math.nan] + [0.0] * (sizes[0] - 1)]
    for net in nets:
        fast = FastNet(net)
        for x in inputs:
            want, got = _loop_forward(fast, x), fast(x)
            assert got.hex() == want.hex() or (math.isnan(got) and math.isnan(want)), (x, got, want)


def test_fast_net_survives_pickling():
    import pickle
    fast = FastNet(next(iter(load_networks().values())))
    back = pickle.loads(pickle.dumps(fast))
    assert back([0.1, -0.2, 0.3, 1.0]) == fast([0.1, -0.2, 0.3, 1.0])


def test_the_random_start_nn_p_is_trained_from_random_initial_states():
    """The text's "wide range of randomly selected initial state values": the trainer's second dynamical NN_p
    records its starts' spread, and its general learning saw other data than the reference-start one's."""
    import json

    from nn_controllers.p_network import bundled_path

    base, rnd = (json.loads(train_vsc.dyn_path(bundled_path(), flag).read_text()) for flag in (False, True))
    assert rnd["meta"]["general_starts"] == list(train_vsc.INITIAL_SPREAD)
    assert base["meta"]["general_starts"] == "the reference's"
    assert rnd["networks"] != base["networks"]
    assert rnd["meta"]["curves"]["general_mse"] != base["meta"]["curves"]["general_mse"]
