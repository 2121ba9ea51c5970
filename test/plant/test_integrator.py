"""The hand-written RK4 of stanford_arm_sim.integrator, and its compiled stages."""
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import machine_code
import numpy as np
import pytest

from arm_networks import jit
from stanford_arm_sim import integrator
from stanford_arm_sim.arm import StanfordArm
from stanford_arm_sim.integrator import rk4_hold, rk4_hold_vector
from stanford_arm_sim.plant import ArmSimulation
from stanford_arm_sim.scenario import load_scenario

Q0 = np.array([0.3, 1.1, 0.7])
V0 = np.array([0.9, -0.7, 0.4])
TAU = np.array([5.0, 30.0, 20.0])


def _error(arm, h, duration, reference, friction=None):
    n = int(round(duration / h))
    q, v = rk4_hold(arm.model, arm.data, Q0, V0, TAU, h, n, friction)
    return np.linalg.norm(np.r_[q - reference[0], v - reference[1]])


@pytest.mark.parametrize("friction", [None, np.array([2.0, 3.0, 5.0])])
def test_rk4_is_fourth_order(friction):
    arm = StanfordArm()
    duration = 0.5
    reference = rk4_hold(arm.model, arm.data, Q0, V0, TAU, duration / 4096, 4096, friction)
    errors = [_error(arm, duration / n, duration, reference, friction) for n in (20, 40, 80)]
    ratios = [errors[i] / errors[i + 1] for i in range(len(errors) - 1)]
    for r in ratios:
        assert 12.0 < r < 20.0, (errors, ratios)     # 2^4 = 16
    assert errors[-1] < 1e-7


def test_substeps_chain_single_steps_bit_for_bit():
    arm = StanfordArm()
    q4, v4 = rk4_hold(arm.model, arm.data, Q0, V0, TAU, 0.0025, 4)
    q, v = Q0, V0
    for _ in range(4):
        q, v = rk4_hold(arm.model, arm.data, q, v, TAU, 0.0025, 1)
    np.testing.assert_array_equal(q, q4)
    np.testing.assert_array_equal(v, v4)


def test_zero_friction_vector_equals_no_friction_bit_for_bit():
    arm = StanfordArm()
    a = rk4_hold(arm.model, arm.data, Q0, V0, TAU, 0.0025, 8)
    b = rk4_hold(arm.model, arm.data, Q0, V0, TAU, 0.0025, 8, np.zeros(3))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_inputs_are_not_modified_and_results_are_new_arrays():
    arm = StanfordArm()
    q0, v0, tau = Q0.copy(), V0.copy(), TAU.copy()
    q, v = rk4_hold(arm.model, arm.data, q0, v0, tau, 0.0025, 4, np.ones(3))
    np.testing.assert_array_equal(q0, Q0)
    np.testing.assert_array_equal(v0, V0)
    np.testing.assert_array_equal(tau, TAU)
    assert q is not q0 and v is not v0


def test_one_step_matches_the_model_acceleration():
    """For a tiny step, (v1 - v0)/h is the ABA acceleration and (q1 - q0)/h is v0."""
    arm = StanfordArm(friction=[1.0, 2.0, 3.0])
    h = 1e-6
    q, v = rk4_hold(arm.model, arm.data, Q0, V0, TAU, h, 1, arm.friction)
    np.testing.assert_allclose((v - V0) / h, arm.forward_dynamics(Q0, V0, TAU), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose((q - Q0) / h, V0, rtol=1e-4, atol=1e-4)


def _states(joints, count, seed):
    """(q, v, tau) triples over the arm's working range and beyond: large speeds and torques too."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-3, 3, joints), rng.normal(0, 4, joints), rng.normal(0, 80, joints)


def _same_bits(got, want):
    return all(g.tobytes() == w.tobytes() for g, w in zip(got, want))


@pytest.mark.parametrize("friction", [None, np.array([2.0, 3.0, 5.0])])
@pytest.mark.parametrize("substeps", [1, 4])
def test_the_compiled_path_equals_the_vector_definition_bit_for_bit(friction, substeps):
    """The compiled stages (reused ABA argument arrays) against rk4_hold_vector from each state of a
    fixed trajectory under a changing torque: exactly the same bits, not merely close."""
    arm = StanfordArm()
    q, v = Q0, V0
    for k in range(200):
        tau = TAU * np.array([np.sin(0.05 * k), np.cos(0.03 * k), 1.0 - 0.01 * k])
        want = rk4_hold_vector(arm.model, arm.data, q, v, tau, 0.0025, substeps, friction)
        got = rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, substeps, friction)
        assert _same_bits(got, want), k
        q, v = got


@pytest.mark.parametrize("joints", [3, 6])
@pytest.mark.parametrize("with_friction", [False, True])
def test_the_compiled_path_equals_the_definition_on_any_state_and_joint_count(joints, with_friction):
    arm = StanfordArm(joints=joints)
    friction = np.linspace(0.5, 4.0, joints) if with_friction else None
    for i, (q, v, tau) in enumerate(_states(joints, 300, seed=joints)):
        want = rk4_hold_vector(arm.model, arm.data, q, v, tau, 0.0025, 4, friction)
        assert _same_bits(rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, 4, friction), want), i


def test_the_comparison_sees_one_ulp():
    arm = StanfordArm()
    q, v = rk4_hold(arm.model, arm.data, Q0, V0, TAU, 0.0025, 4)
    assert not _same_bits((np.nextafter(q, np.inf), v), (q, v))


def test_the_uncompiled_stage_is_the_same_function(monkeypatch):
    """``_stage`` runs as plain Python too (what a reader can step through): the same bits."""
    monkeypatch.setattr(integrator, "_compiled_stage", lambda n: integrator._stage)
    monkeypatch.setattr(integrator, "_scratch", threading.local())
    arm = StanfordArm()
    for friction in (None, np.array([2.0, 3.0, 5.0])):
        for q, v, tau in _states(3, 20, seed=7):
            want = rk4_hold_vector(arm.model, arm.data, q, v, tau, 0.0025, 4, friction)
            assert _same_bits(rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, 4, friction), want)
    assert integrator._scratch.buffers[3][0] is integrator._stage      # it ran the Python


def test_no_product_is_fused_into_its_sum():
    """An FMA rounds once where numpy rounds twice: none may be in the stage's machine code (compiled
    as the cached kernel is, but kept in memory, where numba shows it)."""
    kern = jit.compiled(integrator._stage, cache=False)
    s = np.zeros(integrator._SLOTS * 3 + integrator._SCALARS)
    kern(s, s[:3], 1)
    assert machine_code.count(kern, machine_code.MULTIPLY) >= 5     # the code is there to read
    assert machine_code.count(kern, machine_code.FMA) == 0
    assert machine_code.fma_control() != 0     # None: a CPU without FMA, where nothing can be fused


def _fused(py, cache=True):
    """``py`` compiled as a careless copy would be: with fastmath, products fused into their sums."""
    import numba
    return numba.njit(fastmath=True)(py)


@pytest.fixture
def fresh_stage(monkeypatch):
    """The compiled stage looked up anew in this test, and again after it (its lru_cache cleared)."""
    monkeypatch.setattr(integrator, "_scratch", threading.local())
    integrator._compiled_stage.cache_clear()
    yield
    integrator._compiled_stage.cache_clear()


def test_the_start_up_check_sees_a_product_fused_into_its_sum():
    s = np.zeros(integrator._SLOTS * 3 + integrator._SCALARS)
    assert integrator.same_as_python(integrator._compiled_stage(3))
    assert not integrator.same_as_python(jit.entry_point(_fused(integrator._stage), (s, s[:3], 1)))


def test_a_cached_stage_compiled_another_way_is_set_aside_and_compiled_anew(monkeypatch, fresh_stage):
    """numba's disk cache is not keyed on the compile options: a copy compiled with fastmath would be
    loaded as it is. The plant warns, compiles the stage anew in memory and keeps the definition's bits."""
    monkeypatch.setattr(integrator, "kernel", lambda: _fused(integrator._stage))
    arm = StanfordArm()
    with pytest.warns(RuntimeWarning, match="gives other bits than its source"):
        integrator.prepare(3)
    for q, v, tau in _states(3, 50, seed=11):
        want = rk4_hold_vector(arm.model, arm.data, q, v, tau, 0.0025, 4, arm.friction)
        assert _same_bits(rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, 4, arm.friction), want)


def test_a_stage_that_differs_even_compiled_anew_is_refused(monkeypatch, fresh_stage):
    monkeypatch.setattr(integrator, "kernel", lambda: _fused(integrator._stage))
    monkeypatch.setattr(jit, "compiled", _fused)
    with pytest.warns(RuntimeWarning), pytest.raises(RuntimeError, match="the plant cannot keep its results"):
        integrator.prepare(3)


@pytest.mark.parametrize("q, v, tau, friction", [
    (np.zeros(2), np.zeros(2), TAU, None),          # a state of another arm: pinocchio refuses it
    (Q0, V0, TAU[:2], None),
    (Q0, V0, TAU[:2], np.ones(3)),                  # numpy refuses to broadcast them
    (Q0, V0, TAU, np.ones(2)),
])
def test_arguments_that_do_not_fit_the_arm_are_refused_as_the_definition_refuses_them(q, v, tau, friction):
    """The compiled stage reads only its scratch array; what a caller passes is copied into it or
    handed to pin.aba, which check it: nothing of the wrong size is read as it lies in memory."""
    arm = StanfordArm()
    for f in (rk4_hold, rk4_hold_vector):
        with pytest.raises(ValueError):
            f(arm.model, arm.data, q, v, tau, 0.0025, 1, friction)


def test_threads_integrate_at_once_each_with_its_own_buffers():
    """A thread-pool sweep integrates in several threads at once: each gets the serial bits."""
    def trajectory(seed):
        arm = StanfordArm()         # a pinocchio Data per thread: pin.aba writes into it
        out = []
        for q, v, tau in _states(3, 400, seed):
            out.append(rk4_hold(arm.model, arm.data, q, v, tau, 0.0025, 4, arm.friction))
        return [b for q, v in out for b in (q.tobytes(), v.tobytes())]

    serial = [trajectory(seed) for seed in range(4)]
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)      # threads switch within a call, not only every 5 ms
    try:
        with ThreadPoolExecutor(4) as pool:
            assert list(pool.map(trajectory, range(4))) == serial
    finally:
        sys.setswitchinterval(interval)


def test_a_plant_readies_the_compiled_stage_when_it_is_built():
    """Built in a thread, the plant has that thread's buffers and the compiled stage before its first
    step, so the first step (a realtime run's first deadline) does not wait for numba."""
    def build():
        ArmSimulation(load_scenario("composite"))
        return sorted(integrator._scratch.buffers)
    with ThreadPoolExecutor(1) as pool:
        assert pool.submit(build).result() == [3]


@pytest.mark.slow
def test_a_second_process_loads_the_stage_from_the_disk_cache(tmp_path):
    """numba caches the stage on disk (NUMBA_CACHE_DIR here, beside the module by default): the first
    process compiles it, the next loads it."""
    probe = "from stanford_arm_sim import integrator\nintegrator.prepare(3)\nk = integrator.kernel()\n"
    assert machine_code.fresh_process_cache_counts(probe, tmp_path) == (0, 1)
    assert machine_code.fresh_process_cache_counts(probe, tmp_path) == (1, 0)
