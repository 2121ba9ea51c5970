"""The plant's RK4 step beside MuJoCo's RK4 on the same URDF (a bench-only peer, ``requirements-bench.txt``).

MuJoCo reads ``urdf/stanford_arm.urdf`` through ``mujoco.MjModel.from_xml_path``
from a patched copy in a temporary folder: a ``<mujoco><compiler .../></mujoco>``
tag keeps the fixed DH-offset links as bodies of their own (``fusestatic="false"``),
keeps the inertias as written (``balanceinertia="false"``) and drops the visual
cylinders (``discardvisual``), so the model has the URDF's inertia and no geometry.
The rest is set to the plant's dynamics (2.14): the motor inertias J_m as
``dof_armature`` (as :class:`stanford_arm_sim.arm.StanfordArm` does), the
project's gravity, no friction (the plant's default), every constraint off
(contacts and joint limits: the plant handles limits itself, around the ODE),
the RK4 integrator at the plant's integration step (0.0025 s), and the
joint torques as ``qfrc_applied``.

:func:`dynamics_agreement` checks that the comparison is apples to apples:
``mj_forward``'s ``qacc`` against Pinocchio's ABA on the same (q, v, tau),
and one RK4 step of each from the same state.
"""
from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path

import numpy as np

from arm_graph.bench_paired import alternate, timed

ROOT = Path(__file__).resolve().parent.parent
MUJOCO_TAG = '<mujoco><compiler discardvisual="true" balanceinertia="false" fusestatic="false"/></mujoco>'


def mujoco_model(integration_step: float = 0.0025):
    """MuJoCo's model of the project's URDF, set to the plant's dynamics (see the module docstring)."""
    import mujoco

    from stanford_arm_sim.dh import GRAVITY, STANFORD_DH
    from stanford_arm_sim.urdf import URDF_FILE

    urdf = ROOT / URDF_FILE
    text = urdf.read_text()
    text = re.sub(r"(<robot[^>]*>)", r"\1\n  " + MUJOCO_TAG, text, count=1)
    with tempfile.TemporaryDirectory(prefix="arm_mujoco_") as tmp:
        path = Path(tmp) / "stanford_arm.urdf"
        path.write_text(text)
        m = mujoco.MjModel.from_xml_path(str(path))
    if m.nv != 3:
        raise RuntimeError(f"MuJoCo read {m.nv} degrees of freedom from {urdf.name}, expected 3")
    m.dof_armature[:] = [link.motor_inertia for link in STANFORD_DH[:3]]
    m.dof_damping[:] = 0.0
    m.dof_frictionloss[:] = 0.0
    m.opt.gravity[:] = GRAVITY
    m.opt.timestep = integration_step
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return m


def dynamics_agreement(inputs, integration_step: float = 0.0025, substeps: int = 4) -> dict:
    """Largest differences of MuJoCo against the plant on ``inputs`` ((q, v, tau) triples):
    accelerations (``mj_forward``'s qacc vs ``pin.aba``, absolute and relative to |qdd|),
    the state after one RK4 step (``mj_step`` vs :func:`rk4_hold` with one substep) and after
    ``substeps`` of them (``nstep``; a control period of the plant)."""
    import mujoco
    import pinocchio as pin

    from stanford_arm_sim.arm import StanfordArm
    from stanford_arm_sim.integrator import rk4_hold

    m = mujoco_model(integration_step)
    d = mujoco.MjData(m)
    arm = StanfordArm(joints=3)
    acc_abs = acc_rel = step_abs = period_abs = 0.0
    for q, v, tau in inputs:
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, v, tau
        mujoco.mj_forward(m, d)
        want = pin.aba(arm.model, arm.data, q, v, tau)
        diff = float(np.max(np.abs(d.qacc - want)))
        acc_abs = max(acc_abs, diff)
        acc_rel = max(acc_rel, diff / max(1.0, float(np.max(np.abs(want)))))
        d.time = 0.0
        mujoco.mj_step(m, d)
        q1, v1 = rk4_hold(arm.model, arm.data, q, v, tau, integration_step, 1)
        step_abs = max(step_abs, float(np.max(np.abs(np.concatenate([d.qpos - q1, d.qvel - v1])))))
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, v, tau
        d.time = 0.0
        mujoco.mj_step(m, d, substeps)
        qn, vn = rk4_hold(arm.model, arm.data, q, v, tau, integration_step, substeps)
        period_abs = max(period_abs, float(np.max(np.abs(np.concatenate([d.qpos - qn, d.qvel - vn])))))
    return {"states": len(inputs), "substeps": substeps, "qacc_max_abs_diff": acc_abs, "qacc_max_rel_diff": acc_rel,
            "rk4_step_max_abs_diff": step_abs, "period_max_abs_diff": period_abs}


def _median_per_item(body, items: int, seconds: float) -> float:
    """Median over passes of ``body()``'s wall time per item (a warm-up pass first)."""
    body()
    times, total = [], 0.0
    while not times or total < seconds:
        t0 = time.perf_counter()
        body()
        dt = time.perf_counter() - t0
        times.append(dt)
        total += dt
    return float(np.median(times)) / items


def rk4_peer(inputs, integration_step: float = 0.0025, seconds: float = 1.0, substeps: int = 4) -> dict:
    """Time per RK4 step of the plant's :func:`rk4_hold` and of MuJoCo's ``mj_step`` (RK4), from each of
    ``inputs``, two ways: as the plant takes its steps, ``substeps`` of them per call (a control period:
    ``mj_step(..., nstep=substeps)``), and one step per call; also the bare ABA (4 per RK4 step) for
    scale. The two sides' passes alternate (:func:`arm_graph.bench_paired.alternate`): ``ratio`` =
    plant / MuJoCo as the plant steps and ``ratio_one_step`` one step per call are medians of the
    pairs' ratios; each side's time is the median of its passes."""
    import mujoco
    import pinocchio as pin

    from stanford_arm_sim.arm import StanfordArm
    from stanford_arm_sim.integrator import rk4_hold

    m = mujoco_model(integration_step)
    d = mujoco.MjData(m)
    arm = StanfordArm(joints=3)
    model, data = arm.model, arm.data
    mj_step = mujoco.mj_step
    aba = pin.aba

    def plant_pass(n):
        for q, v, tau in inputs:
            rk4_hold(model, data, q, v, tau, integration_step, n)

    def mujoco_pass(n):
        for q, v, tau in inputs:
            d.qpos[:] = q
            d.qvel[:] = v
            d.qfrc_applied[:] = tau
            mj_step(m, d, n)

    def aba_pass():
        for q, v, tau in inputs:
            aba(model, data, q, v, tau)

    per = {n: alternate(timed(lambda n=n: plant_pass(n)), timed(lambda n=n: mujoco_pass(n)),
                        n * len(inputs), n * len(inputs), seconds) for n in (substeps, 1)}
    aba_call = _median_per_item(aba_pass, len(inputs), seconds / 2)
    p, p1 = per[substeps], per[1]
    return {"mujoco": mujoco.__version__, "steps": len(inputs), "integration_step": integration_step,
            "substeps": substeps, "pairs": p.pairs, "pairs_one_step": p1.pairs,
            "plant_us_per_rk4_step": float(np.median(p.a)) * 1e6, "mujoco_us_per_rk4_step": float(np.median(p.b)) * 1e6,
            "ratio": p.ratio(), "plant_us_one_step": float(np.median(p1.a)) * 1e6,
            "mujoco_us_one_step": float(np.median(p1.b)) * 1e6, "ratio_one_step": p1.ratio(),
            "aba_us_per_rk4_step": 4 * aba_call * 1e6,
            "agreement": dynamics_agreement(inputs[:: max(1, len(inputs) // 50)], integration_step, substeps)}
