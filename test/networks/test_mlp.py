"""The multilayer perceptron (arm_networks.mlp): (3.22), (3.33), back-propagated gradient, serialization, init."""
import json

import numpy as np
import pytest

from arm_networks.mlp import InputScaler, Mlp, MlpConfig, bipolar_sigmoid, bipolar_sigmoid_derivative_from_output


def test_bipolar_sigmoid_is_3_22_with_range_minus_one_to_one():
    a = np.linspace(-30, 30, 601)
    np.testing.assert_allclose(bipolar_sigmoid(a), 2.0 / (1.0 + np.exp(-a)) - 1.0, atol=1e-15)
    assert bipolar_sigmoid(0.0) == 0.0
    x = bipolar_sigmoid(np.array([-1e308, -800.0, -5.0, 5.0, 800.0, 1e308]))
    assert np.all(np.isfinite(x)) and np.all(np.abs(x) <= 1.0)
    inner = bipolar_sigmoid(np.linspace(-20, 20, 101))
    assert np.all(np.abs(inner) < 1.0) and np.all(np.diff(inner) > 0)   # strictly increasing inside


def test_sigmoid_derivative_3_33_matches_finite_differences():
    a = np.linspace(-6, 6, 49)
    h = 1e-6
    fd = (bipolar_sigmoid(a + h) - bipolar_sigmoid(a - h)) / (2 * h)
    np.testing.assert_allclose(bipolar_sigmoid_derivative_from_output(bipolar_sigmoid(a)), fd, atol=1e-9)
    assert bipolar_sigmoid_derivative_from_output(0.0) == 0.5


@pytest.mark.parametrize("sizes", [(2, 6, 1), (2, 3, 3, 1), (11, 11, 20, 1), (3, 4, 2), (5, 1)])
def test_forward_shapes_single_and_batch(sizes, rng):
    net = Mlp.create(sizes, seed=1)
    x = rng.normal(size=sizes[0])
    X = rng.normal(size=(7, sizes[0]))
    assert net.forward(x).shape == (sizes[-1],)
    assert net.forward(X).shape == (7, sizes[-1])
    assert net.predict(X).shape == (7, sizes[-1])
    np.testing.assert_allclose(net.forward(X)[3], net.forward(X[3]), rtol=1e-13, atol=1e-15)
    with pytest.raises(ValueError):
        net.forward(rng.normal(size=sizes[0] + 1))


def test_forward_is_the_layered_3_22_by_hand(rng):
    net = Mlp.create((2, 3, 3, 1), seed=4)
    x = rng.normal(size=2)
    (W1, W2, W3), (t1, t2, t3) = net.weights, net.biases
    x1 = 2 / (1 + np.exp(-(W1 @ x + t1))) - 1
    x2 = 2 / (1 + np.exp(-(W2 @ x1 + t2))) - 1
    np.testing.assert_allclose(net.forward(x), W3 @ x2 + t3, rtol=1e-13)


def test_equal_weight_counts_of_the_mapping_nets():
    assert MlpConfig((2, 6, 1)).n_params == 2 * 6 + 6 + 6 * 1 + 1 == 25
    assert MlpConfig((2, 3, 3, 1)).n_params == 2 * 3 + 3 + 3 * 3 + 3 + 3 * 1 + 1 == 25
    assert MlpConfig((11, 11, 20, 1)).n_params == 12 * 11 + 12 * 20 + 21
    assert MlpConfig((2, 3, 3, 1)).n_layers == 4
    with pytest.raises(ValueError):
        MlpConfig((3,))
    with pytest.raises(ValueError):
        MlpConfig((3, 0, 1))


@pytest.mark.parametrize("sizes", [(2, 6, 1), (2, 3, 3, 2), (11, 11, 20, 1)])
def test_backprop_gradient_matches_finite_differences_of_the_squared_error(sizes, rng):
    scaler = InputScaler(rng.normal(size=sizes[0]), rng.uniform(0.5, 2.0, size=sizes[0]))
    net = Mlp.create(sizes, seed=2, init_range=0.8, scaler=scaler)
    X, Yd = rng.normal(size=(3, sizes[0])), rng.normal(size=(3, sizes[-1]))
    gw, gb = net.gradient(X, Yd)
    g = np.concatenate([np.concatenate([w.ravel(), b]) for w, b in zip(gw, gb)])
    theta = net.flat_params()

    def E(t):
        return 0.5 * np.sum((Yd - net.with_flat_params(t).forward(X)) ** 2)

    h = 1e-6
    fd = np.array([(E(theta + h * e) - E(theta - h * e)) / (2 * h) for e in np.eye(theta.size)])
    np.testing.assert_allclose(g, fd, atol=1e-8 * max(1.0, np.abs(fd).max()))


def test_serialization_round_trip_is_exact(tmp_path, rng):
    X = rng.normal(3.0, 5.0, size=(50, 11))
    net = Mlp.create((11, 11, 20, 1), seed=9, scaler=InputScaler.fit(X))
    # make the weights awkward floats (full mantissas, tiny and huge exponents)
    weights = [w * np.pi * 1e-7 + 1e-300 for w in net.weights]
    net = net.with_params(weights, [b / 3.0 for b in net.biases])
    back = Mlp.from_dict(json.loads(json.dumps(net.to_dict())))
    assert back == net
    for a, b in zip(net.weights + net.biases, back.weights + back.biases):
        assert a.tobytes() == b.tobytes()
    assert back.scaler.offset.tobytes() == net.scaler.offset.tobytes()
    assert back.forward(X).tobytes() == net.forward(X).tobytes()
    path = tmp_path / "net.json"
    net.save(path)
    assert Mlp.load(path) == net
    with pytest.raises(ValueError):
        Mlp.from_dict({**net.to_dict(), "format": "other"})


def test_initialisation_is_deterministic_from_the_seed():
    np.random.seed(0)
    a = Mlp.create((11, 11, 20, 1), seed=123)
    np.random.seed(1)                                  # the global generator plays no part
    b = Mlp.create((11, 11, 20, 1), seed=123)
    c = Mlp.create((11, 11, 20, 1), seed=124)
    assert a == b and a != c
    lim = 2 / np.sqrt(11)
    assert all(np.all(np.abs(w) <= lim) for w in a.weights[:2])
    assert all(np.all(np.abs(w) <= 0.5) for w in Mlp.create((2, 6, 1), seed=1, init_range=0.5).weights)


def test_input_scaler_maps_the_data_onto_minus_one_one_and_is_applied_first(rng):
    X = np.column_stack([rng.uniform(-5, 15, 40), np.full(40, 1.0), rng.normal(0, 1e-3, 40)])
    s = InputScaler.fit(X)
    Z = s.apply(X)
    np.testing.assert_allclose(Z.min(axis=0)[[0, 2]], -1.0)
    np.testing.assert_allclose(Z.max(axis=0)[[0, 2]], 1.0)
    np.testing.assert_array_equal(Z[:, 1], 0.0)        # a constant status input is only shifted
    net = Mlp.create((3, 4, 1), seed=0)
    np.testing.assert_array_equal(net.with_scaler(s).forward(X), net.forward(Z))
    with pytest.raises(ValueError):
        InputScaler(np.zeros(2), np.array([1.0, 0.0]))


def test_extreme_finite_inputs_give_finite_outputs():
    net = Mlp.create((3, 5, 4, 2), seed=3, init_range=2.0)
    X = np.array([[1e308, -1e308, 0.0], [1e200, 1e200, -1e200], [-1e30, 5.0, 1e10]])
    Y = net.forward(X)
    assert np.all(np.isfinite(Y))


def test_nets_are_not_shared_between_copies():
    net = Mlp.create((2, 3, 1), seed=0)
    other = net.copy()
    other.weights[0][0, 0] += 1.0
    assert net != other
    with pytest.raises(Exception):
        net.config.sizes = (1, 1)
