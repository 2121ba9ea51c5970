"""Decentralized model reference adaptive control of Chapter 3 (Lozano-Landau, Sec. 3.2).

One controller per joint i controls the joint *velocity*, which has no
sampled zero near the unit circle, and gets position tracking from the
modified velocity reference (3.1)::

    y'_d(k+1) = y'_r(k+1) + c [y_r(k) - y(k)]

(y_r, y'_r the reference position and velocity). The plant of joint i is one
of the linearized subsystem models of :mod:`.subsystem_models`,
``y'(k+1) = a_1 y'(k) + b_0 u(k) + C v(k) + V = theta^T phi(k)``. The
objective is ``D(d^-1)[y'(k+1) - y'_d(k+1)] = 0`` with the designer's stable
``D(d^-1) = 1 + d1 d^-1 + d2 d^-2`` (3.6); writing ``D - A = d^-1 R`` the
control (3.15) is the u(k) that makes the estimated model meet it::

    u(k) = (1/b^_0) [D y'_d(k+1) - R^ y'(k) - sum_j C^_j v_j(k) - V^]
         = (1/b^_0) [y'_d(k+1) + d1 (y'_d(k) - y'(k)) + d2 (y'_d(k-1) - y'(k-1))
                     - a^_1 y'(k) - sum_j C^_j v_j(k) - V^]

(the models have ``B = b_0``, so the ``B*`` term of (3.15) is absent). The
parameters are estimated by RLS with forgetting (3.16)-(3.18), see
:mod:`.rls`. The estimator learns the plant parameters ``[b_0, a_1, C, V]``
with target ``y'(k)``; this is (3.16) with the known part of ``R`` (the
coefficients of D) moved to the measured side, so the a-priori error
``eps(k) = D y'(k) - theta^(k-1)^T phi(k-1)`` is exactly the same number.

The input entry of ``phi(k-1)`` (``estimator_input``): ``commanded`` (default)
is the command this controller sent at k-1, limited to the drive's rating
``effort_limit`` that the controller knows (its own output stage saturates
there; the bundled file gives the URDF's limits), as an adaptive law that is
not told of a power failure sees it; ``applied`` is the effort the plant
applied over the last interval (``Observation.effort``: after saturation, zero
during a power failure). Without the limit the commanded reading feeds the
estimator torques the drive cannot give whenever a motion saturates (step,
the composite task's mismatched start): measured, the rule-switched composite
run went from 4.4 to 17.5 mm RMS. The default is the dissertation's
reading: it zeroes "the input torques applied to the joints" during the power
failure of Sec. 3.5.4 and calls control 1 robust to it (Sec. 3.4.1 (d)),
which describes an estimator that goes on believing its own command; with the
applied effort the estimator is told of the failure and there is nothing to
be robust to (docs/decisions.md, "Estimator input during a power failure";
both readings side by side in docs/chapter3_report.md).

Normalization. b_0 is about T / inertia ~ 2e-3 while the other parameters are
of order 0.1-1, so with ``F(0) = f0 I`` a single sample can move b^_0 by many
times its size (on the first sample of every preamble scenario gravity drove
it below zero). The estimators therefore work on ``b_0 / b0_initial`` with the
input entry ``u b0_initial`` (a velocity change): the same model, every
parameter of order one. Measured with b0_initial = 3e-3: the start-up error
peak of the preamble scenarios fell from 3.57 to 0.99 mm and their RMS errors
fell by 14-70 % (mrac1 coupling_inertia 0.51 -> 0.33, parabolic 0.49 -> 0.19;
composite, dominated by its initial offset, by 0.2 %);
mismatched_start and cartesian_goal moved by < 5 %. ``b0_initial`` is
therefore fixed for the controller's lifetime (read-only).

Readings of the scan and the defaults, measured with ``run_closed_loop`` on
the bundled scenarios at T = 0.01 s (numbers: RMS end-effector error, mm,
before the start-up dither of the last item (now off by default), which moves
them by < 1 % except where stated there; effective_inertia figures are of the scenario's first
version, which varied H11 by 16 % only - ``make chapter3`` has current ones):

* ``c`` is per sample in the scan ("0.3 to 0.6 for a critically damped
  response"); here ``position_gain`` is in SI units, ``c_si = c / T``. With
  deadbeat velocity tracking and trapezoidal integration of the position the
  error obeys ``e(k+1) = e(k) - (c/2)(e(k) + e(k-1))``, critically damped at
  ``c = 6 - 4 sqrt(2) = 0.343``: default 34 1/s (scale it with 1/T). On
  ``mismatched_start`` (0.1 rad initial error, the effort saturates) 34 1/s
  gives <= 6 % overshoot and 2 % settling in 0.07-0.13 s; 40 1/s gives 12-20 %,
  60 1/s over 50 %. Larger values do lower the error of the smooth motions
  (50 1/s: mrac1 coupling_inertia 0.25 -> 0.18) at the price of that overshoot.
* D is not in the scan: default ``D = 1`` (deadbeat, d1 = d2 = 0). d1 = -0.2
  or D = (1 - 0.2 d^-1)(1 - 0.3 d^-1) raised the error of every scenario
  (mrac2 coupling_inertia 0.41 -> 0.51, 0.72) and only saturated fewer samples.
* ``b0_initial = 2e-3`` (T / 5 kg m^2, the inertia of joints 2 and 3): start-up
  peak 0.62 mm; 1e-3, 3e-3, 5e-3 gave 1.35, 0.99, 1.46 mm.
* ``b0_min = 5e-4`` (T / 20 kg m^2) floors ``|b^_0|`` in the law, keeping its
  sign, so the law never divides by a vanishing estimate. It must stay below
  every joint's b_0: with 1e-3 (above the loaded joint 3's ~9.6e-4) mrac2 on
  unknown_load went 0.30 -> 0.92; with 1e-4 cartesian_goal 0.12 -> 0.16.
* ``b0_positive``: b_0 > 0 physically (a torque accelerates its joint its
  way), and discrete MRAC assumes the sign of b_0 known, so the estimate is
  projected onto ``b^_0 >= b0_min`` after each update. Before the
  normalization, model 1 on mismatched_start at c = 50-60 1/s estimated
  b^_0 < 0 three samples in (saturated torques, 11 parameters) and drove joint
  1 into its end stop; with it no bundled scenario needs the projection, which
  stays as a guard.
* F(0) = 10000 I and lambda = 0.98 as in the scan. trace(F) <= 10 trace(F(0))
  (``trace_ratio = 10``): against 1, mrac1 improves on coupling_inertia 0.32 ->
  0.25, effective_inertia 0.16 -> 0.11, unknown_load 0.31 -> 0.24; mrac2 is
  unchanged, 100 gains < 5 % more. lambda = 0.95 would lower mrac2's errors
  (unknown_load 0.30 -> 0.18) but is not the dissertation's value.
* Learning signal: the text's only aid is "a learning signal is applied during
  the first 0.2 sec. to enable the adaptation algorithm to converge to the
  proper parameters before the trajectory of interest starts at t = 0.2 sec."
  (Sec. 3.3.3, OCR line 3145; Sec. 3.3.4, line 3211: "a small learning signal
  of 0.2 seconds duration"). It is the scenarios' 0.2 s preamble, a motion of
  the reference (:func:`stanford_arm_sim.trajectories.learning_signal`), and
  the controller adapts from its first sample; nothing is added to the
  command (``dither`` off, the default). The declared alternative
  (``dither`` on, an earlier version's default): ``learning_amplitude`` = 2
  N m of PRBS (7-bit maximal-length sequence) dither added to the command over
  the first ``learning_time`` = 0.1 s, for references without a preamble:
  mrac3 cartesian_goal 0.088 -> 0.070, learning_preamble 0.160 -> 0.153, every
  other run within 1 %; 10 N m over 0.2 s made every run worse. The numbers
  of this docstring were measured with it on.

Variant switching (Sec. 3.4, 6.3): :meth:`Mrac.set_variant` takes effect at the
start of the next :meth:`Mrac.step`, which reports ``switched``. How the new
variant's estimator starts is ``switch_mode``:

* ``scratch``: from theta(0), F(0), as at the start of a run;
* ``inherit`` (default): as scratch, except that b_0, a_1 and the constant V
  (when both models have one; model 1 has none) take the old estimator's values;
* ``parallel``: all three estimators learn at every sample from the same
  data, so a switch only changes whose estimate computes u (bumpless).

Measured on seven tasks with switches (composite 2->1 at 0.4 s, 1->2 at
2.58 s, 2->1 at 3.0 s; power_failure 2->1->2 around the failure, unknown_load
2->1 at the grasp, step and parabolic 2->1->2 at the acceleration jumps,
coupling_inertia 2->1 and effective_inertia 1->2 at 0.2 s): summed RMS error
scratch 6.07, inherit 6.04, parallel 6.47 mm (composite 4.40, 4.40, 4.45;
after its first 0.4 s 1.07, 1.04, 1.27 against 1.13 and 1.28 for control 1 or
2 alone). With a switch every 5 samples: inherit 5.71, scratch 6.01, parallel
6.32. Copying the F block of the common parameters as well was worse (6.20).
Part of why switching beats either control alone is that a restarted
estimator is alert again (F = F(0)): a switch acts as a covariance reset.

Stability advice: keep ``position_gain`` near 0.34/T; keep ``b0_min`` below
T over the largest effective inertia the joint can have (with its load);
a D with roots near the unit circle slows the velocity loop and lets the
coupling through; keep ``b0_positive`` unless a joint's sign is unknown.

Nothing non-finite leaves :meth:`Mrac.step`: the estimator rejects non-finite
samples, and a non-finite command is replaced by the last finite one
(``held`` in the diagnostics).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_interfaces.diagnostics import MracDiagnostics

from .base import ControlOutput, Controller, control_output
from .params import param
from .rls import MODERATE, Rls
from .subsystem_models import A1, B0, History, regressor_getter, subsystem_model

# MracDiagnostics(variant, a1, b0, prediction_error, command, s, desired_velocity, held, switched)
_RECORD = MracDiagnostics.positional()

VARIANTS = (1, 2, 3)
SWITCH_MODES = ("scratch", "inherit", "parallel")
ESTIMATOR_INPUTS = ("commanded", "applied")
_VARIANT_HELP = "subsystem model the control is built on: 1 (11 parameters), 2 (3) or 3 (7)"


# MRAC parameters on the DC motor plant (``PlantConfig(actuator="dc_motor")``), where u is an armature
# voltage: the torque-plant values scaled by the motors' torque per volt at standstill (gain = N K_t /
# R_m = 5 N m/V, 10 N/V; docs/decisions.md, "DC motor model of the plant"): b0_initial = T gain /
# 5 kg m^2, b0_min = T gain / 20 kg m^2, the 2 N m dither (when on) as 0.4 V, the drive rating the
# amplifier's 40 V. The text's plant (the Chapter 3 report, the thresholds, the classifier's teacher
# runs and the composite task run on it).
DC_MOTOR_SETTINGS = {"b0_initial": 0.01, "b0_min": 2.5e-3, "learning_amplitude": 0.4, "effort_limit": 40.0}


def plant_settings(actuator: str) -> dict:
    """The MRAC parameter overrides for a plant driven by ``actuator`` (``torque``: none, the bundled file's)."""
    return dict(DC_MOTOR_SETTINGS) if actuator == "dc_motor" else {}


@dataclass(frozen=True)
class MracConfig:
    variant: int = param(2, _VARIANT_HELP, 1, 3)
    switch_mode: str = param("inherit", "how the estimator of a variant switched to starts: "
                             "scratch, inherit (common parameters copied) or parallel (all learn always)",
                             choices=SWITCH_MODES)
    position_gain: float = param(34.0, "c of (3.1) in 1/s (the scan's per-sample c is c T); "
                                 "critically damped at 0.343/T", 0.0, 1000.0)
    d1: float = param(0.0, "D(d^-1) = 1 + d1 d^-1 + d2 d^-2: velocity error dynamics (0, 0: deadbeat)",
                      -2.0, 2.0)
    d2: float = param(0.0, "second coefficient of D(d^-1)", -1.0, 1.0)
    forgetting: float = param(0.98, "RLS forgetting factor lambda of (3.18)", 0.5, 1.0)
    initial_gain: float = param(1e4, "RLS initial gain F(0) = f0 I", 1e-6, 1e12)
    trace_ratio: float = param(10.0, "bound of trace(F) as a multiple of trace(F(0))", 1e-6, 1e6)
    b0_initial: float = param(2e-3, "initial estimate of b_0 ((rad/s)/(N m) per sample, ~T/inertia); "
                              "also the unit b_0 is estimated in, so fixed at start", 1e-9, 1.0, read_only=True)
    a1_initial: float = param(1.0, "initial estimate of a_1", -2.0, 2.0)
    b0_min: float = param(5e-4, "floor of |b^_0| in the control law (5e-4: T / 20 kg m^2)", 1e-12, 1.0)
    b0_positive: bool = param(True, "project the estimate onto b^_0 >= b0_min (a torque's sign is known)")
    dither: bool = param(False, "add a PRBS dither to the command over the first learning_time s (off: the "
                         "text's only learning signal is the reference's 0.2 s preamble, Sec. 3.3.3)")
    learning_time: float = param(0.1, "seconds from the start of the run during which the dither (when on) is "
                                 "added", 0.0, 60.0)
    learning_amplitude: float = param(2.0, "amplitude of that dither (N m or N; V on the DC motor plant)",
                                      0.0, 1000.0)
    estimator_input: str = param("commanded", "input entry of the estimator's regressor: commanded (the command "
                                 "this controller sent) or applied (the plant's effort: after saturation, zero "
                                 "during a power failure)", choices=ESTIMATOR_INPUTS)
    effort_limit: float = param(0.0, "the drive's rating (N m or N) the commanded input is limited to "
                                "(the controller's output stage saturates there); 0: no limit", 0.0, 1e9)

    def validate(self) -> None:
        check_variant(self.variant)
        if self.switch_mode not in SWITCH_MODES:
            raise ValueError(f"switch_mode must be one of {', '.join(SWITCH_MODES)}; got {self.switch_mode!r}")
        if self.estimator_input not in ESTIMATOR_INPUTS:
            raise ValueError(f"estimator_input must be one of {', '.join(ESTIMATOR_INPUTS)}; "
                             f"got {self.estimator_input!r}")
        # Roots of z^2 + d1 z + d2 strictly inside the unit circle (Jury test).
        if not (abs(self.d2) < 1 and abs(self.d1) < 1 + self.d2):
            raise ValueError(f"D(d^-1) = 1 + {self.d1} d^-1 + {self.d2} d^-2 is not stable; "
                             "choose |d2| < 1 and |d1| < 1 + d2 (d1 = d2 = 0 is deadbeat)")


def check_variant(v) -> int:
    """``v`` as an int if it is the integer 1, 2 or 3; ValueError otherwise."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v not in VARIANTS:
        raise ValueError(f"variant must be the integer 1, 2 or 3 (the subsystem models of Sec. 3.2), got {v!r}")
    return int(v)


def floor_b0(b0: float, b0_min: float) -> float:
    """``b0`` with its magnitude raised to at least ``b0_min``, sign kept (0 counts as positive)."""
    return math.copysign(max(abs(b0), b0_min), b0)


def _prbs_next(state: int) -> int:
    """Next state of the 7-bit maximal-length LFSR x^7 + x^6 + 1 (period 127)."""
    return ((state << 1) | (((state >> 6) ^ (state >> 5)) & 1)) & 0x7F


class Mrac(Controller):
    """The MRAC of one joint on subsystem model ``config.variant``.

    State: ``variant`` (the model in use), ``estimators`` (one :class:`Rls`
    per model; in scratch and inherit modes only the active one learns),
    ``history`` of all joints' positions and velocities, the regressors of
    the models that learn, the past modified velocity references, and the
    last finite command.

    Cost. :meth:`step` runs once per joint and sample in every experiment, so
    it computes only what the result needs, with as few numpy calls as give
    the same bits: only the learning models' regressors (in scratch and
    inherit modes the active one's; at a switch the new model's phi(k-1) is
    formed from the samples up to k-1, before sample k is pushed, which is
    what it was when every model's regressor was formed at every sample), kept
    in preallocated arrays; the scalar part of the law in Python floats; and
    ``np.errstate`` only when the data could overflow (see
    :attr:`.rls.Rls.moderate`). On the composite task this took a step from
    ~65 to ~12-14 us on the same machine, with bit-identical results.
    """

    name = "mrac"
    config_type = MracConfig
    diagnostics_type = MracDiagnostics

    def __init__(self, config, joints, n_joints, period):
        config.validate()
        super().__init__(config, joints, n_joints, period)
        self.models = {v: subsystem_model(v, self.joints[0], n_joints) for v in VARIANTS}
        # The estimators learn b_0 / b0_initial (order 1) from u b0_initial (a velocity change),
        # so that F(0) = f0 I weighs every parameter alike. Fixed for the controller's lifetime.
        self.b0_scale = config.b0_initial
        self._scales = {}
        for v, model in self.models.items():
            scale = np.ones(model.size)
            scale[B0] = self.b0_scale
            scale.flags.writeable = False
            self._scales[v] = scale
        self._joint = i = self.joints[0]
        self._velocity_index = (3 * n_joints + i, 4 * n_joints + i)   # y'_i(k), y'_i(k-1) in History.flat
        # phi_i(k) of each model, picked from History.flat (input slot 0).
        self._regressors = {v: regressor_getter(v, i, n_joints) for v in VARIANTS}

    # -- estimators ----------------------------------------------------------
    def _scale(self, v: int) -> np.ndarray:
        """Physical parameters = the estimator's parameters * scale (entrywise; read-only)."""
        return self._scales[v]

    def estimate(self, v: int) -> np.ndarray:
        """theta^ of model ``v`` in physical units: [b_0, a_1, ...] as in :mod:`.subsystem_models`."""
        return self.estimators[v].theta * self._scales[v]

    def set_estimate(self, v: int, theta) -> None:
        """Overwrite theta^ of model ``v`` (physical units), e.g. with known parameters."""
        self.estimators[v].state.theta = np.asarray(theta, dtype=float) / self._scales[v]

    def _new_estimator(self, v: int) -> Rls:
        c = self.config
        n = self.models[v].size
        theta = np.zeros(n)
        theta[B0], theta[A1] = c.b0_initial, c.a1_initial
        return Rls(n, theta / self._scales[v], c.initial_gain, c.forgetting, c.trace_ratio * n * c.initial_gain)

    def _inherited(self, old: int, new: int) -> Rls:
        """A fresh estimator of ``new`` whose b_0, a_1 and V (if both models have one) are ``old``'s (Sec. 6.3)."""
        src, dst = self.models[old], self.models[new]
        pairs = [(B0, B0), (A1, A1)]
        if src.constant is not None and dst.constant is not None:
            pairs.append((src.constant, dst.constant))
        est = self._new_estimator(new)
        theta = est.theta.copy()
        for a, b in pairs:
            theta[b] = self.estimators[old].state.theta[a]
        est.state.theta = theta
        return est

    def reset(self, obs) -> None:
        self.variant = self.config.variant
        self._pending = None
        self.history = History(self.n_joints, MODERATE)
        self.estimators = {v: self._new_estimator(v) for v in VARIANTS}
        # phi(k) of each model, rewritten in place at every step (input slot 0 filled at k+1),
        # and the models whose buffer holds phi(k-1) at the start of a step: those that
        # learnt at k-1 (the active one, or all three in parallel mode); None before sample 0.
        self._phi = {v: np.zeros(m.size) for v, m in self.models.items()}
        self._phi_known = {v: phi[1:] for v, phi in self._phi.items()}   # all but the input slot
        self._phi_fresh = None
        self.desired = (0.0, 0.0)       # y'_d(k), y'_d(k-1), for D(d^-1) y'_d(k+1)
        self.last_command = 0.0
        self._sent = 0.0                # u(k-1) as sent: the estimator's input when it is "commanded"
        self._prbs = 1 + self.joints[0] * 37  # a different phase of the sequence per joint

    def set_variant(self, v) -> None:
        """Use model ``v`` (1, 2 or 3) from the next :meth:`step` on."""
        self._pending = check_variant(v)

    def reconfigure(self, config) -> None:
        """New parameters (a config validated when it was built: ``params.build_config``): RLS
        settings apply at once, a new ``variant`` at the next step."""
        super().reconfigure(config)
        if not hasattr(self, "estimators"):
            return  # not started yet: reset() builds everything from the new config
        for est in self.estimators.values():
            est.forgetting = config.forgetting
            est.trace_max = config.trace_ratio * est.n * config.initial_gain
        if config.variant != self.variant:
            self.set_variant(config.variant)
        else:
            self._pending = None  # the latest config wins: back to the variant in use cancels a switch

    def _apply_switch(self) -> bool:
        new, self._pending = self._pending, None
        if new is None or new == self.variant:
            return False
        if self.config.switch_mode == "scratch":
            self.estimators[new] = self._new_estimator(new)
        elif self.config.switch_mode == "inherit":
            self.estimators[new] = self._inherited(self.variant, new)
        self.variant = new
        return True

    def _learn(self, learning, effort: float, y: float) -> float:
        """Update the estimators of ``learning`` with (phi(k-1), y'(k)); the active one's a-priori
        error. ``effort``: the one applied over the last interval, times ``b0_scale``.

        The caller holds ``np.errstate(over="ignore", invalid="ignore")`` (overflow is rejected
        by the estimator, not warned about) unless the estimators are ``moderate`` and phi(k-1)
        and y'(k) finite and below ``MODERATE``, so that nothing can overflow."""
        c = self.config
        project, b0_min, scale = c.b0_positive, c.b0_min, self.b0_scale
        phis, estimators = self._phi, self.estimators
        eps = 0.0
        for v in learning:
            phi = phis[v]
            phi[0] = effort
            est = estimators[v]
            e = est.update_unchecked(phi, y)
            if project:
                theta = est.state.theta
                if theta.item(B0) * scale < b0_min:
                    theta[B0] = b0_min / scale   # <= 1 / 1e-9: the estimator stays moderate
            if v == self.variant:
                eps = e
        return eps

    def _dither(self) -> float:
        self._prbs = _prbs_next(self._prbs)
        return self.config.learning_amplitude * (1.0 if self._prbs & 1 else -1.0)

    def step(self, obs) -> ControlOutput:
        # Scalars are Python floats and dot products ndarray.dot: the same IEEE operations as
        # the array expressions they replace, in far fewer calls into numpy. No floating-point
        # warning can arise from moderate data (the usual case), so np.errstate, which costs
        # more than a small array operation, is only entered for the others (a non-finite
        # observation, caught below; a diverging estimate, rejected by the estimator).
        c = self.config
        i = self._joint
        switched = self._pending is not None and self._apply_switch()
        variant = self.variant
        learning = VARIANTS if c.switch_mode == "parallel" else (variant,)
        history = self.history
        fresh = self._phi_fresh
        regressors, phis = self._regressors, self._phi
        if fresh is not None and fresh != learning:
            for v in learning:
                if v not in fresh:
                    # Just switched to v (or to parallel mode): phi_v(k-1) from the samples up to
                    # k-1, before sample k is pushed - the regressor every model had at k-1.
                    phis[v][...] = regressors[v](history.flat)
        history.push(obs.position, obs.velocity)
        flat = history.flat
        at, at_prev = self._velocity_index
        y, y_prev = flat[at], flat[at_prev]                                        # y'(k), y'(k-1)
        est = self.estimators[variant]
        if fresh is None:
            eps = 0.0
        else:
            sent = self._sent if c.estimator_input == "commanded" else float(obs.effort[i])
            effort = sent * self.b0_scale
            # phi(k-1) and y'(k) moderate (samples k .. k-3 clean), the estimators too.
            if (history.clean == 4 and -MODERATE < effort < MODERATE
                    and (est.moderate if len(learning) == 1
                         else all(self.estimators[v].moderate for v in learning))):
                eps = self._learn(learning, effort, y)
            else:
                with np.errstate(over="ignore", invalid="ignore"):
                    eps = self._learn(learning, effort, y)
        for v in learning:
            phis[v][...] = regressors[v](flat)                                      # phi(k), u(k) = 0
        self._phi_fresh = learning
        theta = est.state.theta          # b_0 / b0_initial, the rest in physical units
        if history.clean >= 3 and est.moderate:
            known = float(theta[1:].dot(self._phi_known[variant]))
        else:
            with np.errstate(over="ignore", invalid="ignore"):
                known = float(theta[1:].dot(self._phi_known[variant]))

        yd_next = float(obs.reference_next.velocity[i]) + c.position_gain * (
            float(obs.reference.position[i]) - flat[i])                             # (3.1)
        b0, a1 = theta.item(B0) * self.b0_scale, theta.item(A1)
        desired = self.desired
        target = yd_next + c.d1 * (desired[0] - y) + c.d2 * (desired[1] - y_prev)
        b0_min = c.b0_min
        floor = abs(b0)                      # floor_b0 inline: max(|b0|, b0_min), b0's sign
        u = (target - known) / math.copysign(b0_min if b0_min > floor else floor, b0)  # (3.15)
        if c.dither and obs.t < c.learning_time:
            u += self._dither()
        held = not math.isfinite(u)
        if held:
            u = self.last_command
        else:
            self.last_command = u
        limit = c.effort_limit
        self._sent = u if limit <= 0.0 or -limit <= u <= limit else math.copysign(limit, u)
        if math.isfinite(yd_next):
            self.desired = (yd_next, desired[0])
        # Rule 4's s_i(k): the part of the desired motion the local model a_1, b_0 does not explain.
        s = yd_next - a1 * y - b0 * u
        diagnostics = _RECORD(variant, a1, b0, eps, u, s if math.isfinite(s) else 0.0,
                              yd_next if math.isfinite(yd_next) else 0.0, held, switched)
        return control_output(np.array([u]), diagnostics)


@dataclass(frozen=True)
class Mrac1Config(MracConfig):
    variant: int = param(1, _VARIANT_HELP, 1, 3)


@dataclass(frozen=True)
class Mrac2Config(MracConfig):
    variant: int = param(2, _VARIANT_HELP, 1, 3)


@dataclass(frozen=True)
class Mrac3Config(MracConfig):
    variant: int = param(3, _VARIANT_HELP, 1, 3)


class Mrac1(Mrac):
    """``mrac`` starting on model 1 ("control 1")."""

    name = "mrac1"
    config_type = Mrac1Config
    params_file = "mrac"


class Mrac2(Mrac):
    """``mrac`` starting on model 2 ("control 2")."""

    name = "mrac2"
    config_type = Mrac2Config
    params_file = "mrac"


class Mrac3(Mrac):
    """``mrac`` starting on model 3 ("control 3")."""

    name = "mrac3"
    config_type = Mrac3Config
    params_file = "mrac"
