"""The readings of the composite task (Sec. 3.5.4, Figs. 3.19-3.21): what the text fixes, and what it leaves
to this project. The runs, figures and page take their settings from :data:`LEDGER` only."""
from __future__ import annotations

from arm_studies.common.ledger import Ledger, assumed, text
from nn_controllers.mrac import DC_MOTOR_SETTINGS

# The rule-switched run under the text's reading and the alternatives the study runs, each against the fixed
# controls and random switching with the same plant and MRAC settings: (label, the readings it changes).
RULE_READINGS = (
    ("text's reading: common selection, Rule 2 on any acceleration jump, DC motors, no dither", {}),
    ("per-joint selection", {"selection": "per_joint"}),
    ("Rule 2 as the scan's sign change (of at least acc_jump), common", {"rule_2": "sign_change"}),
    ("Rule 2 literal (any sign change of y''_d), common", {"rule_2": "literal"}),
    ("parameter rule on (its candidate thresholds), common", {"parameter_rule": True}),
    ("estimators see the applied input, common", {"estimator_input": "applied"}),
    ("MRAC command dither on (0.1 s PRBS), common", {"dither": True}),
    ("torque-driven plant, common", {"actuator": "torque"}),
    ("torque-driven plant, estimators see the applied input, common", {"actuator": "torque",
                                                                        "estimator_input": "applied"}),
)
# The classifier-switched run (the headline) under the text's reading and the alternatives.
CLASSIFIER_READINGS = (
    ("text's reading: common selection, DC motors, no dither", {}),
    ("per-joint selection", {"classifier_selection": "per_joint"}),
    ("estimators see the applied input, common", {"estimator_input": "applied"}),
    ("MRAC command dither on (0.1 s PRBS), common", {"dither": True}),
    ("torque-driven plant, common", {"actuator": "torque"}),
)

LEDGER = Ledger("composite", (
    text("scenario", "composite", "Reference trajectories depicted in Fig. 3.19 for the first three joints of the "
         "Stanford manipulator were followed with mismatched ini tial positions.",
         what="the task: `stanford_arm_sim/scenarios/composite.yaml` (3.6 s; the trajectories themselves are "
         "assumed, the events are the text's)"),
    text("period", 0.01, "we used a sampling rate of 0.01 seconds",
         what="control period T (s; the line is Chapter 5's, the same arm)"),
    text("actuator", "dc_motor", "trol section calculates the armature voltages by using either the computed torque",
         alternatives=("torque",), what="what drives the joints: the DC motors of (2.32)-(2.33) (armature "
         "voltages, as the Chapter 3 report, the thresholds and the classifier's teacher runs; Sec. 3.3.1, OCR "
         "line 3050), or torques (the alternative)"),
    text("dither", False, "a learning signal is applied during the first 0.2 sec. to enable the",
         alternatives=(True,), what="the MRAC command dither (`dither` of `nn_controllers/mrac.py`): off, the "
         "text's only learning signal is the reference's 0.2 s preamble (OCR line 3145); on: 0.1 s of PRBS"),
    text("runs", (("control 1 only", "mrac1", None), ("control 2 only", "mrac2", None),
                  ("classifier-switched", "mrac2", "classifier"), ("rule-switched", "mrac2", "rules"),
                  ("dissertation's schedule", "mrac2", "schedule")),
         "the neural network switches control 2 during the period 0 :5 t < 0.4 sec.",
         what="the runs: each fixed control, and control 2 at the start switched by the classifier (the "
         "headline: the run of Figs. 3.20-3.21), the rule base and the text's timeline",
         shown="control 1 only; control 2 only; classifier-switched, rule-switched and the text's schedule, "
         "all starting on control 2"),
    text("fixed", ("control 1 only", "control 2 only"), "for both control 1 and control 2, which clearly "
         "establishes the efficiency of the neu ral network-based implementation",
         what="the fixed controls every switched run is compared with"),
    text("selection", "common", "all three joints were required to make the same selection of adaptive control "
         "algorithm at any given instant", alternatives=("per_joint",),
         what="the rule-switched run: one selection for all joints"),
    text("classifier_selection", "common", "all three joints were required to make the same selection of "
         "adaptive control algorithm at any given instant", alternatives=("per_joint",),
         what="the classifier-switched run (the headline, Figs. 3.20-3.21): one selection for all joints "
         "(control 1 if any joint's net asks for it)"),
    assumed("teacher_selection", "per_joint", alternatives=("common",),
            what="the rule base the classifier is trained on, shadowed by and timed against (the bundled file's)"),
    assumed("weights", "rule_supervisor/config/classifier.json", what="the classifier: trained by "
            "`arm_train_classifier` (RLS, seed 0) on the training scenarios' per-joint rule-base runs, DC motors"),
    assumed("thresholds", "rule_supervisor/config/supervisor.yaml", what="the rule base's thresholds: fixed by "
            "`arm_fix_thresholds` from the training scenarios alone on the DC motor plant (rerun and compared here)"),
    text("rule_2", "jump", "Rule 2 is fired when there is a discontinuity in acceleration.",
         alternatives=("sign_change", "literal"), what="Rule 2: any jump of y''_d of at least `acc_jump` (the "
         "prose); sign_change: the scan's formula, a sign change of at least `acc_jump`; literal: any sign change "
         "(`acc_jump` = 0)"),
    assumed("parameter_rule", False, alternatives=(True,), what="the rule on the model parameters (Table 3.1, "
            "discontinuities in model parameters); on: with the thresholds the procedure computed for it"),
    assumed("estimator_input", "commanded", alternatives=("applied",),
            what="the input the MRAC estimators are told was applied"),
    assumed("motor_mrac", DC_MOTOR_SETTINGS, what="MRAC settings on the DC motor plant "
            "(`nn_controllers.mrac.DC_MOTOR_SETTINGS`, as the Chapter 3 report)"),
    assumed("rule_readings", RULE_READINGS, what="the rule-switched run's readings that are run",
            shown="; ".join(label for label, _ in RULE_READINGS)),
    assumed("classifier_readings", CLASSIFIER_READINGS, what="the classifier-switched run's readings that are run",
            shown="; ".join(label for label, _ in CLASSIFIER_READINGS)),
    text("schedule", ((0.0, 2), (0.4, 1), (2.58, 2), (3.0, 1)),
         "The control is switched from control 1 to control 2 at t = 2.58 sec.",
         what="the text's timeline, (from t, control), all joints together (0.4 s and 3.0 s from the lines "
         "around it)"),
    text("after", 0.4, "the neural network switches control 2 during the period 0 :5 t < 0.4 sec.",
         what="the second window starts (s): the mismatched start is worked off by then"),
    assumed("margin", 0.0, what="a switched run beats a fixed control when its RMS end-effector error is lower "
            "by more than this (m)"),
    assumed("band", 1e-3, what="learning-time band (m): first instant after which the error stays inside "
            "(as the Chapter 3 report)"),
    text("zoom", (0.2, 3.6), "to a magnified scale for the period t > 0.2 sec. in Fig. 3.20.b",
         what="the magnified panel (s)"),
    assumed("peak_window", 0.15, what="s after the last failed sample left out of the magnified panel's scale"),
    text("failure_window", (3.0, 3.3), "At t = 3.0 sec. a power failure takes place.",
         what="the power failure and its transient (s; the 0.3 s is assumed)"),
    assumed("failure_switch", 6, what="samples from the failure in which a variant change counts as a switch at "
            "the failure"),
    assumed("memory_rules", ("rule 1", "rule 2", "rule 3", "load", "parameters"),
            what="the rules whose decisions depend on the past (Rule 1, the windows)"),
    assumed("state_kappa_goal", 0.6, what="Cohen's kappa goal of the state classifier on the held-out "
            "scenarios (issue 10)"),
    assumed("mimic_kappa", 0.6, what="\"closely mimics\": the classifier's agreement with the rule base on the "
            "held-out scenarios (teacher forced) beats always answering control 2 and Cohen's kappa reaches this "
            "(0.6: substantial agreement); beating the baseline with a lower kappa is partly"),
    assumed("random", {"seeds": tuple(range(10)), "p1": 0.25, "dwell": 5}, what="the null model, in the verdict: "
            "control 1 with probability p1, redrawn every dwell (= m_1) samples; a switched run must beat the "
            "median of its runs as well as both fixed controls"),
    assumed("classifier_probes", {**{f"rls seed {s}": {"seed": s} for s in (1, 2, 3, 4)},
                                  "backprop seed 0": {"algorithm": "backprop"}},
            what="classifiers trained by the default command at other seeds and with back-propagation",
            shown="RLS seeds 1-4; back-propagation seed 0"),
    assumed("timing_repeats", 30, what="repetitions of the decision-time replay (wall times; not in "
            "`metrics.json`)"),
    assumed("faster", 1.0, what="the classifier decides faster when its time per sample is below this "
            "fraction of the rule base's"),
))
