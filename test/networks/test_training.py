"""Training of the MLP (arm_networks.training): RLS (3.34)-(3.36) and back-propagation (3.23), bounds, no NaN."""
import numpy as np
import pytest

from arm_networks.mlp import InputScaler, Mlp
from arm_networks.training import (BackpropTrainer, RlsTrainer, epochs_to_reach, train_backprop,
                                      train_rls)


def small_mapping(n=40, seed=7):
    """y = sin(2 x1) cos(x2) + 0.3 x1 x2 on [-1, 1]^2: smooth, learnable by a 2-5-1 net in a few epochs."""
    X = np.random.default_rng(seed).uniform(-1, 1, size=(n, 2))
    return X, (np.sin(2 * X[:, 0]) * np.cos(X[:, 1]) + 0.3 * X[:, 0] * X[:, 1])[:, None]


def literal_per_neuron_rls(net, X, Y, lam, p0):
    """(3.34)-(3.36) as printed, one P_j per neuron, e_j = delta_j: the reference for RlsTrainer."""
    W = [np.hstack([w, b[:, None]]) for w, b in zip(net.weights, net.biases)]
    P = [[p0 * np.eye(w.shape[1]) for _ in range(w.shape[0])] for w in W]
    for x, yd in zip(X, Y):
        us, h = [], np.asarray(x, float)
        for l, w in enumerate(W):
            u = np.append(h, 1.0)
            us.append(u)
            a = w @ u
            h = a if l == len(W) - 1 else 2 / (1 + np.exp(-a)) - 1
        e = [None] * len(W)
        e[-1] = yd - h
        for l in range(len(W) - 2, -1, -1):
            xo = us[l + 1][:-1]
            e[l] = 0.5 * (1 - xo ** 2) * (W[l + 1][:, :-1].T @ e[l + 1])
        newW = [w.copy() for w in W]
        for l in range(len(W)):
            u = us[l]
            for j in range(W[l].shape[0]):
                Pj = P[l][j]
                F = (Pj @ u / lam) / (1 + u @ Pj @ u / lam)                        # (3.35)
                newW[l][j] = W[l][j] + F * e[l][j]                                  # (3.34)
                P[l][j] = Pj / lam - np.outer(F, u) @ Pj / lam                      # (3.36)
        W = newW
    return W, P


def test_rls_is_the_per_neuron_3_34_to_3_36(rng):
    net = Mlp.create((2, 3, 3, 2), seed=3)
    X, Y = rng.uniform(-1, 1, (25, 2)), rng.normal(size=(25, 2))
    W, P = literal_per_neuron_rls(net, X, Y, lam=0.97, p0=50.0)
    t = RlsTrainer(net, lam=0.97, p0=50.0, trace_max=1e12, order="cyclic")
    t.epoch(X, Y)
    for l in range(3):
        np.testing.assert_allclose(t.Wa[l], W[l], rtol=1e-9, atol=1e-12)
        for Pj in P[l]:                       # every neuron of a layer has the same P_j
            np.testing.assert_allclose(t.P[l], Pj, rtol=1e-9, atol=1e-12)
    assert t.rejected == 0 and t.trace_scalings == 0


def test_backprop_step_is_minus_lr_times_the_gradient_3_23(rng):
    net = Mlp.create((2, 4, 3, 1), seed=5)
    x, y = rng.normal(size=2), rng.normal(size=1)
    gw, gb = net.gradient(x, y)
    t = BackpropTrainer(net, lr=0.05, momentum=0.5)
    t.step(x, y)
    stepped = t.net
    for l in range(3):
        np.testing.assert_allclose(stepped.weights[l], net.weights[l] - 0.05 * gw[l], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(stepped.biases[l], net.biases[l] - 0.05 * gb[l], rtol=1e-13, atol=1e-15)
    # second step: momentum adds half the first step
    gw2, gb2 = stepped.gradient(x, y)
    t.step(x, y)
    np.testing.assert_allclose(t.net.weights[0], stepped.weights[0] - 0.05 * gw2[0] - 0.5 * 0.05 * gw[0],
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("algorithm", ["rls", "backprop"])
def test_each_algorithm_reduces_the_error_and_leaves_the_input_net_alone(algorithm):
    X, Y = small_mapping()
    net = Mlp.create((2, 5, 1), seed=1)
    before = Mlp.from_dict(net.to_dict())
    if algorithm == "rls":
        trained, curve = train_rls(net, X, Y, epochs=30, lam=0.99, p0=100.0)
    else:
        trained, curve = train_backprop(net, X, Y, epochs=30, lr=0.1)
    assert net == before                                   # not mutated
    assert curve.shape == (31,) and np.all(np.isfinite(curve))
    assert curve[0] == pytest.approx(net.mse(X, Y)) and curve[-1] == pytest.approx(trained.mse(X, Y))
    assert curve[-1] < 0.1 * curve[0]


def test_rls_reaches_a_small_error_in_fewer_epochs_than_backprop():
    # y = sin(pi x) with a 1-5-1 net: the same initial weights and sample order for both algorithms,
    # back-propagation at its best rate of a grid. (On the 2-input maps of mapping_demo the result is
    # mixed: see docs/mapping/README.md.)
    X = np.random.default_rng(7).uniform(-1, 1, (40, 1))
    Y = np.sin(np.pi * X)
    threshold = 0.02 * float(np.var(Y))
    for seed in (0, 3):
        net = Mlp.create((1, 5, 1), seed=seed)
        _, rls = train_rls(net, X, Y, epochs=30, lam=0.99, p0=100.0, seed=3)
        e_rls = epochs_to_reach(rls, threshold)
        assert e_rls is not None and e_rls <= 10
        for lr in (0.03, 0.1, 0.3, 1.0):
            _, bp = train_backprop(net, X, Y, epochs=3 * e_rls, lr=lr, seed=3)
            assert epochs_to_reach(bp, threshold) is None          # not even in three times as many epochs


def test_training_is_deterministic_and_early_stops():
    X, Y = small_mapping()
    net = Mlp.create((2, 5, 1), seed=2)
    a, ca = train_rls(net, X, Y, epochs=5, seed=9)
    b, cb = train_rls(net, X, Y, epochs=5, seed=9)
    assert a == b and np.array_equal(ca, cb)
    _, cc = train_rls(net, X, Y, epochs=50, target_mse=float(ca[3]), seed=9)
    assert len(cc) == 4 and cc[-1] <= ca[3]
    assert epochs_to_reach([1.0, 0.5, 0.1], 0.5) == 1 and epochs_to_reach([1.0], 0.5) is None


def test_p_stays_bounded_finite_and_symmetric_without_excitation():
    # lam = 0.95 and a constant input: (3.36) alone would grow P by 1/0.95 per sample in the unexcited
    # directions (a factor 1e22 over 1000 samples); the trace bound keeps it at its initial trace.
    net = Mlp.create((3, 4, 1), seed=0)
    t = RlsTrainer(net, lam=0.95, p0=10.0)
    X, Y = np.tile([0.2, -0.1, 0.4], (50, 1)), np.full((50, 1), 0.3)
    for _ in range(20):
        t.epoch(X, Y)
    for P, tmax in zip(t.P, t.trace_max):
        assert np.all(np.isfinite(P))
        assert np.trace(P) <= tmax * (1 + 1e-12)
        np.testing.assert_array_equal(P, P.T)
        assert np.linalg.eigvalsh(P).min() > -1e-9 * tmax
    assert t.trace_scalings > 0 and t.rejected == 0
    assert np.all(np.isfinite(t.net.flat_params()))
    assert abs(t.net.forward(X[0])[0] - 0.3) < 1e-3      # and the one excited direction still learns


def test_p_stays_bounded_over_long_training_on_a_mapping():
    X = np.linspace(-1, 1, 20)[:, None]
    Y = np.sin(np.pi * X)
    t = RlsTrainer(Mlp.create((1, 5, 1), seed=0), lam=0.98, p0=100.0)
    for _ in range(200):                                   # 4000 samples
        t.epoch(X, Y)
    assert all(np.all(np.isfinite(P)) and np.trace(P) <= m * (1 + 1e-12) for P, m in zip(t.P, t.trace_max))
    assert t.rejected == 0
    assert t.net.mse(X, Y) < 0.01 * np.var(Y)


@pytest.mark.parametrize("algorithm", ["rls", "backprop"])
def test_no_nan_with_extreme_inputs_and_targets(algorithm):
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (30, 3)) * np.array([1e12, 1.0, 1e-9])
    X[5] = [1e300, -1e300, 1e300]
    Y = rng.normal(size=(30, 1)) * 1e6
    Y[7] = 1e150
    net = Mlp.create((3, 4, 3, 1), seed=1)
    if algorithm == "rls":
        t = RlsTrainer(net, lam=0.9, p0=1e4)
    else:
        t = BackpropTrainer(net, lr=1.0, momentum=0.9)
    for _ in range(10):
        t.epoch(X, Y)
    trained = t.net
    assert np.all(np.isfinite(trained.flat_params()))
    assert np.all(np.isfinite(trained.forward(X)))
    if algorithm == "rls":
        assert all(np.all(np.isfinite(P)) for P in t.P)
    train = train_rls if algorithm == "rls" else train_backprop
    _, curve = train(net, X, Y, 3)
    assert np.all(np.isfinite(curve))


def test_a_diverging_backprop_stalls_finite():
    X = np.random.default_rng(1).uniform(-1, 1, (20, 2)) * 1e5
    Y = X[:, :1] * 1e3
    t = BackpropTrainer(Mlp.create((2, 4, 1), seed=0), lr=10.0)
    for _ in range(20):
        t.epoch(X, Y)
    assert t.rejected > 0
    assert np.all(np.abs(t.net.flat_params()) <= 1e100)
    assert np.isfinite(t.net.mse(X, Y))


def test_non_finite_training_data_is_refused_and_bad_settings_too():
    X, Y = small_mapping(10)
    net = Mlp.create((2, 3, 1), seed=0)
    Xbad = X.copy()
    Xbad[2, 1] = np.nan
    with pytest.raises(ValueError):
        train_rls(net, Xbad, Y, 1)
    with pytest.raises(ValueError):
        train_backprop(net, X, Y[:5], 1)
    with pytest.raises(ValueError):
        train_rls(net, X, Y, 1, lam=1.5)
    with pytest.raises(ValueError):
        train_backprop(net, X, Y, 1, lr=-0.1)


def test_the_classifier_shape_trains_with_its_scaler():
    # the later use: 11 inputs of very different magnitudes (y, y', y'' of three joints, power, load)
    rng = np.random.default_rng(3)
    X = np.hstack([rng.normal(0, 1, (60, 3)), rng.normal(0, 10, (60, 3)), rng.normal(0, 100, (60, 3)),
                   rng.integers(0, 2, (60, 2))])
    Y = np.where(X[:, 3] + 0.1 * X[:, 6] > 0, 1.0, -1.0)[:, None]
    net = Mlp.create((11, 11, 20, 1), seed=0, scaler=InputScaler.fit(X))
    trained, curve = train_rls(net, X, Y, epochs=10, lam=0.99, p0=100.0)
    assert curve[-1] < 0.2 * curve[0]
    assert np.mean(np.sign(trained.predict(X)) == Y) >= 0.95
    assert Mlp.from_dict(trained.to_dict()) == trained and trained.scaler == net.scaler
