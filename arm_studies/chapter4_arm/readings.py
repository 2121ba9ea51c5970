"""The readings of the Chapter 4 arm study (Sec. 4.5, Tables 4.1-4.2, Fig. 4.19)."""
from __future__ import annotations

from arm_studies.common.ledger import Ledger, assumed, text

LEDGER = Ledger("chapter4_arm", (
    text("period", 0.01, "we used a sampling rate of 0.01 seconds", what="control period T (s; the line is "
         "Chapter 5's, the same arm)"),
    text("after", 0.2, "After the first 0.2 seconds of the 2.4 second trajectory, the joint outputs closely "
         "follow the required patterns", what="the claim's window starts (s)"),
    text("main", "dnn_mismatch", "The Stanford arm is required to follow the reference trajectories of Fig. 4.19 "
         "with an initial mismatch", what="the claim's scenario (the training reference, mismatched start; the "
         "size of the mismatch is assumed)"),
    assumed("motions", ("parabolic", "step", "effective_inertia", "coupling_inertia", "unknown_load",
                        "power_failure"), what="the Chapter 3 motions also run"),
    assumed("controllers", {"dnn": ("dnn", {}), "dnn static": ("dnn", {"network": "static"}),
                            "mrac1": ("mrac1", {}), "mrac2": ("mrac2", {}),
                            "computed_torque": ("computed_torque", {})},
            what="the controllers compared on the same runs", shown="dnn, dnn static, mrac1, mrac2, computed_torque"),
    assumed("weights", "nn_controllers/config/dnn_weights.json",
            what="the networks: trained off line on `dnn_training` with a +-5 N m dither"),
    assumed("online_learning", False, what="on-line learning during control (probes below turn it on)"),
    assumed("probes", {
        "dnn + on-line LMS, plain": ("dnn", {"online_learning": True, "normalized_lms": False}),
        "dnn + on-line LMS, normalized": ("dnn", {"online_learning": True}),
        "dnn + on-line LMS, normalized, mu = 0.05": ("dnn", {"online_learning": True, "mu1": 0.05, "mu2": 0.05,
                                                           "mu3": 0.05}),
        "dnn static + on-line backprop, normalized": ("dnn", {"network": "static", "online_learning": True}),
    }, what="on-line learning probes on the claim's scenario", shown="plain LMS; normalized LMS; normalized, "
       "mu = 0.05; static nets with back-propagation"),
    assumed("nudge", 1e-9, what="start moved by this on every joint (rad, m) for the sensitivity probe"),
    assumed("sensitive", ("dnn", "dnn static", "mrac2"), what="controllers of the sensitivity probe"),
    text("space", "joint", "the joint outputs closely follow the required patterns", alternatives=("end-effector",),
         what="where \"closely follow\" is judged: each joint's error against its own initial mismatch (the text's "
         "\"joint outputs\", OCR lines 5219-5221 of the seed), or the end-effector error against the end-effector "
         "mismatch (the alternative)"),
    assumed("closely", {"max_fraction": 0.10, "rms_fraction": 0.02},
            alternatives=({"max_fraction": 0.05, "rms_fraction": 0.01}, {"max_fraction": 0.20, "rms_fraction": 0.05}),
            what="\"closely follow\": after 0.2 s the maximum and the RMS error at most these fractions of the "
            "initial mismatch (per joint, or of the end effector: `space`), and no saturated sample"),
    assumed("saturated", 0.999, what="a sample is saturated at this fraction of the effort limit"),
))
