"""RLS with forgetting (nn_controllers.rls): the equations (3.16)-(3.18), least squares, forgetting, bounds."""
import warnings

import numpy as np
import pytest

from nn_controllers.rls import Rls, _diagonal_sum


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


@pytest.mark.slow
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


# -- the fast update against the equations as printed ------------------------------------------
class PrintedRls:
    """(3.16)-(3.18) with the trace bound, the symmetrisation and the rejection, written out
    as the estimator was first implemented: the oracle the optimised update must match bit for bit."""

    def __init__(self, theta, f0, lam, trace_max):
        self.theta, self.gain, self.lam, self.trace_max, self.rejected = np.array(theta, float), \
            f0 * np.eye(len(theta)), lam, trace_max, 0

    def update(self, phi, y):
        phi = np.asarray(phi, dtype=float)
        if not (np.all(np.isfinite(phi)) and np.isfinite(y)):
            self.rejected += 1
            return 0.0
        with np.errstate(over="ignore", invalid="ignore"):
            eps = y - float(self.theta @ phi)
            f = self.gain @ phi
            q = float(phi @ f)
            theta = self.theta + f * (eps / (1.0 + q))
            gain = (self.gain - np.outer(f, f) / (self.lam + q)) / self.lam
            gain = 0.5 * (gain + gain.T)
            trace = float(np.trace(gain))
            if trace > self.trace_max:
                gain *= self.trace_max / trace
        if not (np.isfinite(eps) and np.all(np.isfinite(theta)) and np.all(np.isfinite(gain))):
            self.rejected += 1
            return 0.0
        self.theta, self.gain = theta, gain
        return eps


@pytest.mark.parametrize("n", [1, 3, 7, 11])
def test_the_update_is_bit_identical_to_the_equations_as_printed(n, rng):
    theta0 = rng.normal(size=n)
    est, ref = Rls(n, theta0, f0=50.0, forgetting=0.97, trace_max=8.0 * n * 50.0), \
        PrintedRls(theta0, 50.0, 0.97, 8.0 * n * 50.0)
    scaled = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # and no floating-point warning on the way
        for k in range(600):
            phi = rng.normal(size=n) * (1e-3 if k % 150 < 90 else 3.0)   # spells of poor excitation
            y = float(rng.normal())
            if k == 200:                         # a theta from outside, as set_estimate does
                est.state.theta = ref.theta = rng.normal(size=n)
            if k == 300:                         # an asymmetric gain from outside: symmetrised again
                g = ref.gain + 1e-3 * np.triu(np.ones((n, n)), 1)
                est.state.gain, ref.gain = g.copy(), g.copy()
            if k in (400, 401):                  # non-finite and overflowing samples are rejected
                phi = np.full(n, np.nan) if k == 400 else np.full(n, 1e200)
            e, r = est.update(phi, y), ref.update(phi, y)
            assert np.float64(e).tobytes() == np.float64(r).tobytes(), k
            assert est.theta.tobytes() == ref.theta.tobytes(), k
            assert est.gain.tobytes() == ref.gain.tobytes(), k
            assert est.state.rejected == ref.rejected
            scaled += abs(np.trace(ref.gain) - ref.trace_max) < 1e-9 * ref.trace_max
    assert est.state.rejected == 2 and 10 < scaled < 500   # both paths of the trace bound were taken


def test_the_trace_is_summed_in_numpys_order(rng):
    for n in list(range(1, 20)) + [64, 130]:
        fn = _diagonal_sum(n)
        assert fn is not None, n
        for _ in range(20):
            m = rng.normal(size=(n, n)) * 10.0 ** rng.integers(-9, 10, size=(n, n))
            assert np.float64(fn(m.diagonal().tolist())).tobytes() == m.trace().tobytes()


def test_the_state_is_replaced_not_written_into_and_moderate_tracks_it():
    est = Rls(3, theta0=[0.1, 0.2, 0.3])
    assert est.moderate
    theta, gain = est.theta, est.gain
    before = theta.copy(), gain.copy()
    est.update([1.0, 2.0, 3.0], 1.0)
    assert est.theta is not theta and est.gain is not gain
    np.testing.assert_array_equal(theta, before[0])
    np.testing.assert_array_equal(gain, before[1])
    assert est.moderate
    est.state.theta = np.array([1e30, 0.0, 0.0])      # from outside, and huge: not moderate
    assert not est.moderate
    est.update([1e-30, 0.0, 0.0], 1.0)
    assert not est.moderate                            # its estimate stays huge
    est.state.theta = np.zeros(3)
    est.update([1.0, 0.0, 0.0], 1.0)
    assert est.moderate
