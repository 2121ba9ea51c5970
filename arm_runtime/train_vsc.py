"""Training NN_p by the general-then-specialized inverse-dynamics scheme of Fig. 5.6.

::

    python -m arm_runtime.train_vsc            # writes nn_controllers/config/vsc_nn_p.json, vsc_nn_ab.json
    python -m arm_runtime.train_vsc --check    # regenerates in memory, compares byte for byte

NN_p is also written as it stood after ``STAGES`` specialized passes (0: general learning
only), beside the weight file as ``<name>_pass<k>.json``, for the Chapter 5 report's rows at
several training stages (Figs. 5.12, 5.13, 5.17 show the controller as NN_p is trained), and
trained again with NN_a/NN_b in the loop (a^p, b^p from the identifiers in every run) as
``<name>_ab.json``, for the rows that use the identifiers: Sec. 5.5.2's NN_p exists "to overcome
any possible uncertainties in the inverse dynamics method". NN_a/NN_b are trained twice: on every
joint's state ((5.21), (5.28): ``vsc_nn_ab.json``) and, the alternative, on the joint's own
(``vsc_nn_ab_own.json``, its NN_p ``<name>_ab_own.json``).

NN_a and NN_b (:mod:`.vsc_identifiers`, Sec. 5.5.1) are trained first: the
dynamical networks of Chapter 4 by series-parallel LMS on computed-torque data
along the 4 s reference, ``ID_PASSES`` passes, step sizes ``ID_MU``.

The "plant" NN_p inverts is ``w -> s'``: the switching term the law applies at
sample k and the rate ``y(k) = (s(k+1) - s(k)) / T`` of the surface it
produces on the arm (one joint, the others under the same law). Per joint:

1. **General learning** (Fig. 2.3.b): the arm runs the law on the 4 s
   training reference ``vsc_identification`` (sin(10t/3), sin(20t/3),
   sin(10t)), with and without the 5.4 kg load grasped at 2 s, on lines and
   integral surfaces of several slopes, while the switching term is the law's
   plus a uniform random excitation over ``[-p_max, p_max]``. Each sample gives
   the input ``(s(k), r(k), y(k), slope)`` and the target ``w(k)``: the net
   learns which w produced the rate y. NN_plant is trained on this wide range;
   NN_error, the same structure, on the same runs with an excitation of a tenth
   of the range (small signals, where the scan assumes the plant linear).
2. **Specialized learning** (Fig. 2.3.c): NN_p runs in the loop on the tasks
   of Sec. 5.5 (regulation with the load, tracking with the load), asked for
   the reaching law's rate ``y_d = -p sgn(s)``; the output error
   ``e_o = y_d - y`` is mapped to the net's error by NN_error,
   ``e_n = NN_error(x, y_d) - NN_error(x, y)`` ("u_d - u = f_d(y_d) - f_d(y)"),
   and NN_p learns the target ``w + e_n`` at that sample by one
   back-propagation step, on line, over ``passes`` passes.

Everything is seeded: the same command writes the same bytes. The learning
curves (MSE per epoch of the general phase, RMS of e_o per specialized pass)
are stored in the weight file's ``meta`` for the Chapter 5 report.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from stanford_arm_sim.scenario import load_scenario

from .engine import run_closed_loop
from arm_interfaces.generated_file import out_problem
from arm_networks.mlp import InputScaler, Mlp
from arm_networks.training import BackpropTrainer, train_backprop
from nn_controllers.p_network import (FEATURES, DynamicalNnP, bundled_path, hard_limit, load_networks, nn_p_output,
                                      save_networks)
from nn_controllers.vsc import Vsc, VscConfig
from nn_controllers import vsc_identifiers as ident
from arm_networks.dynamical import DynamicalConfig, DynamicalNetwork, LmsConfig, lms_step
from arm_networks.identification import identify

JOINTS = ("joint_1", "joint_2", "joint_3")
PERIOD = 0.01
SIZES = (4, 8, 1)
SEED = 5
P_MAX = 20.0
GENERAL_SURFACES = (("line", 0.6), ("line", 2.0), ("line", 5.0), ("line", 20.0),
                    ("integral", 1.5), ("integral", 8.0))
GENERAL_EPOCHS = 8
GENERAL_P = 5.0             # the law's p while general learning excites w (the excitation dominates it)
EXCITATION = (P_MAX, P_MAX / 10)   # the excitation's half-width: NN_plant's data, NN_error's (small signals)
GENERAL_LR = 0.003
SPECIALIZED_PASSES = 6
# On-line steps alternate two tasks, so one pass must not undo the other. Measured (largest EE error after the
# grasp on regulation with the load, general learning alone 2.0 mm, the oracle 0.9 mm; after 2 / 6 passes):
# mu = 0.02: 10.4 / 498 mm (the net follows the last task's disturbance); 0.003: 12.5 / 1.2 mm;
# 0.002: 8.1 / 1.3 mm; 0.001: 1.4 / 1.4 mm.
SPECIALIZED_LR = 0.001
INITIAL_SPREAD = (0.3, 0.3, 0.1)   # random_start: rad, rad, m about the reference's start (assumed)
STAGES = (0, 2)   # specialized passes after which NN_p is also written (0: general learning only)
# The tasks of Sec. 5.5 with the load, under the adaptive schedule (the "after training" runs).
TASKS = (("vsc_regulation_load", {"adaptive": True, "c": 0.6}),
         ("vsc_tracking", {"surface": "integral", "adaptive": True, "lam": 0.3}))


ID_PASSES = 30
ID_MU = 0.002     # measured: 0.005 left joints 1 and 3 at twice the MSE; 0.0005 had not settled in 10 passes


def identification_data(inputs: str = "all"):
    """Per joint ``(Y, U)``: ``Y[k] = (y''(k), y(k), y'(k))`` (``inputs`` all: every joint's y(k), then every
    joint's y'(k), :func:`.vsc_identifiers.sample`) with ``y''(k) = (y'(k) - y'(k-1)) / T`` the joint's and
    ``U[k]`` the torque applied over [k, k+1], from computed torque along ``vsc_identification``."""
    from .engine import build_controllers

    log = run_closed_loop(load_scenario("vsc_identification"), build_controllers("computed_torque", JOINTS, PERIOD))
    q, v, u = log.position, log.velocity, log.effort
    out = {}
    for j, name in enumerate(JOINTS):
        acc = np.r_[0.0, (v[1:, j] - v[:-1, j]) / PERIOD]
        out[name] = (np.array([ident.sample(a, qk, vk, j, inputs) for a, qk, vk in zip(acc, q, v)]),
                     np.r_[u[1:, j], 0.0])
    return out


def train_identifiers(seed: int = SEED, passes: int = ID_PASSES, inputs: str = "all"):
    """NN_a, NN_b per joint on ``inputs`` (:data:`.vsc_identifiers.INPUTS`): ``{joint: (net_a, net_b, u_scale)}``
    and the metadata with the learning curves."""
    nets, curves = {}, {}
    for j, (name, (Y, U)) in enumerate(identification_data(inputs).items()):
        scale = float(np.sqrt(np.mean(U[:-1] ** 2)))
        a, b = ident.initial_networks(j, seed, inputs)
        model = ident.build_model(a, b, LmsConfig(ID_MU, ID_MU, ID_MU), inputs=inputs)
        curve = identify(model, Y, U / scale, passes)
        nets[name] = (model.phi.net, model.psi.net, scale)
        curves[name] = [float(x) for x in curve]
    return nets, {"seed": seed, "passes": passes, "mu": ID_MU, "hidden": list(ident.HIDDEN), "inputs": inputs,
                  "u_scale": {j: s for j, (_, _, s) in nets.items()}, "mse_per_pass": curves}


class _ExcitedVsc(Vsc):
    """The law with ``w = law + uniform excitation``; records ``(s, r, slope, w)`` per sample."""

    def __init__(self, config, joints, n_joints, period, amplitude, rng):
        super().__init__(config, joints, n_joints, period)
        self.amplitude, self.rng, self.rows = amplitude, rng, []

    def switching_term(self, s, e1, e2, w_law):
        w = w_law + self.rng.uniform(-self.amplitude, self.amplitude)
        self.rows.append((*self.features(s), w))
        return w


def _with_load(scenario):
    events = tuple(scenario.events_spec) + ({"time": 2.0, "type": "grasp", "mass": 5.4, "side": 0.1},)
    return dataclasses.replace(scenario, events_spec=events)


def general_data(amplitude: float, seed: int, model=None, random_start: bool = False
                 ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per joint ``(X, Y)``: inputs ``(s(k), r(k), y(k), slope)`` and targets ``w(k)``; ``model``: vsc
    overrides of where a^p, b^p come from (None: the model; ``source: nn`` with NN_a/NN_b);
    ``random_start``: every run starts from its own random state (the text: "a wide range of randomly
    selected initial state values"), uniform within ``INITIAL_SPREAD`` of the reference's start."""
    base = load_scenario("vsc_identification")
    rng = np.random.default_rng(seed)
    starts = np.random.default_rng(seed + 1000)
    rows = {j: [] for j in JOINTS}
    for loaded in (base, _with_load(base)):
        for surface, slope in GENERAL_SURFACES:
            scenario = loaded
            if random_start:
                offset = starts.uniform(-1.0, 1.0, 3) * np.array(INITIAL_SPREAD)
                scenario = dataclasses.replace(loaded, initial_position=loaded.start + offset)
            values = {"surface": surface, "p": GENERAL_P, "p_max": P_MAX, **(model or {})}
            values["c" if surface == "line" else "lam"] = slope if surface == "line" else slope / 2
            cfg = dataclasses.replace(VscConfig(), **values)
            ctrls = [_ExcitedVsc(cfg, (i,), 3, PERIOD, amplitude, rng) for i in range(3)]
            run_closed_loop(scenario, ctrls)
            for i, c in enumerate(ctrls):
                data = np.array(c.rows)
                # y(k) = r(k+1) - w(k): the rate of s that w(k) produced.
                y = data[1:, 1] - data[:-1, 3]
                rows[JOINTS[i]].append(np.column_stack([data[:-1, 0], data[:-1, 1], y, data[:-1, 2],
                                                        data[:-1, 3]]))
    out = {}
    for j, parts in rows.items():
        d = np.vstack(parts)
        out[j] = (d[:, :4], d[:, 4:5])
    return out


def train_general(data, seed: int, epochs: int):
    nets, curves = {}, {}
    for i, (j, (X, Y)) in enumerate(sorted(data.items())):
        net = Mlp.create(SIZES, seed=seed + i, scaler=InputScaler.fit(X, "std"))
        # On-line back-propagation (3.23) of Chapter 3. The inputs have heavy tails (the pushes, the
        # grasp), so they are standardized rather than range-scaled. Measured on joint 2, MSE after 8
        # epochs: backprop mu = 0.003: 3.5, mu = 0.01: 4.0; RLS lambda 0.99, P(0) = 10 I: 5.2;
        # lambda 1, 100 I: 21; RLS 0.999, 100 I with range scaling: 57; the least-squares linear fit
        # of the same data: 6.5.
        net, curve = train_backprop(net, X, Y, epochs, lr=GENERAL_LR, seed=seed + i)
        nets[j], curves[j] = net, [float(v) for v in curve]
    return nets, curves


DYN_HIDDEN = 8          # hidden nodes of the dynamical NN_p, as the MLP's
DYN_MU = 0.01           # LMS (4.8)-(4.10), general learning, on outputs in units of p_max
DYN_SPECIALIZED_MU = 0.001


class _DynTrainer:
    """On-line LMS (4.8)-(4.10) of a :class:`DynamicalNnP` at its own training equilibrium, with the
    interface :class:`_SpecializedVsc` uses (``output``, ``step``)."""

    def __init__(self, nnp: DynamicalNnP, mu: float):
        self.nnp, self.lms, self.eq = nnp, LmsConfig(mu, mu, mu), nnp.net.equilibrium()

    @property
    def net(self):
        return self.nnp

    def output(self, x, p_max: float) -> float | None:
        y = self.nnp.out_scale * self.nnp.net.output(self.nnp.inputs(x), self.eq)
        return hard_limit(y, p_max) if np.isfinite(y) else None

    def step(self, x, target) -> None:
        lms_step(self.nnp.net, self.eq, self.nnp.inputs(x), float(target[0]) / self.nnp.out_scale, self.lms)


def train_general_dynamical(data, seed: int, epochs: int, mu: float = DYN_MU):
    """General learning of the dynamical NN_p on the same data as the MLP's: per joint a net of
    ``DYN_HIDDEN`` nodes (bipolar sigmoid of gain 1, output c^T g(u*), W = 0 and small random B, c at the
    start), on-line LMS over shuffled samples; the curve is the MSE (w units) after each epoch."""
    nets, curves = {}, {}
    for i, (j, (X, Y)) in enumerate(sorted(data.items())):
        rng = np.random.default_rng(seed + i)
        cfg = DynamicalConfig(X.shape[1] + 1, DYN_HIDDEN, gain=1.0, sigmoid="bipolar", output="sigmoid")
        net = DynamicalNetwork(cfg, rng.uniform(-0.5, 0.5, DYN_HIDDEN), np.zeros((DYN_HIDDEN, DYN_HIDDEN)),
                               rng.uniform(-0.5, 0.5, (DYN_HIDDEN, cfg.n_inputs)))
        nnp = DynamicalNnP(net, InputScaler.fit(X, "std"), P_MAX)
        trainer = _DynTrainer(nnp, mu)
        Z, T = [nnp.inputs(x) for x in X.tolist()], (Y[:, 0] / P_MAX).tolist()

        def mse():
            eq = net.equilibrium()
            return float(np.mean([(P_MAX * (t - net.output(z, eq))) ** 2 for z, t in zip(Z, T)]))

        curve = [mse()]
        for _ in range(epochs):
            for k in rng.permutation(len(Z)).tolist():
                lms_step(net, trainer.eq, Z[k], T[k], trainer.lms)
            curve.append(mse())
        nets[j], curves[j] = nnp, curve
    return nets, curves


def _output(trainer, x, p_max: float) -> float | None:
    if isinstance(trainer, _DynTrainer):
        return trainer.output(x, p_max)
    return nn_p_output(trainer.net, x, p_max)


class _SpecializedVsc(Vsc):
    """NN_p in the loop, learning on line from ``e_o`` mapped by NN_error (Fig. 5.6)."""

    def __init__(self, config, joints, n_joints, period, trainer, nn_error):
        super().__init__(config, joints, n_joints, period)
        self.trainer, self.nn_error, self.pending, self.errors = trainer, nn_error, None, []

    def switching_term(self, s, e1, e2, w_law):
        s_, r, slope = self.features(s)
        if self.pending is not None:
            x, w = self.pending
            y = r - w                                    # the rate w(k-1) produced
            e_o = x[2] - y
            self.errors.append(e_o)
            hi = nn_p_output(self.nn_error, x, 1e9)
            lo = nn_p_output(self.nn_error, (x[0], x[1], y, x[3]), 1e9)
            if hi is not None and lo is not None:
                self.trainer.step(np.array(x), np.array([w + (hi - lo)]))
        x = (s_, r, -w_law, slope)
        w = _output(self.trainer, x, self.config.p_max)
        if w is None:
            w = w_law
        self.pending = (x, w)
        return w


def train_specialized(nets, nn_error, passes: int, lr: float, seed: int, stages=(), model=None):
    """The nets after ``passes`` passes, the learning curves, and ``{k: nets after k passes}`` for k in ``stages``
    (MLPs by back-propagation, dynamical NN_p by LMS, both at step ``lr``)."""
    trainers = {j: _DynTrainer(net, lr) if isinstance(net, DynamicalNnP) else
                BackpropTrainer(net, lr=lr, order="cyclic", seed=seed) for j, net in nets.items()}
    curves = {j: [] for j in nets}
    kept = {0: dict(nets)} if 0 in stages else {}
    for k in range(1, passes + 1):
        for name, values in TASKS:
            cfg = dataclasses.replace(VscConfig(), gain_source="law", p_max=P_MAX, **values, **(model or {}))
            ctrls = [_SpecializedVsc(cfg, (i,), 3, PERIOD, trainers[j], nn_error[j]) for i, j in enumerate(JOINTS)]
            run_closed_loop(load_scenario(name), ctrls)
            for j, c in zip(JOINTS, ctrls):
                e = np.array(c.errors)
                curves[j].append(float(np.sqrt(np.mean(e * e))) if len(e) else 0.0)
        if k in stages:
            kept[k] = {j: t.net for j, t in trainers.items()}
    return {j: t.net for j, t in trainers.items()}, curves, kept


def train(seed: int = SEED, general_epochs: int = GENERAL_EPOCHS, passes: int = SPECIALIZED_PASSES, model=None,
          network: str = "mlp", random_start: bool = False, specialized_lr: float | None = None, stages=None):
    """The NN_p nets and the metadata (settings, learning curves) of one deterministic training; ``model``:
    the vsc overrides of a^p, b^p in every training run (None: the model's; Sec. 5.5.2's NN_p for the
    identifiers: ``{"source": "nn", "nn_identifiers": <file>}``); ``specialized_lr``: the specialized step
    (None: ``SPECIALIZED_LR``, the dynamical net's ``DYN_SPECIALIZED_MU``); ``stages``: the passes after which
    the nets are also returned (None: ``STAGES`` for the bundled MLP only)."""
    t0 = time.perf_counter()
    wide = general_data(EXCITATION[0], seed, model, random_start)
    small = general_data(EXCITATION[1], seed + 100, model, random_start)
    dynamical = network == "dynamical"
    nets, general_curves = (train_general_dynamical(wide, seed, general_epochs) if dynamical else
                            train_general(wide, seed, general_epochs))
    nn_error, error_curves = train_general(small, seed + 10, general_epochs)
    t_general = time.perf_counter() - t0
    lr = specialized_lr if specialized_lr is not None else DYN_SPECIALIZED_MU if dynamical else SPECIALIZED_LR
    if stages is None:
        stages = STAGES if model is None and not dynamical and not random_start else ()
    keep = [k for k in stages if k < passes]
    nets, specialized, stages = train_specialized(nets, nn_error, passes, lr, seed, keep, model)
    meta = {"seed": seed, "network": network, "sizes": list(SIZES) if not dynamical else [len(FEATURES) + 1, DYN_HIDDEN, 1],
            "p_max": P_MAX, "general_epochs": general_epochs, "general_lr": DYN_MU if dynamical else GENERAL_LR,
            "general_surfaces": [list(s) for s in GENERAL_SURFACES], "specialized_passes": passes,
            "specialized_lr": lr, "tasks": [[n, v] for n, v in TASKS],
            "a_b": "model" if model is None else f"NN_a/NN_b ({model.get('identifier_inputs', 'all')} inputs)",
            "general_starts": list(INITIAL_SPREAD) if random_start else "the reference's",
            "samples": {j: int(X.shape[0]) for j, (X, _) in wide.items()},
            "curves": {"general_mse": general_curves, "nn_error_mse": error_curves,
                       "specialized_rms_e_o": specialized}}
    timings = {"general_s": t_general, "total_s": time.perf_counter() - t0}
    return nets, meta, timings, stages


def stage_meta(meta: dict, passes: int) -> dict:
    """The metadata of the nets as they stood after ``passes`` specialized passes of the training ``meta``."""
    curves = {**meta["curves"], "specialized_rms_e_o": {j: c[:passes] for j, c in
                                                        meta["curves"]["specialized_rms_e_o"].items()}}
    return {**meta, "specialized_passes": passes, "curves": curves}


def dyn_path(out: Path, random_start: bool = False) -> Path:
    """Where the dynamical NN_p (Chapter 4's network, the text's) is written, beside the weight file ``out``
    (``random_start``: its general learning from random initial states)."""
    return out.with_name(f"{out.stem}_dyn{'_random' if random_start else ''}{out.suffix}")


def ab_path(out: Path, inputs: str = "all") -> Path:
    """Where NN_p trained with NN_a/NN_b (seeing ``inputs``) in the loop is written, beside the weight file ``out``."""
    return out.with_name(f"{out.stem}_ab{'' if inputs == 'all' else '_' + inputs}{out.suffix}")


def stage_path(out: Path, passes: int) -> Path:
    """Where NN_p after ``passes`` specialized passes is written, beside the weight file ``out``."""
    return out.with_name(f"{out.stem}_pass{passes}{out.suffix}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_runtime.train_vsc", description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=None, help="weight file to write (default: the bundled one)")
    ap.add_argument("--check", action="store_true", help="regenerate in memory and compare with the file")
    ap.add_argument("--epochs", type=int, default=GENERAL_EPOCHS, help="general-learning epochs")
    ap.add_argument("--passes", type=int, default=SPECIALIZED_PASSES, help="specialized-learning passes")
    ap.add_argument("--id-passes", type=int, default=ID_PASSES, help="NN_a/NN_b identification passes")
    ap.add_argument("--out-ab", default=None, help="NN_a/NN_b weight file, every joint's state (default: the "
                    "bundled one); the own-joint alternative is written beside it as <name>_own.json")
    args = ap.parse_args(argv)
    if args.epochs < 0 or args.passes < 0 or args.id_passes < 0:
        print("--epochs, --passes and --id-passes must be >= 0", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else bundled_path()
    out_ab = Path(args.out_ab) if args.out_ab else ident.bundled_path()
    out_ids = {"all": out_ab, "own": out_ab.with_name(f"{out_ab.stem}_own{out_ab.suffix}")}
    stage_outs = ([("--out", stage_path(out, k)) for k in STAGES if k < args.passes] +
                  [("--out", ab_path(out, i)) for i in ident.INPUTS] +
                  [("--out", dyn_path(out)), ("--out", dyn_path(out, True)), ("--out-ab", out_ids["own"])])
    for option, path in (("--out", out), ("--out-ab", out_ab), *stage_outs):
        problem = None if args.check else out_problem(path)
        if problem:
            print(f"train_vsc: error: {problem.replace('--out', option, 1)}", file=sys.stderr)
            return 2
    t0 = time.perf_counter()
    ids = {i: train_identifiers(passes=args.id_passes, inputs=i) for i in ident.INPUTS}
    t_id = time.perf_counter() - t0
    nets, meta, timings, stages = train(general_epochs=args.epochs, passes=args.passes)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        texts = {out: save_networks(Path(d) / "w.json", nets, meta)}
        for inputs, (id_nets, id_meta) in ids.items():
            # NN_p for the rows that take a^p, b^p from NN_a/NN_b: trained with the fresh identifiers in the loop
            texts[out_ids[inputs]] = ident.render(id_nets, id_meta)
            fresh = Path(d) / f"ab_{inputs}.json"
            fresh.write_text(texts[out_ids[inputs]])
            ab_nets, ab_meta, _, _ = train(general_epochs=args.epochs, passes=args.passes,
                                           model={"source": "nn", "nn_identifiers": str(fresh),
                                                  "identifier_inputs": inputs})
            texts[ab_path(out, inputs)] = save_networks(Path(d) / "w.json", ab_nets, ab_meta)
        dyn_nets, dyn_meta, _, _ = train(general_epochs=args.epochs, passes=args.passes, network="dynamical")
        texts[dyn_path(out)] = save_networks(Path(d) / "w.json", dyn_nets, dyn_meta)
        rnd_nets, rnd_meta, _, _ = train(general_epochs=args.epochs, passes=args.passes, network="dynamical",
                                         random_start=True)
        texts[dyn_path(out, random_start=True)] = save_networks(Path(d) / "w.json", rnd_nets, rnd_meta)
        for k, kept in stages.items():
            texts[stage_path(out, k)] = save_networks(Path(d) / "w.json", kept, stage_meta(meta, k))
    if args.check:
        bad = 0
        for path, text in texts.items():
            try:
                old = path.read_text()
            except OSError as exc:
                print(f"cannot read {path}: {exc}", file=sys.stderr)
                return 2
            if old != text:
                print(f"{path} differs from a fresh training (run python -m arm_runtime.train_vsc)",
                      file=sys.stderr)
                bad = 1
            else:
                print(f"{path}: identical to a fresh training")
        return bad
    for path, text in texts.items():
        path.write_text(text)
    load_networks(out)
    for inputs in ident.INPUTS:
        ident.load_identifiers(out_ids[inputs], inputs)
        load_networks(ab_path(out, inputs))
    for k in stages:
        load_networks(stage_path(out, k))
    load_networks(dyn_path(out))
    load_networks(dyn_path(out, True))
    print(f"wrote {out}, {len(stages)} training stages of it and {out_ab}, {out_ids['own'].name} (NN_a/NN_b {t_id:.1f} s; NN_p general {timings['general_s']:.1f} s, "
          f"total {timings['total_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
