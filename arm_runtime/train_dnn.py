"""``arm_train_dnn``: the identification data from computed torque, the joint models' training, their weights file.

::

    arm_train_dnn [--passes N] [--static-passes N] [--seed N] [--out FILE] [--check] [--quiet]

regenerates, deterministically, the networks of the ``dnn`` controller
(:mod:`nn_controllers.dnn`) and writes ``nn_controllers/config/dnn_weights.json``
(``--out`` elsewhere): per joint NN_phi_i and NN_psi_i as dynamical networks
(Sec. 4.2, trained by LMS (4.8)-(4.11)) and, for the static baseline, as
3-layer MLPs (back-propagation), with the delays of Table 4.1 and the hidden
nodes of Table 4.2. Running it twice gives the same file byte for byte: no
timestamps or wall times are written and every float goes through ``json``
(``repr``, which round-trips float64). ``--check`` regenerates in memory and
exits 1 if the result differs from the file (0 if identical).

Data (Sec. 4.5): the arm under computed torque (the bundled
``computed_torque`` parameters: K_p = 100, K_v = 20, a 10 % inertia error)
along the scenario ``dnn_training``, the 2.4 s reference made of sin(10t/3),
sin(20t/3) and sin(10t): 240 samples at T = 0.01 s of each joint's position,
velocity and applied effort. The run is in-process and deterministic.

Training. Per joint, the regressors of (4.21) are formed by the same
:class:`~nn_controllers.dnn.JointModel` the controller uses, over the recorded
samples in time order (teacher forcing: the recorded q, q', u), and every
sample is one on-line step: predict y^(k+1) = phi^ + psi^ u(k), then at k+1
one LMS step on e(k+1) for both nets (:meth:`JointModel.learn`), exactly what
the controller does with ``online_learning`` on. ``passes`` repetitions of the
240 samples, each from fresh equilibria and history (as a run starts). Input
and output scales come from the data first (:func:`scaling_of`).

Defaults (:data:`DEFAULTS`), chosen on the training data's prediction error
only, never on a tracking run: LMS steps mu1 = mu2 = mu3 = 0.01 (0.05 and above
made the a-priori error grow within 10 passes on joints 1 and 3, with
equilibrium failures; 0.003 learns at half the rate), back-propagation step
0.05, 20 passes of each. Over 60 passes the dynamical nets' a-priori error
(mean squared, (rad/s)^2 or (m/s)^2) went 1.98e-3 -> 5.5e-4 (pass 20) ->
3.5e-4 (pass 60) on joint 1, 1.51e-4 -> 3.9e-5 -> 6.1e-5 on joint 2 (it rises
again after pass 40) and 1.35e-3 -> 4.9e-5 -> 3.6e-5 on joint 3; the static
nets' 4.6e-2 -> 2.8e-4 -> 1.9e-4, 3.2e-2 -> 2.2e-5 -> 1.0e-5, 2.5e-3 -> 2.1e-5
-> 1.5e-5. A linear least-squares fit of the same decentralized model (phi and
psi linear in the regressors) leaves 1.8e-4, 1.2e-5 and 2.4e-5: the rest is
the other joints' dither and torques, which a joint's own regressors do not
see. The whole command takes about 4 s.

Initial weights. Dynamical nets: ``W(0) = I`` (``w0`` = 1; the studies' probe
"W = 0" sets ``w0`` = 0 and mu2 = 0 in process) and ``c(0) = 0`` (Example 4.1's
W(0) = I; c(0) = 0 so that an untrained net adds nothing to the known parts of
the model), ``B(0)`` uniform in ``[-1/sqrt(m), 1/sqrt(m)]`` from
``numpy.random.default_rng(seed)`` (the inputs are not the hidden nodes, so
the identity of Example 4.1 has no meaning here). Static nets:
``Mlp.create((m, n, 1), seed)``.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from stanford_arm_sim.dh import ARM_JOINTS
from stanford_arm_sim.plant import FINISHED, PlantConfig
from stanford_arm_sim.scenario import load_scenario

from arm_interfaces.generated_file import out_problem, write_or_check
from nn_controllers.dnn import (FORMAT, TABLE_4_1, TABLE_4_2, VERSION, Delays, JointModel, Regressors, _DynamicNet, _StaticNet,
                  default_weights_file)
from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig
from arm_networks.mlp import Mlp

PROG = "arm_train_dnn"
SCENARIO = "dnn_training"
TEACHER = "computed_torque"
JOINTS = ARM_JOINTS
# mu1, mu2, mu3 of the off-line LMS, the static nets' back-propagation step, passes, seed.
DEFAULTS = {"passes": 20, "static_passes": 20, "seed": 0, "mu": (0.01, 0.01, 0.01), "lr": 0.05, "w0": 1.0,
            "dither": (5.0, 5.0, 5.0)}
DATA_HASH = "sha256 of 'N,3' then q, q', u (the applied effort, u[k] over [k, k+1]), float64 little-endian"


class DitheredTeacher:
    """Computed torque plus a random binary dither of +-``amplitude`` per joint and sample.

    Closed-loop data alone do not identify psi: the computed-torque command is
    a smooth function of the state and the reference, so u(k) is almost a
    linear combination of the regressors (without the dither, the
    least-squares input gain of the data came out negative). The dither, drawn
    from ``default_rng(seed)``, makes u independent of the state.
    """

    def __init__(self, teacher, amplitude, seed: int):
        self.teacher = teacher
        self.joints = teacher.joints
        self.centralized = True
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.seed = seed

    def reset(self, obs) -> None:
        self.teacher.reset(obs)
        self.rng = np.random.default_rng(self.seed)

    def step(self, obs):
        out = self.teacher.step(obs)
        signs = np.where(self.rng.random(len(self.joints)) < 0.5, -1.0, 1.0)
        return type(out)(out.effort + self.amplitude * signs, out.diagnostics)


def collect(plant: PlantConfig | None = None, dither=None, seed: int = 0):
    """The computed-torque run of ``dnn_training``: (q, q', u) with u[k] the effort applied over [k, k+1]."""
    from .engine import build_controllers, run_closed_loop

    plant = (plant or PlantConfig()).validate()
    scenario = load_scenario(SCENARIO)
    teacher = build_controllers(TEACHER, JOINTS, plant.control_period)[0]
    dither = DEFAULTS["dither"] if dither is None else dither
    log = run_closed_loop(scenario, [DitheredTeacher(teacher, dither, seed)], plant)
    if log.status != FINISHED:
        raise RuntimeError(f"{SCENARIO} under {TEACHER} did not finish: {log.status} {log.message}")
    # log.effort[k] is what was applied over the interval that ended at k: shift by one.
    u = log.effort[1:]
    return log.position[:-1].copy(), log.velocity[:-1].copy(), u.copy(), log.position[-1], log.velocity[-1]


def data_hash(q, v, u) -> str:
    h = hashlib.sha256(f"{q.shape[0]},{q.shape[1]}".encode())
    for a in (q, v, u):
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return h.hexdigest()


def _whitening(rows: np.ndarray) -> dict:
    """``z = T (x - mean)`` with uncorrelated unit-variance components over the data (PCA whitening,
    ``T = L^-1/2 V^T`` of the covariance ``V L V^T``; eigenvalues floored at 1e-12 of the largest)."""
    mean = rows.mean(axis=0)
    lam, V = np.linalg.eigh(np.cov(rows - mean, rowvar=False))
    lam = np.maximum(lam, 1e-12 * lam.max())
    T = V.T / np.sqrt(lam)[:, None]
    return {"offset": mean.tolist(), "transform": T.tolist()}


def _raw_rows(delays: Delays, q, v, u) -> tuple[np.ndarray, np.ndarray]:
    """The unscaled regressors of every sample as the controller forms them (u_prev = u[k-1], 0 at k = 0)."""
    reg = Regressors(delays, (np.zeros(delays.n_phi - 1), np.eye(delays.n_phi - 1)),
                     (np.zeros(delays.n_psi - 1), np.eye(delays.n_psi - 1)))
    phi, psi = [], []
    for k in range(len(q)):
        reg.push(float(q[k]), float(v[k]), float(u[k - 1]) if k else 0.0)
        phi.append(reg.raw_phi())
        psi.append(reg.raw_psi())
    return np.array(phi), np.array(psi)


def scaling_of(delays: Delays, q, v, u, v_end) -> dict:
    """Input whitening, ``s_y`` = the largest velocity change over one sample, and ``psi_0``: the input
    gain of the linear least-squares fit ``dq'(k) = a + beta^T x_phi(k) + b u(k)`` over the data."""
    phi_rows, psi_rows = _raw_rows(delays, q, v, u)
    v_next = np.append(v[1:], v_end)
    dv = v_next - v
    A = np.column_stack([np.ones_like(u), phi_rows, u])
    coef = np.linalg.lstsq(A, dv, rcond=None)[0]
    psi0 = float(coef[-1])
    if not psi0 > 0:
        raise ValueError(f"the least-squares input gain of the training data is {psi0!r}, not positive: "
                         "the data do not identify the joint")
    return {"output_scale": float(np.abs(dv).max()), "psi_scale": psi0,
            "phi_inputs": _whitening(phi_rows), "psi_inputs": _whitening(psi_rows),
            "psi_scale_fit": "least squares dq'(k) = a + beta^T x_phi(k) + b u(k) over the training data (x_phi the "
                             "regressors of NN_phi); psi_0 = b"}


def initial_dynamic(n_inputs: int, n_hidden: int, rng, w0: float = 1.0) -> DynamicalNetwork:
    """``W(0) = w0 I``, ``c(0) = 0``, ``B(0)`` uniform in ``[-1/sqrt(m), 1/sqrt(m)]``. ``w0 = 0`` with
    ``mu2 = 0`` keeps ``W = 0``: with the output ``c^T u*`` the net is then the linear map ``c^T B z``."""
    lim = 1.0 / np.sqrt(n_inputs)
    B = rng.uniform(-lim, lim, size=(n_hidden, n_inputs))
    return DynamicalNetwork(DynamicalConfig(n_inputs=n_inputs, n_hidden=n_hidden), np.zeros(n_hidden),
                            w0 * np.eye(n_hidden), B)


def run_pass(model: JointModel, q, v, u, v_end, learn: bool = True) -> float:
    """One pass over the samples, in the controller's order; the mean squared prediction error (rad/s)^2."""
    sq = 0.0
    n = len(q)
    for k in range(n + 1):
        if k < n:
            qk, vk = float(q[k]), float(v[k])
        else:
            qk, vk = float(model.regressors.q[0]), float(v_end)
        u_prev = float(u[k - 1]) if k else 0.0
        if k < n:
            model.observe(qk, vk, u_prev)
        if model.last is not None:
            if learn:
                e = model.learn(vk, u_prev)
            else:
                e = vk - (model.last.phi + model.last.psi * u_prev)
            sq += e * e
        if k < n:
            model.predict()
    return sq / n


def _fresh(delays, phi, psi, scaling, kind, mu, lr) -> JointModel:
    """A model on copies of the nets with fresh equilibria and history (a pass starts like a run)."""
    sc = {"output_scale": scaling["output_scale"], "psi_scale": scaling["psi_scale"],
          "phi_inputs": (scaling["phi_inputs"]["offset"], scaling["phi_inputs"]["transform"]),
          "psi_inputs": (scaling["psi_inputs"]["offset"], scaling["psi_inputs"]["transform"])}
    if kind == "dynamic":
        lms = LmsConfig(*mu)
        return JointModel(delays, _DynamicNet(phi.copy(), lms), _DynamicNet(psi.copy(), lms), sc)
    return JointModel(delays, _StaticNet(phi.copy(), lr), _StaticNet(psi.copy(), lr), sc)


def train_joint(i: int, q, v, u, v_end, config: dict, scaling: dict, kind: str):
    """Train joint i's two nets of ``kind``; returns (phi net, psi net, record)."""
    delays = Delays.of(TABLE_4_1[i])
    n_phi, n_psi = TABLE_4_2[i]
    seed = int(config["seed"]) + i
    if kind == "dynamic":
        rng = np.random.default_rng(seed)
        w0 = float(config["w0"])
        phi, psi = initial_dynamic(delays.n_phi, n_phi, rng, w0), initial_dynamic(delays.n_psi, n_psi, rng, w0)
        passes = int(config["passes"])
    else:
        phi = Mlp.create((delays.n_phi, n_phi, 1), seed=seed)
        psi = Mlp.create((delays.n_psi, n_psi, 1), seed=seed + 100)
        passes = int(config["static_passes"])
    mu, lr = tuple(config["mu"]), float(config["lr"])
    # Pass 0: the untrained nets; pass p: the mean squared a-priori error while learning in pass p.
    curve = [run_pass(_fresh(delays, phi, psi, scaling, kind, mu, lr), q, v, u, v_end, learn=False)]
    failures = 0
    for _ in range(passes):
        model = _fresh(delays, phi, psi, scaling, kind, mu, lr)
        curve.append(run_pass(model, q, v, u, v_end, learn=True))
        failures += model.equilibrium_failures
        phi, psi = model.phi_net.net, model.psi_net.net
    final = run_pass(_fresh(delays, phi, psi, scaling, kind, mu, lr), q, v, u, v_end, learn=False)
    record = {"mse_per_pass": curve, "mse_after_training": final, "passes": passes,
              "mse": "mean over the samples of e^2, e = q'(k+1) - (phi^ + psi^ u(k)) in (rad/s)^2 or (m/s)^2; "
                     "pass 0 and after training: without learning; pass p: a-priori errors while learning",
              "equilibrium_failures_while_training": failures}
    return phi, psi, record


def build_document(config: dict, progress: bool = False, data=None) -> dict:
    q, v, u, q_end, v_end = collect() if data is None else data
    period = PlantConfig().control_period
    joints = {}
    for i, joint in enumerate(JOINTS):
        delays = Delays.of(TABLE_4_1[i])
        scaling = scaling_of(delays, q[:, i], v[:, i], u[:, i], v_end[i])
        entry = {"delays": list(delays.as_tuple()), "hidden": list(TABLE_4_2[i]), "scaling": scaling}
        for kind in ("dynamic", "static"):
            phi, psi, record = train_joint(i, q[:, i], v[:, i], u[:, i], v_end[i], config, scaling, kind)
            if kind == "dynamic":
                entry[kind] = {"phi": phi.to_dict(), "psi": psi.to_dict()}
            else:
                entry[kind] = {"phi": phi.to_dict(), "psi": psi.to_dict()}
            entry.setdefault("training", {})[kind] = record
            if progress:
                print(f"{PROG}: {joint} {kind}: prediction MSE {record['mse_per_pass'][0]:.3g} -> "
                      f"{record['mse_after_training']:.3g} after {record['passes']} passes",
                      file=sys.stderr)
        joints[joint] = entry
    return {
        "format": FORMAT,
        "version": VERSION,
        "command": command_of(config),
        "period": period,
        "model": "q'(k+1) = phi^ + psi^ u(k) (4.21), phi^ = q'(k) + s_y f(z_phi), psi^ = psi_0 (1 + p(z_psi)); "
                 "z = [1, regressors whitened over the training data] (nn_controllers/dnn.py)",
        "data": {"scenario": SCENARIO, "teacher": f"{TEACHER}, bundled parameters", "samples": int(q.shape[0]),
                 "sha256": data_hash(q, v, u), "hash": DATA_HASH},
        "training": {"seed": int(config["seed"]), "passes": int(config["passes"]),
                     "static_passes": int(config["static_passes"]),
                     "lms": {"mu1": config["mu"][0], "mu2": config["mu"][1], "mu3": config["mu"][2],
                             "hidden_error": LmsConfig().hidden_error},
                     "static_backprop_step": float(config["lr"]),
                     "order": "time order, one step per sample, every pass from fresh equilibria and history",
                     "initial_weights": f"dynamic: W(0) = {float(config['w0']):g} I, c(0) = 0, B(0) ~ U[-1/sqrt(m), 1/sqrt(m)] from "
                                        "default_rng(seed + joint index); static: Mlp.create((m, n, 1), "
                                        "seed + joint index) (NN_psi: + 100)"},
        "joints": joints,
    }


def command_of(config: dict) -> str:
    parts = [PROG]
    for key in ("passes", "static_passes", "seed"):
        if config[key] != DEFAULTS[key]:
            parts.append(f"--{key.replace('_', '-')} {config[key]}")
    extra = [f"{key} = {config[key]!r}" for key in ("mu", "lr", "w0") if config[key] != DEFAULTS[key]]
    if extra:   # settings with no command-line flag (probes of the studies), named so the file says so
        parts.append(f"(in process, with {', '.join(extra)})")
    return " ".join(parts)


def render(doc: dict) -> str:
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


def config_from(passes=None, static_passes=None, seed=None) -> dict:
    given = {"passes": passes, "static_passes": static_passes, "seed": seed}
    out = {k: (DEFAULTS[k] if v is None else v) for k, v in given.items()}
    out["mu"], out["lr"], out["w0"] = DEFAULTS["mu"], DEFAULTS["lr"], DEFAULTS["w0"]
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description="Regenerate the dnn controller's networks (dynamical and "
                                "static, per joint) from computed-torque data, deterministically, into "
                                "nn_controllers/config/dnn_weights.json.")
    p.add_argument("--passes", type=int, default=DEFAULTS["passes"],
                   help="passes of LMS over the 240 samples, dynamical nets (default %(default)s)")
    p.add_argument("--static-passes", type=int, default=DEFAULTS["static_passes"],
                   help="passes of back-propagation, static nets (default %(default)s)")
    p.add_argument("--seed", type=int, default=DEFAULTS["seed"], help="initial weights (default %(default)s)")
    p.add_argument("--out", type=Path, default=None, metavar="FILE",
                   help="weights file (default: the bundled nn_controllers/config/dnn_weights.json)")
    p.add_argument("--check", action="store_true",
                   help="regenerate in memory and exit 1 if it differs from FILE (nothing is written)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.passes < 0 or args.static_passes < 0:
        print(f"{PROG}: error: --passes and --static-passes must be >= 0", file=sys.stderr)
        return 2
    out = default_weights_file() if args.out is None else args.out
    problem = None if args.check else out_problem(out)
    if problem:
        print(f"{PROG}: error: {problem}", file=sys.stderr)
        return 2
    config = config_from(args.passes, args.static_passes, args.seed)
    start = time.perf_counter()
    try:
        text = render(build_document(config, progress=not args.quiet))
    except (ValueError, RuntimeError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - start
    return write_or_check(PROG, out, text, command_of(config), elapsed, args.check, args.quiet)


if __name__ == "__main__":
    raise SystemExit(main())
