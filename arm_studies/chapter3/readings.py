"""The readings of the Chapter 3 comparison (Sec. 3.3-3.4.1, Figs. 3.5-3.10, Table 3.1): what the text fixes and
what it leaves to this project. The runs, the probes, the claims and the page take their settings from
:data:`LEDGER` only."""
from __future__ import annotations

from arm_studies.common.ledger import Ledger, assumed, derived, text

# MRAC parameters on the DC motor plant, where u is an armature voltage: the torque-plant values scaled by the
# motors' torque per volt at standstill (gain = N K_t / R_m = 5 N m/V, 10 N/V; docs/decisions.md, "DC motor
# model of the plant"): b0_initial = T gain / 5 kg m^2, b0_min = T gain / 20 kg m^2, the 2 N m dither as
# 0.4 V, the drive rating the amplifier's 40 V. The composite task reads it too.
MOTOR_MRAC = {"b0_initial": 0.01, "b0_min": 2.5e-3, "learning_amplitude": 0.4, "effort_limit": 40.0}

# The readings the claims are evaluated under, the text's first: (key, label, the readings it changes).
READINGS = (
    ("text", "text's reading: DC motors, estimators see the commanded input", {}),
    ("motor_applied", "DC motors, estimators see the applied input", {"estimator_input": "applied"}),
    ("torque_commanded", "torque-driven plant, commanded input", {"actuator": "torque"}),
    ("torque_applied", "torque-driven plant, applied input (the earlier implementation)",
     {"actuator": "torque", "estimator_input": "applied"}),
)

# The probes on the torque-driven plant with the commanded input: (key, label, MRAC overrides, sensor noise).
PROBES = (
    ("forgetting_0.90", "RLS forgetting factor lambda = 0.90", {"forgetting": 0.90}, 0.0),
    ("forgetting_0.95", "lambda = 0.95", {"forgetting": 0.95}, 0.0),
    ("forgetting_0.995", "lambda = 0.995", {"forgetting": 0.995}, 0.0),
    ("noise_0.1", "sensor noise 0.1 mrad / 0.1 mm (velocity 14 mrad/s), seed 0", {}, 1e-4),
    ("noise_1", "sensor noise 1 mrad / 1 mm (velocity 0.14 rad/s), seed 0", {}, 1e-3),
)

# The mechanism probe of claim (d), on the learning signal alone: a smaller F(0) (slower RLS) or noisy
# measurements should let the number of parameters show in the convergence time if it sets it.
WINDOW_PROBES = (
    ("gain_100", "F(0) = 100 I", {"initial_gain": 100.0}, 0.0),
    ("gain_1", "F(0) = 1 I", {"initial_gain": 1.0}, 0.0),
    ("noise_0.1", "sensor noise 0.1 mrad / 0.1 mm, seed 0", {}, 1e-4),
)

LEDGER = Ledger("chapter3", (
    text("scenarios", ("parabolic", "step", "effective_inertia", "coupling_inertia", "unknown_load", "power_failure"),
         "In the first experiment, the end effector is made to track a parabolic trajectory given in Fig. 3.5.a.",
         what="the motions of Sec. 3.3.2-3.3.6 (`stanford_arm_sim/scenarios/<name>.yaml`; the trajectories are "
         "assumed where the text gives only their plots)"),
    text("baseline", "computed_torque", "the inertia matrix of equation (2.14) is perturbed by 10%",
         what="the non-adaptive comparison of claim (a): computed torque with a 10 % inertia error"),
    text("adaptive", ("mrac1", "mrac2", "mrac3"), "the con trol section calculates the armature voltages by using "
         "either the computed torque control or the adaptive control techniques",
         what="the decentralized MRAC on subsystem models 1, 2, 3 (controls 1-3)"),
    assumed("controllers", ("computed_torque", "pid", "mrac1", "mrac2", "mrac3"),
            what="every controller run, each from its bundled parameter file (`nn_controllers/config/`; PID is "
            "the project's extra baseline)"),
    text("period", 0.01, "with a sampling rate -of T=O.01 sec.",
         what="control period T (s; the line is Chapter 4's, the same arm)"),
    text("integration_step", 0.0025, "a fourth order Runge-Kutta routine with an integration step size of 2.5 msec.",
         what="RK4 step of the plant (s)"),
    text("actuator", "dc_motor", "the con trol section calculates the armature voltages",
         alternatives=("torque",), what="what drives the joints: DC motors on armature voltages (2.32)-(2.33)"),
    assumed("estimator_input", "commanded", alternatives=("applied",),
            what="the input the MRAC estimators are told was applied (commanded: not told of a power failure)"),
    assumed("readings", READINGS, what="the readings run, each against the text's",
            shown="; ".join(label for _, label, _ in READINGS)),
    derived("motor_mrac", MOTOR_MRAC, "(2.32)-(2.33)", "the torque-plant MRAC values scaled by the motors' "
            "5 N m/V (docs/decisions.md)", what="MRAC parameters on the DC motor plant"),
    assumed("dither", {"learning_time": 0.1, "learning_amplitude": 2.0},
            what="the MRAC's PRBS command dither: its duration (s) and amplitude (N m on the torque plant; on "
            "the DC motor plant `motor_mrac`'s learning_amplitude)"),
    text("learning_signal", 0.2, "a learning signal is applied during the first 0.2 sec. to enable the adaptation "
         "algorithm to converge", what="the learning signal (s): the scenarios' preamble and the window of the "
         "convergence time"),
    text("smooth", ("parabolic", "step", "effective_inertia"), "Model 2 yields faster convergence and hence excels "
         "in high speed tracking of trajectories with relatively smooth acceleration profiles.",
         what="the motions of claim (b); step has an acceleration jump at 0.4 s and is evaluated here as stated"),
    text("discontinuous", ("coupling_inertia", "unknown_load", "power_failure"), "When power failures occur or "
         "there is a discontinuity in inertia terms, control 1 gives better performance.",
         what="the motions of claim (c)"),
    text("learning_order", ("mrac1", "mrac3", "mrac2"), "the learning time of control 1 is longer than that for "
         "control 3, followed by control 2.", what="claim (d): the claimed order, longest learning time first"),
    text("figures", {"parabolic": "3.5", "step": "3.6", "effective_inertia": "3.7", "coupling_inertia": "3.8",
                     "unknown_load": "3.10"}, "The position errors of Fig. 3.10 show that control 1 gives the best "
         "performance.", what="the text's error figure of each motion (Fig. 3.9 is the unknown load's inertia "
         "profiles; the text has no figure of a power failure in Sec. 3.3)"),
    assumed("margin", 0.0, what="claim (a): an adaptive control beats computed torque when its RMS end-effector "
            "error is lower by more than this (m)"),
    assumed("convergence_fraction", 0.1, what="claim (d): a joint has converged when its absolute a-priori "
            "prediction error stays at or below this share of its start-up peak to the end of the learning signal"),
    assumed("convergence_start", 5, what="claim (d): the samples whose peak absolute a-priori prediction "
            "error is the start-up peak (the first 50 ms)"),
    assumed("band", 1e-3, what="settling after events (the band metric, an alternative reading of (d)): the band "
            "on the end-effector error (m)"),
    assumed("learning_bands", (1e-3, 5e-4, 2e-4, 1e-4), what="probe: settling after events at finer bands (m)"),
    assumed("zoom", (0.05, 0.45), what="the magnified panel: from this long before an event to this long after "
            "it (s)"),
    assumed("learning_window", 0.4, what="the magnified panel of a motion without an event: the learning signal "
            "and the start of the motion (s)"),
    assumed("event_transient", 0.3, what="probe: the time after an event counted as its transient (s)"),
    assumed("alike", 1.5, what="the page calls the controls' errors over a power failure's transient alike when "
            "the largest is at most this times the smallest"),
    assumed("estimator_windows", ((0.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.4)),
            what="probe: the windows of the estimators' peak prediction error (s)"),
    assumed("probe_reading", "torque_commanded", what="the reading the forgetting and noise probes run on (the "
            "setting the sweep runner reproduces)"),
    assumed("probes", PROBES, what="probe: MRAC parameter and sensor-noise variations (all five controllers "
            "rerun under noise, the three controls otherwise)", shown="; ".join(p[1] for p in PROBES)),
    assumed("window_probes", WINDOW_PROBES, what="probe of claim (d) on the learning signal alone",
            shown="; ".join(p[1] for p in WINDOW_PROBES)),
    assumed("noise_seed", 0, what="the seed of the probes' sensor noise"),
))
