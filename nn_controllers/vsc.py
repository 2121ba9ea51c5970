"""Variable structure (sliding mode) control of one joint, Chapter 5 (Sec. 5.2-5.5).

The joint subsystem (5.21): ``y1' = y2``, ``y2' = a^p(.) + b^p(.) u``. Errors
are ``e = reference - plant`` (``e1 = y_d - y``, ``e2 = y'_d - y'``), so
``e2' = y''_d - a^p - b^p u`` and the reaching law (5.6) ``s' = -p sgn(s)``
gives the control (5.7), (5.23), (5.25)::

    line (5.12):      s = c e1 + e2,                       u = [y''_d - a^p + c e2 + p sgn(s)] / b^p
    integral (5.11):  s = e2 + 2 lam e1 + lam^2 int e1,    u = [y''_d - a^p + 2 lam e2 + lam^2 e1 + p sgn(s)] / b^p

A positive ``s`` (the plant lags) raises ``u``. With an exact model ``s``
reaches zero in ``|s(0)| / p`` and stays; a disturbance ``v`` in ``e2'``
(model error, coupling, an unknown load) is rejected while ``p > |v|``
(Theorem 5.1, (5.10)). Regulation is the same law with a constant reference
(``y'_d = y''_d = 0``, (5.22)-(5.23)), model following (5.26) with the
reference model's ``y''_m`` as ``y''_d``.

Where ``a^p`` and ``b^p`` come from (``source``; ``nn``: NN_a and NN_b of
:mod:`.vsc_identifiers`, Chapter 4's dynamical networks, a non-finite output
replaced by the model's value for that sample and counted; they see every
joint's measured state as (5.21), (5.28) write, or with ``identifier_inputs
own`` the joint's own):

* ``model``: the Pinocchio model of the bare arm (the controller knows nothing
  of a grasped load), its inertia matrix scaled by ``1 + inertia_error`` as
  computed torque's is. Joint i's row of ``H y'' + n = tau`` is
  ``H_ii y_i'' = tau_i - n_i - sum_(j != i) H_ij y_j''``: a decentralized
  controller knows every joint's measured state and reference but not the other
  joints' accelerations, so it takes their *reference* accelerations,
  ``b^p = 1 / H^_ii`` and ``a^p = -(n^_i + sum_(j != i) H^_ij y''_d,j) / H^_ii``;
  what the other joints' tracking error adds is part of the disturbance p must
  exceed.

Safety. ``|b^p|`` is held at ``b_min`` or above with its known sign (positive:
a torque accelerates its own joint its way), and each hit is counted
(``b_floor_hits``). A non-finite ``a^p`` or ``b^p``, or a command that overflows,
holds the last finite command; a non-finite NN_p output falls back to the
law's ``p sgn(s)``; each is counted (``nonfinite``). Nothing non-finite leaves :meth:`Vsc.step`.

Chattering is measured in every run: the diagnostics carry the cumulative
number of sign changes of ``s`` (``s_sign_changes``) and the total variation of
``u`` (``u_variation``), the boundary layer (``boundary_layer = phi > 0``:
``sat(s/phi)`` instead of ``sgn(s)``, off by default as in the dissertation)
is there to reduce both.

Adaptive slope (Sec. 5.3.2, ``adaptive: true``, on the line): reach the
shallow line ``c`` with ``p_max`` (``reach_gain: decrease``: from ``p_max``
down towards ``p_line`` as ``|s|`` falls, the text's "progressively decreasing"); once there (Definition 5.2: ``s`` changed
sign), plan ``k`` lines and ``dT`` from the distance to the origin
(:func:`.sliding.choose_lines`, (5.18)-(5.20), share ``e = share``), slide for
``dT`` with ``p_line``, then push for ``push_time`` with ``p_max`` towards the
origin under the old line's law and take the slope of the point reached,
``c_i = -e2/e1`` (5.19), as the next line (so the state is on it), and so on
until the ``k``-th line, which is kept. On the integral surface the schedule
steps ``lam`` with ``2 lam_i = c_i`` (``lam_per_slope`` 0.5; ``2 lam`` is the surface's ``e1``
coefficient), and the integral is restarted at each new value so that the
state is on the new surface.
"""
from __future__ import annotations

import math
from math import isfinite
from dataclasses import dataclass

import numpy as np

from stanford_arm_sim.arm import StanfordArm

from arm_interfaces.diagnostics import VscDiagnostics

from .base import ControlOutput, Controller, control_output
from .params import param
from .p_network import DynamicalNnP, FastNet, fast_output, hard_limit, load_networks
from .vsc_identifiers import INPUTS, JointIdentifier, load_identifiers
from .sliding import SURFACES, choose_lines, next_slope

SOURCES = ("model", "nn")
GAIN_SOURCES = ("law", "nn", "oracle")
REACH, SLIDE, PUSH = 0, 1, 2


@dataclass(frozen=True)
class VscConfig:
    surface: str = param("line", "sliding surface: line s = c e1 + e2 (5.12) or integral "
                         "s = e2 + 2 lam e1 + lam^2 int e1 (5.11)", choices=SURFACES)
    p: float = param(5.0, "reaching-law gain p of (5.6) (rad/s^2 or m/s^2): s' = -p sgn(s)", 0.0, 1e4)
    c: float = param(1.0, "slope c of the line (5.12) (1/s); adaptive: the first, shallow line", 1e-3, 1e3)
    lam: float = param(5.0, "lambda of the integral surface (5.11) (1/s); adaptive: the first value",
                       1e-3, 1e3)
    boundary_layer: float = param(0.0, "phi: sat(s/phi) instead of sgn(s); 0 = sgn (the dissertation's)",
                                  0.0, 1e3)
    adaptive: bool = param(False, "step the slope up (Sec. 5.3.2): p_max to reach, p_line on the lines")
    p_max: float = param(20.0, "largest gain, used to reach and to push to the next line (Fig. 5.5: 20)",
                         1e-3, 1e4)
    p_line: float = param(1.0, "adaptive: gain while sliding on a line", 0.0, 1e4)
    reach_gain: str = param("hold", "adaptive: the gain while reaching the first line: hold = p_max throughout, "
                            "decrease = from p_max down to p_line in proportion to |s|/|s(0)| (the text's "
                            "\"progressively decreasing\")", choices=("hold", "decrease"))
    lam_per_slope: float = param(0.5, "adaptive, integral surface: lam_i = this x c_i for the schedule's slope "
                                 "c_i (0.5: 2 lam_i = c_i, the surface's e1 coefficient, so the state is on "
                                 "the new surface)", 0.01, 10.0)
    share: float = param(0.8, "adaptive: least sliding-time share e of (5.18)", 0.01, 0.99)
    push_time: float = param(0.1, "adaptive: dt, the push between two lines (s) (Fig. 5.5: 0.1)", 1e-3, 10.0)
    epsilon: float = param(1e-3, "adaptive: radius of the target neighbourhood of the origin "
                           "(phase plane of e1, e2)", 1e-9, 10.0)
    max_lines: int = param(50, "adaptive: most lines k the schedule may plan", 1, 500)
    c_max: float = param(20.0, "adaptive: steepest slope a push may set (1/s); c_max T well below 1 keeps "
                         "the sampled line stable", 1e-3, 1e4)
    source: str = param("model", "where a^p and b^p come from: model (Pinocchio, bare arm) or nn "
                        "(NN_a, NN_b: Chapter 4 dynamical networks, Sec. 5.5.1)", choices=SOURCES)
    nn_identifiers: str = param("", "NN_a/NN_b weight file (JSON); empty = the bundled "
                                "nn_controllers/config/vsc_nn_ab.json (identifier_inputs all) or vsc_nn_ab_own.json "
                                "(own)", read_only=True)
    identifier_inputs: str = param("all", "what NN_a, NN_b see: all = every joint's positions and velocities "
                                   "((5.21), (5.28)), own = the joint's own (Table 4.1's regressors); the weight file "
                                   "must have been trained on it", choices=INPUTS, read_only=True)
    gain_source: str = param("law", "the switching term: law = p sgn(s) of (5.6) (fixed p, or the adaptive "
                             "schedule's), nn = NN_p's output, oracle = the output a perfect NN_p would give "
                             "(r + p sgn(s) from its own inputs), both hard-limited to [-p_max, p_max]",
                             choices=GAIN_SOURCES)
    nn_weights: str = param("", "NN_p weight file (JSON); empty = the bundled nn_controllers/config/vsc_nn_p.json",
                            read_only=True)
    inertia_error: float = param(0.1, "relative error of the model inertia matrix H^ = (1+e) H", -0.9, 10.0)
    b_min: float = param(1e-3, "floor of the magnitude of b^p (1/(kg m^2) or 1/kg); its sign is known: positive", 1e-9, 1e3)

    def validate(self) -> None:
        if self.adaptive and self.p_line > self.p_max:
            raise ValueError(f"p_line = {self.p_line} is above p_max = {self.p_max}")
        if self.adaptive and self.c > self.c_max:
            raise ValueError(f"c = {self.c} is above c_max = {self.c_max}")


# VscDiagnostics(s, e1, e2, p, w, slope, a, b, phase, line, lines, reached_at, s_sign_changes, u_variation,
# b_floor_hits, nonfinite), built without the frozen __init__'s per-field setattr.
_RECORD = VscDiagnostics.positional()


class Vsc(Controller):
    """Sliding-mode control of one joint; state: the integral of e1, the adaptive phase, the
    line index and slope, the chattering counters, the last finite command."""

    name = "vsc"
    config_type = VscConfig
    diagnostics_type = VscDiagnostics

    def __init__(self, config, joints, n_joints, period):
        config.validate()
        super().__init__(config, joints, n_joints, period)
        self._model = None
        self._j = self.joints[0]
        self.net = None
        if config.gain_source == "nn":
            nets = load_networks(config.nn_weights)
            name = f"joint_{self._j + 1}"
            if name not in nets:
                raise ValueError(f"NN_p weights {config.nn_weights or 'bundled'} have no network for {name}")
            self.net = nets[name]
            # NN_p's forward pass as one callable: the dynamical net itself, or the MLP's compiled pass.
            self._fast = self.net if isinstance(self.net, DynamicalNnP) else FastNet(self.net).forward
        self.identifier = None
        if config.source == "nn":
            ids = load_identifiers(config.nn_identifiers, config.identifier_inputs)
            name = f"joint_{self._j + 1}"
            if name not in ids:
                raise ValueError(f"NN_a/NN_b weights {config.nn_identifiers or 'bundled'} have no networks for {name}")
            self.identifier = JointIdentifier(*ids[name], period, self._j, config.identifier_inputs)

    def reconfigure(self, config) -> None:
        """New parameters from the next step on. In adaptive mode ``c`` (``lam``) is the first line's
        slope: the slope in force is state and changes only by the schedule (or at the next reset).
        NN_p and NN_a/NN_b are loaded at start, so ``gain_source``/``source`` nn is refused here if
        the law did not start with it."""
        config.validate()
        if config.gain_source == "nn" and self.net is None:
            raise ValueError("gain_source nn needs NN_p, which is loaded at start: start the law with gain_source nn")
        if config.source == "nn" and self.identifier is None:
            raise ValueError("source nn needs NN_a and NN_b, which are loaded at start: start the law with source nn")
        super().reconfigure(config)

    def reset(self, obs) -> None:
        c = self.config
        self.integral = 0.0
        self.phase = REACH
        self.slope = c.c if c.surface == "line" else c.lam / c.lam_per_slope
        self.line = 1
        self.lines = 1
        self.schedule = None
        self.phase_start = 0.0
        self.reached_at = -1.0
        self.last_s = 0.0
        self.last_u = None
        self.sign_changes = 0
        self.u_variation = 0.0
        self.b_floor_hits = 0
        self.nonfinite = 0
        self._reach_sign = 0.0
        self._reach_s0 = None       # |s| when reaching began (reach_gain decrease)
        self._push_sign = 1.0
        self._prev = None           # (e1, e2, integral) of the last sample, for NN_p's residual
        if isinstance(self.net, DynamicalNnP):
            self.net.reset()         # the hidden state relaxes from rest again
        if self.identifier is not None:
            self.identifier.reset(obs.position, obs.velocity)
        self.last_w = 0.0

    # -- the model of (5.21) ---------------------------------------------------------
    @property
    def model(self) -> StanfordArm:
        """The Pinocchio model of (5.21), built when first needed: with NN_a/NN_b it is only the
        fallback of a sample whose nets fail (every copy of the arm's model is the same)."""
        if self._model is None:
            self._model = StanfordArm(joints=self.n_joints)
        return self._model

    def model_terms(self, obs) -> tuple[float, float]:
        """``(a^p, b^p)`` of this joint from the Pinocchio model (see the module docstring)."""
        j = self._j
        row = self.model.inertia_row(obs.position, j)
        n = float(self.model.nonlinear_effects(obs.position, obs.velocity)[j])
        scale = 1.0 + self.config.inertia_error
        acc = obs.reference.acceleration
        coupling = 0.0
        for i in range(self.n_joints):
            if i != j:
                coupling += row[i] * float(acc[i])
        hjj = row[j] * scale
        return -(n + scale * coupling) / hjj, 1.0 / hjj

    # -- the law -----------------------------------------------------------------------
    def step(self, obs) -> ControlOutput:
        # The helpers (_surface, switching, switching_term, features, slope_now, fast_output, hard_limit)
        # are written out here for the line surface and NN_p, each operation as the helper does it:
        # the law runs every sample, and the calls were a sixth of it.
        cfg = self.config
        j, T = self._j, self.period
        r = obs.reference
        e1 = float(r.position[j] - obs.position[j])
        e2 = float(r.velocity[j] - obs.velocity[j])
        identifier = self.identifier
        if identifier is not None and cfg.source == "nn":
            a, b = identifier.terms(obs.position, obs.velocity)
            if not (isfinite(a) and isfinite(b)):
                self.nonfinite += 1          # a net that fails: the model's value for this sample
                a, b = self.model_terms(obs)
        else:
            a, b = self.model_terms(obs)
        bad = not (isfinite(a) and isfinite(b))
        if bad:
            a, b = 0.0, 1.0
        if b < cfg.b_min:
            self.b_floor_hits += 1
            b = cfg.b_min
        line, adaptive = cfg.surface == "line", cfg.adaptive
        if not line:
            self.integral += T * e1
        s = ((self.slope if adaptive else cfg.c) * e1 + e2) if line else self._surface(e1, e2)

        p, sw = cfg.p, None
        if adaptive:
            p, sw = self._adapt(obs, e1, e2, s)
            s = (self.slope * e1 + e2) if line else self._surface(e1, e2)   # the slope may have changed
        if sw is None:
            phi = cfg.boundary_layer
            if phi > 0.0:
                q = s / phi
                sw = 1.0 if q > 1.0 else (-1.0 if q < -1.0 else q)
            else:
                sw = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
        w_law = p * sw
        if cfg.gain_source == "nn" and self.net is not None:
            prev = self._prev
            if prev is None:
                res = 0.0
            else:
                before = ((self.slope if adaptive else cfg.c) * prev[0] + prev[1]) if line else self._surface(*prev)
                res = (s - before) / T + self.last_w
            slope = self.slope if adaptive else (cfg.c if line else 2.0 * cfg.lam)
            try:
                y = self._fast((s, res, -w_law, slope))
            except OverflowError:
                y = math.nan
            if isfinite(y):
                p_max = cfg.p_max
                w = p_max if y > p_max else (-p_max if y < -p_max else y)
            else:
                self.nonfinite += 1
                w = w_law
        else:
            w = self.switching_term(s, e1, e2, w_law)
        if line:
            eq = self.slope * e2 if adaptive else cfg.c * e2
        else:
            lam = cfg.lam_per_slope * self.slope if adaptive else cfg.lam
            eq = 2.0 * lam * e2 + lam * lam * e1
        u = (float(r.acceleration[j]) - a + eq + w) / b
        if bad or not isfinite(u):
            self.nonfinite += 1
            u = 0.0 if self.last_u is None else self.last_u
        if self.last_u is not None:
            self.u_variation += abs(u - self.last_u)
        if (s > 0.0 and self.last_s < 0.0) or (s < 0.0 and self.last_s > 0.0):
            self.sign_changes += 1
        if s != 0.0:
            self.last_s = s
        self.last_u = u
        self.last_w = w
        if identifier is not None:
            identifier.applied(u)
        self._prev = (e1, e2, self.integral)
        diag = _RECORD(s, e1, e2, p, w, self.slope, a, b, self.phase, self.line, self.lines, self.reached_at,
                       self.sign_changes, self.u_variation, self.b_floor_hits, self.nonfinite)
        return control_output(np.array([u]), diag)

    def _surface(self, e1: float, e2: float, integral: float | None = None) -> float:
        cfg = self.config
        if cfg.surface == "line":
            c = self.slope if cfg.adaptive else cfg.c
            return c * e1 + e2
        lam = cfg.lam_per_slope * self.slope if cfg.adaptive else cfg.lam
        return e2 + 2.0 * lam * e1 + lam * lam * (self.integral if integral is None else integral)

    def slope_now(self) -> float:
        """The surface's e1 coefficient in force: c, or 2 lambda."""
        cfg = self.config
        if cfg.adaptive:
            return self.slope
        return cfg.c if cfg.surface == "line" else 2.0 * cfg.lam

    def features(self, s: float) -> tuple[float, float, float]:
        """NN_p's inputs but the desired rate (:data:`.p_network.FEATURES`): ``s``, the residual
        ``r = (s(k) - s(k-1)) / T + w(k-1)`` (s(k-1) on the current surface), the slope."""
        if self._prev is None:
            r = 0.0
        else:
            r = (s - self._surface(*self._prev)) / self.period + self.last_w
        return s, r, self.slope_now()

    def switching_term(self, s: float, e1: float, e2: float, w_law: float) -> float:
        """The term that replaces ``p sgn(s)`` in (5.7): the law's, or NN_p's (Sec. 5.5.2), whose
        desired rate of s is the law's ``-w_law``; a non-finite NN_p output falls back to the law's.

        ``oracle``: NN_p's ideal output in closed form from its own inputs. With ``s' = -w + v`` the
        residual ``r`` is v over the last sample, so ``w = r - y_d = r + w_law`` gives the desired rate
        ``y_d = -p sgn(s)`` of (5.6) if v holds for one more sample: the inverse of ``w -> s'`` that NN_p
        is trained to be, and the upper bound of what a perfect NN_p gives."""
        if self.config.gain_source == "oracle":
            _, r, _ = self.features(s)
            w = r + w_law
            return hard_limit(w, self.config.p_max) if math.isfinite(w) else w_law
        if self.net is None or self.config.gain_source != "nn":
            return w_law
        s_, r, slope = self.features(s)
        w = fast_output(self._fast, (s_, r, -w_law, slope), self.config.p_max)
        if w is None:
            self.nonfinite += 1
            return w_law
        return w

    def _adapt(self, obs, e1: float, e2: float, s: float) -> tuple[float, float | None]:
        """The phase machine of Sec. 5.3.2; returns the gain and, in a push, the forced switch sign."""
        cfg, t = self.config, obs.t
        if self.phase == REACH:
            if self._reach_sign == 0.0:
                self._reach_sign = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
            if self._reach_sign != 0.0 and s * self._reach_sign > 0.0:
                if cfg.reach_gain == "decrease":
                    if self._reach_s0 is None:
                        self._reach_s0 = abs(s)
                    return cfg.p_line + (cfg.p_max - cfg.p_line) * min(1.0, abs(s) / self._reach_s0), None
                return cfg.p_max, None
            # Definition 5.2: the manifold is reached; plan the lines (5.18)-(5.20).
            self.reached_at = t
            rho0 = math.hypot(e1, e2)
            if rho0 > cfg.epsilon:
                self.schedule = choose_lines(rho0, self.slope, cfg.push_time, cfg.p_max, cfg.epsilon,
                                             cfg.share, cfg.max_lines, cfg.c_max)
                self.lines = self.schedule.k
            self.phase, self.phase_start = SLIDE, t
            return cfg.p_line, None
        if self.phase == SLIDE:
            if (self.schedule is not None and self.line < self.lines
                    and t - self.phase_start >= self.schedule.dT - 1e-9):
                self.phase, self.phase_start = PUSH, t
                self._push_sign = 1.0 if e1 > 0 else -1.0
            else:
                return cfg.p_line, None
        # PUSH: p_max towards the origin under the old line's law, for push_time or until the
        # point reached is on the steepest allowed line (sliding.push).
        if (t - self.phase_start < cfg.push_time - 1e-9 and e1 * self._push_sign > 0.0
                and cfg.c_max * e1 * self._push_sign + e2 * self._push_sign > 0.0):
            return cfg.p_max, self._push_sign
        self.slope = next_slope(e1, e2, self.slope, cfg.c_max)
        if cfg.surface == "integral":
            if self._prev is not None:   # keep s(k) - s(k-1) of the residual across the restart
                self._prev = (self._prev[0], self._prev[1], self._prev[2] - self.integral)
            self.integral = 0.0
        self.line += 1
        self.phase, self.phase_start = SLIDE, t
        return cfg.p_line, None
