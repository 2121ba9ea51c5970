"""The readings of the composite task (Sec. 3.5.4, Figs. 3.19-3.21): what the text fixes, and what it leaves
to this project. The runs, figures and page take their settings from :data:`LEDGER` only."""
from __future__ import annotations

from arm_studies.chapter3 import MOTOR_MRAC
from arm_studies.common.ledger import Ledger, assumed, text

# The rule-switched run under the text's reading and the alternatives the study runs, each against the fixed
# controls with the same estimator input: (label, the readings it changes from the text's).
RULE_READINGS = (
    ("text's reading: common selection, thresholds as fixed", {}),
    ("per-joint selection", {"selection": "per_joint"}),
    ("Rule 2 literal (any sign change of y''_d), common", {"rule_2": "literal"}),
    ("parameter rule on (its candidate thresholds), common", {"parameter_rule": True}),
    ("estimators see the applied input, common", {"estimator_input": "applied"}),
    ("estimators see the applied input, per joint", {"selection": "per_joint", "estimator_input": "applied"}),
    ("DC motor plant (voltages; MRAC as in the Chapter 3 report), common", {"actuator": "dc_motor"}),
    ("DC motor plant, estimators see the applied input, common", {"actuator": "dc_motor",
                                                                   "estimator_input": "applied"}),
)

LEDGER = Ledger("composite", (
    text("scenario", "composite", "Reference trajectories depicted in Fig. 3.19 for the first three joints of the "
         "Stanford manipulator were followed with mismatched ini tial positions.",
         what="the task: `stanford_arm_sim/scenarios/composite.yaml` (3.6 s; the trajectories themselves are "
         "assumed, the events are the text's)"),
    text("period", 0.01, "we used a sampling rate of 0.01 seconds",
         what="control period T (s; the line is Chapter 5's, the same arm)"),
    text("actuator", "torque", "input torques applied to the joints were set to zero for 4 sampling periods",
         alternatives=("dc_motor",), what="what drives the joints (the text's power failure zeroes torques)"),
    text("runs", (("control 1 only", "mrac1", None), ("control 2 only", "mrac2", None),
                  ("rule-switched", "mrac2", "rules"), ("classifier-switched", "mrac2", "classifier"),
                  ("dissertation's schedule", "mrac2", "schedule")),
         "the neural network switches control 2 during the period 0 :5 t < 0.4 sec.",
         what="the runs: each fixed control, and control 2 at the start switched by the rule base, the "
         "classifier and the text's timeline", shown="control 1 only; control 2 only; rule-switched, "
         "classifier-switched and the text's schedule, all starting on control 2"),
    text("fixed", ("control 1 only", "control 2 only"), "for both control 1 and control 2, which clearly "
         "establishes the efficiency of the neu ral network-based implementation",
         what="the fixed controls every switched run is compared with"),
    text("selection", "common", "all three joints were required to make the same selection of adaptive control "
         "algorithm at any given instant", alternatives=("per_joint",),
         what="the rule-switched run: one selection for all joints"),
    assumed("teacher_selection", "per_joint", alternatives=("common",),
            what="the rule base the classifier is trained on, shadowed by and timed against (the bundled file's); "
            "the classifier decides per joint"),
    assumed("weights", "rule_supervisor/config/classifier.json", what="the classifier: trained by "
            "`arm_train_classifier` (RLS, seed 0) on the training scenarios' per-joint rule-base runs"),
    assumed("thresholds", "rule_supervisor/config/supervisor.yaml", what="the rule base's thresholds: fixed by "
            "`arm_fix_thresholds` from the training scenarios alone (rerun and compared here)"),
    assumed("rule_2", "as fixed", alternatives=("literal",), what="Rule 2's acceleration-jump threshold "
            "(literal: any sign change of y''_d, `acc_jump` = 0)"),
    assumed("parameter_rule", False, alternatives=(True,), what="the rule on the model parameters (Table 3.1, "
            "discontinuities in model parameters); on: with the thresholds the procedure computed for it"),
    assumed("estimator_input", "commanded", alternatives=("applied",),
            what="the input the MRAC estimators are told was applied"),
    assumed("motor_mrac", MOTOR_MRAC, what="MRAC settings on the DC motor plant (as the Chapter 3 report)"),
    assumed("rule_readings", RULE_READINGS, what="the rule-switched run's readings that are run",
            shown="; ".join(label for label, _ in RULE_READINGS)),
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
    assumed("random", {"seeds": tuple(range(10)), "p1": 0.25, "dwell": 5}, what="the null model: control 1 "
            "with probability p1, redrawn every dwell (= m_1) samples"),
    assumed("classifier_probes", {**{f"rls seed {s}": {"seed": s} for s in (1, 2, 3, 4)},
                                  "backprop seed 0": {"algorithm": "backprop"}},
            what="classifiers trained by the default command at other seeds and with back-propagation",
            shown="RLS seeds 1-4; back-propagation seed 0"),
    assumed("timing_repeats", 30, what="repetitions of the decision-time replay (wall times; not in "
            "`metrics.json`)"),
    assumed("faster", 1.0, what="the classifier decides faster when its time per sample is below this "
            "fraction of the rule base's"),
))
