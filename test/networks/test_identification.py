"""Identification model (4.12)-(4.16) and indirect control (4.20)."""
import math

import numpy as np
import pytest

from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig
from arm_networks.identification import (DynamicalLearner, FixedLearner, IdentificationModel, Regressor,
                                                    StaticLearner, identify, parameters, table41_regressors)
from arm_networks.mlp import Mlp


class Spy:
    """A net that evaluates a given function of its input and records what it is taught."""

    def __init__(self, n_inputs, fn):
        self.n_inputs, self.fn, self.inputs, self.taught = n_inputs, fn, [], []

    def evaluate(self, z):
        self.inputs.append(list(z))
        return self.fn(z)

    def learn(self, e):
        self.taught.append(e)


def test_table41_delays_give_the_input_counts():
    phi, psi = table41_regressors(2, 2, 0, 2, 2, 1)
    assert (phi.n_inputs, psi.n_inputs) == (6, 7)
    phi, psi = table41_regressors(3, 2, 0, 3, 2, 1)
    assert (phi.n_inputs, psi.n_inputs) == (7, 8)
    assert Regressor((1,), 0).n_inputs == 2            # Example 4.1: y(k), y(k-1): B(0) = I is 2 x 2
    assert Regressor((2, -1), 1).n_inputs == 4
    with pytest.raises(ValueError):
        Regressor((-1,), 0)


def test_regressors_hold_the_delayed_samples_in_order():
    phi = Spy(6, lambda z: 0.0)
    psi = Spy(7, lambda z: 1.0)
    model = IdentificationModel(*table41_regressors(2, 2, 0, 2, 2, 1), phi, psi)
    model.reset([3.0, 30.0], y_past=[[1.0, 10.0], [2.0, 20.0]], u_past=[-1.0, -2.0])
    model.evaluate()
    assert phi.inputs[-1] == [3.0, 2.0, 1.0, 30.0, 20.0, 10.0]
    assert psi.inputs[-1] == [3.0, 2.0, 1.0, 30.0, 20.0, 10.0, -2.0]      # u(k-1)
    model.apply(5.0)
    model.observe([4.0, 40.0])
    model.evaluate()
    assert psi.inputs[-1] == [4.0, 3.0, 2.0, 40.0, 30.0, 20.0, 5.0]
    # History the caller does not give repeats the oldest sample, with zero input.
    model.reset([7.0, 70.0])
    model.evaluate()
    assert psi.inputs[-1] == [7.0, 7.0, 7.0, 70.0, 70.0, 70.0, 0.0]


def test_phi_learns_from_e_and_psi_from_u_times_e():
    phi = Spy(2, lambda z: 0.5)
    psi = Spy(2, lambda z: 2.0)
    model = IdentificationModel(Regressor((1,)), Regressor((1,)), phi, psi)
    model.reset([0.1], [[0.0]])
    model.evaluate()
    assert model.apply(3.0) == 0.5 + 2.0 * 3.0
    e = model.observe([7.0])
    assert e == pytest.approx(0.5)
    assert phi.taught == [e] and psi.taught == [3.0 * e]
    # Without learning, nothing is taught; a sample with no prediction pending returns nan.
    model.evaluate()
    model.apply(1.0)
    model.observe([0.0], learn=False)
    assert len(phi.taught) == 1
    assert math.isnan(model.observe([0.0]))


def test_control_law_and_the_psi_floor():
    phi = Spy(1, lambda z: 0.2)
    value = {"psi": 0.5}
    psi = Spy(1, lambda z: value["psi"])
    model = IdentificationModel(Regressor((0,)), Regressor((0,)), phi, psi, psi_min=0.1)
    model.evaluate()
    assert model.control(1.2) == pytest.approx((1.2 - 0.2) / 0.5) and model.floor_hits == 0
    for bad in (1e-9, -0.3, math.nan):
        value["psi"] = bad
        model.evaluate()
        assert model.control(1.2) == pytest.approx((1.2 - 0.2) / 0.1)
    assert model.floor_hits == 3
    # Known negative sign: the floor is -psi_min.
    value["psi"] = -0.01
    neg = IdentificationModel(Regressor((0,)), Regressor((0,)), phi, psi, psi_min=0.1, psi_sign=-1)
    neg.evaluate()
    assert neg.control(1.2) == pytest.approx((1.2 - 0.2) / -0.1) and neg.floor_hits == 1
    # A command limit clips and counts.
    value["psi"] = 0.5
    lim = IdentificationModel(Regressor((0,)), Regressor((0,)), phi, psi, u_limit=1.0)
    lim.evaluate()
    assert lim.control(100.0) == 1.0 and lim.u_clips == 1


def test_a_perfect_model_tracks_in_one_step():
    """Chen's plant with phi and psi known: (4.20) puts y(k+1) on y_d(k+1)."""
    model = IdentificationModel(Regressor((0,)), Regressor((0,)), Spy(1, lambda z: 0.8 * math.sin(2 * z[0])),
                                FixedLearner(1.2))
    y = 0.7
    model.reset([y])
    for k in range(20):
        y_d = 0.5 * math.sin(0.3 * (k + 1))
        model.evaluate()
        u = model.control(y_d)
        y = 0.8 * math.sin(2 * y) + 1.2 * u
        assert y == pytest.approx(y_d, abs=1e-12)
        model.observe([y])


def _chen_data(K=200):
    k = np.arange(K)
    u = 0.3 * np.sin(0.2 * k) + 0.2 * np.cos(0.7 * k)
    y = np.zeros(K)
    for i in range(K - 1):
        y[i + 1] = 0.8 * np.sin(2 * y[i]) + 1.2 * u[i]
    return y, u


def test_identification_with_dynamical_nets_reduces_the_error():
    y, u = _chen_data()
    phi = DynamicalLearner(DynamicalNetwork.identity(DynamicalConfig(3, 2), c=[0.1, 0.1]), LmsConfig(0.1, 0.1, 0.0))
    psi = DynamicalLearner(DynamicalNetwork.identity(DynamicalConfig(3, 3), c=[0.1, 0.1, 0.1]),
                           LmsConfig(0.1, 0.1, 0.0))
    model = IdentificationModel(Regressor((2,)), Regressor((2,)), phi, psi)
    before = parameters(phi).copy()
    curve = identify(model, y, u, passes=5)
    assert len(curve) == 6 and np.all(np.isfinite(curve))
    assert curve[-1] < 0.2 * curve[0]
    assert not np.array_equal(parameters(phi), before)
    assert phi.eq.failures <= 0.01 * phi.eq.solves       # counted, and rare here


def test_identification_with_the_static_mlp_reduces_the_error():
    y, u = _chen_data()
    rng = np.random.default_rng(0)
    mk = lambda n_in, n_h: Mlp((n_in, n_h, 1), [rng.uniform(0, 1, (n_h, n_in)), rng.uniform(0, 1, (1, n_h))],
                               [rng.uniform(0, 1, n_h), rng.uniform(0, 1, 1)])
    model = IdentificationModel(Regressor((2,)), Regressor((2,)), StaticLearner(mk(3, 3), 0.05),
                                StaticLearner(mk(3, 3), 0.05))
    curve = identify(model, y, u, passes=10)
    assert curve[-1] < 0.5 * curve[0]


def test_mismatched_net_sizes_are_refused():
    net = DynamicalLearner(DynamicalNetwork.identity(DynamicalConfig(2, 2)), LmsConfig())
    with pytest.raises(ValueError, match="NN_phi has 2 inputs"):
        IdentificationModel(Regressor((2,)), Regressor((1,)), net, FixedLearner(1.0))
    with pytest.raises(ValueError, match="psi_min"):
        IdentificationModel(Regressor((1,)), Regressor((1,)), net, FixedLearner(1.0), psi_min=0.0)


def test_psi_scale_multiplies_psi_and_its_learning_signal():
    """psi^ = psi_scale NN_psi (a sampled continuous plant): the prediction and NN_psi's error scale with it."""
    phi = Spy(1, lambda z: 0.5)
    psi = Spy(1, lambda z: 2.0)
    model = IdentificationModel(Regressor((0,)), Regressor((0,)), phi, psi, psi_scale=1e-4, psi_min=1e-5)
    model.evaluate()
    assert model.psi_value == pytest.approx(2e-4)
    assert model.apply(3.0) == pytest.approx(0.5 + 2e-4 * 3.0)
    e = model.observe([1.0])
    assert phi.taught == [e] and psi.taught == [pytest.approx(1e-4 * 3.0 * e)]
    model.evaluate()
    assert model.control(0.5 + 2e-4) == pytest.approx(1.0)
