"""RLS with forgetting (nn_controllers.rls): the equations (3.16)-(3.18), least squares, forgetting, bounds."""
import numpy as np
import pytest

from nn_controllers.rls import Rls


def test_one_update_is_exactly_3_17_and_3_18(rng):
    n, lam = 4, 0.98
    est = Rls(n, theta0=rng.normal(size=n), f0=3.0, forgetting=lam)
    est.state.gain = np.diag([1.0, 2.0, 3.0, 4.0])
    theta, F = est.theta.copy(), est.gain.copy()
    phi, y = rng.normal(size=n), 0.7
    eps = est.update(phi, y)
    assert eps == pytest.approx(y - theta @ phi)                                        # (3.16)
    q = phi @ F @ phi
    np.testing.assert_allclose(est.theta, theta + F @ phi * eps / (1 + q), rtol=1e-13)    # (3.17)
    np.testing.assert_allclose(est.gain, (F - np.outer(F @ phi, phi @ F) / (lam + q)) / lam, rtol=1e-13)  # (3.18)
    assert est.predict(phi) == pytest.approx(est.theta @ phi)


def test_with_lambda_one_it_is_batch_least_squares(rng):
    n, m, f0 = 5, 60, 1e8
    theta0 = rng.normal(size=n)
    Phi = rng.normal(size=(m, n))
    y = Phi @ rng.normal(size=n) + 0.1 * rng.normal(size=m)
    est = Rls(n, theta0=theta0, f0=f0, forgetting=1.0)
    for phi, yk in zip(Phi, y):
        est.update(phi, yk)
    # Exactly: least squares with the prior theta0 weighted by F(0)^-1 ...
    regularized = np.linalg.solve(Phi.T @ Phi + np.eye(n) / f0, Phi.T @ y + theta0 / f0)
    np.testing.assert_allclose(est.theta, regularized, rtol=1e-7)
    # ... which for a large F(0) is the ordinary batch solution.
    np.testing.assert_allclose(est.theta, np.linalg.lstsq(Phi, y, rcond=None)[0], rtol=1e-6)
    np.testing.assert_allclose(np.linalg.inv(est.gain), Phi.T @ Phi + np.eye(n) / f0, rtol=1e-6)


def test_forgetting_tracks_a_parameter_step(rng):
    before, after = np.array([1.0, -2.0, 0.5]), np.array([1.5, -1.0, 0.0])
    forgetting, remembering = Rls(3, forgetting=0.9), Rls(3, forgetting=1.0)
    for k in range(400):
        phi = rng.normal(size=3)
        y = (before if k < 200 else after) @ phi
        forgetting.update(phi, y)
        remembering.update(phi, y)
        if k == 199:
            np.testing.assert_allclose(forgetting.theta, before, atol=1e-6)
    np.testing.assert_allclose(forgetting.theta, after, atol=1e-6)
    # Without forgetting the old data still weighs half: far from the new parameters.
    assert np.abs(remembering.theta - after).max() > 0.1


@pytest.mark.parametrize("phi", [np.zeros(3), np.array([1.0, 0.0, 0.0])], ids=["none", "one direction"])
def test_the_gain_stays_bounded_when_excitation_vanishes(phi):
    """(3.18) alone gives F/lambda^k in the unexcited directions: overflow after ~35 000 samples."""
    est = Rls(3, theta0=[0.1, 0.2, 0.3], f0=1e4, forgetting=0.98)
    bound = est.trace_max
    assert bound == pytest.approx(3e4)                       # default: trace(F(0))
    for _ in range(100_000):
        est.update(phi, phi @ [0.1, 0.2, 0.3])
    F = est.gain
    assert np.all(np.isfinite(F)) and np.trace(F) <= bound * (1 + 1e-12)
    np.testing.assert_allclose(F, F.T, rtol=0, atol=0)
    assert np.all(np.linalg.eigvalsh(F) > 0)
    np.testing.assert_allclose(est.theta, [0.1, 0.2, 0.3])  # nothing to learn, nothing learnt
    # When excitation returns in the directions that had none, they learn at once.
    target = np.array([0.1, 2.0, 3.0])
    for phi_k in np.eye(3).repeat(5, axis=0):
        est.update(phi_k, phi_k @ target)
    np.testing.assert_allclose(est.theta, target, atol=1e-3)


@pytest.mark.parametrize("phi, y", [([np.nan, 1.0], 1.0), ([1.0, np.inf], 1.0), ([1.0, 1.0], np.nan),
                                    ([1e200, 1e200], 1e300)])
def test_non_finite_samples_are_rejected_and_the_estimate_kept(phi, y):
    est = Rls(2, theta0=[0.5, -0.5])
    est.update([1.0, 2.0], 3.0)
    before = est.state.copy()
    assert est.update(phi, y) == 0.0
    assert est.state.rejected == 1
    np.testing.assert_array_equal(est.theta, before.theta)
    np.testing.assert_array_equal(est.gain, before.gain)
    assert np.isfinite(est.predict([1.0, 1.0]))


def test_reset_and_state_copy_are_independent():
    est = Rls(2, theta0=[1.0, 2.0], f0=10.0)
    saved = est.state.copy()
    est.update([1.0, 0.0], 5.0)
    assert saved.theta.tolist() == [1.0, 2.0] and est.theta[0] != 1.0
    est.reset([0.0, 0.0])
    assert est.theta.tolist() == [0.0, 0.0]
    np.testing.assert_array_equal(est.gain, 10.0 * np.eye(2))


@pytest.mark.parametrize("kwargs, match", [
    (dict(n=0), "positive number of parameters"),
    (dict(n=2, f0=-1.0), "f0"),
    (dict(n=2, forgetting=0.0), r"lambda must be in \(0, 1\]"),
    (dict(n=2, forgetting=1.01), r"lambda must be in \(0, 1\]"),
    (dict(n=2, trace_max=np.inf), "trace_max"),
    (dict(n=2, theta0=[1.0]), "theta0 must be 2 finite values"),
    (dict(n=2, theta0=[1.0, np.nan]), "theta0 must be 2 finite values"),
])
def test_bad_arguments_say_what_to_fix(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Rls(**kwargs)


def test_wrong_regressor_size_is_an_error():
    with pytest.raises(ValueError, match="phi must have 3 entries"):
        Rls(3).update([1.0, 2.0], 0.0)
