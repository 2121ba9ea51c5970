"""The readings of the Chapter 4 study (Sec. 4.3-4.4, Examples 4.1-4.5, Figs. 4.3-4.16): every value
the runs, the probes and the claims use, with its source (the OCR of these pages is damaged)."""
from __future__ import annotations

import math

from arm_studies.common.ledger import Ledger, assumed, derived, text

MSE_DEFINITIONS = ("frozen", "a-priori")

LEDGER = Ledger("chapter4", (
    # -- Examples 4.1 and 4.4: the inputs
    text("r_k", "pi k/4", "and rk = 4~ k, k = 1,2, ... ,400", alternatives=("pi k/100", "k/100"),
         what="r_k of the inputs of Examples 4.1, 4.3, 4.4. \"4~\" is a damaged stacked fraction (the OCR "
         "prints \"~\" for fractions and symbols it cannot read); pi k/4 is the one reading that keeps the printed "
         "4. Against it: the text says the input excites \"a large range of frequencies\", but under pi k/4 "
         "4.1 r_k is above the Nyquist frequency, and Example 4.4's sin(20 r_k) vanishes at every sample, "
         "cos^3(4 r_k) is (-1)^k and the input repeats every 16 samples with 10 values (the table of the "
         "readings below). Declared before the alternatives were run"),
    text("input_form_41", "product", "- cos(1.2rk) sine 4.1rk)]", alternatives=("six terms",),
         what="Example 4.1's last term: no operator is printed between cos(1.2 r_k) and sin(4.1 r_k), which "
         "reads as one product; the line break may have lost a minus (Example 4.4's input is six additive "
         "terms): - cos(1.2 r_k) - sin(4.1 r_k)"),
    assumed("start_states", (0.0, 1e-6), what="the dynamical nets' first relaxation start u(0) on every node "
            "(0: the networks' default; from 0 with W = I the first equilibrium is the unstable u = 0, refused); "
            "the second runs as a sensitivity"),
    text("samples", 400, "k = 1,2, ... ,400", what="samples of the Example 4.1, 4.3 and 4.4 records"),
    text("gains_41", (0.5, 0.8), "+ O.Su(k) (4.14)", what="(4.14)'s input gain (\"O.S\": 0.5 or 0.8): both "
         "are run, every 4.1 / 4.3 claim is evaluated on both"),
    # -- Example 4.1: the nets
    text("nodes_41", 2, "The dynamical neural network used had 2 hidden nodes", what="hidden nodes of both nets"),
    text("sigmoid_gain", 20 * math.pi, "9i(Ui) = 2171' tan-l(207rUi)", shown="20 pi",
         what="g(u) = (2/pi) atan(20 pi u): the dynamical network's default"),
    text("dyn_init", {"W": "I", "B": "I", "c": 0.1}, "W(O) = B(O) = I and h(O) = [0.1 O.l]T",
         what="initial weights of every dynamical net (B = I on the first inputs)"),
    text("dyn_mu_41", (0.5, 0.5, 0.0), "J1.1 = J1.2 = 0.5 and J1.a = O", what="LMS steps mu_1, mu_2, mu_3"),
    text("psi_fixed_41", 1.0, "for a fixed .(fo = 1.0", what="psi^ of Example 4.1 (not learned)"),
    text("passes_41", {"dynamic": 85, "static": 200}, "The learning curve for 85 cycles ... After presenting the "
         "same input pattern 200 times", what="passes over the record"),
    text("static_init", "uniform in [0, 1]", "the initial values of the interconnection weights were assigned "
         "randomly in the range of [0,1]", what="initial weights and biases of every static MLP"),
    assumed("static_seeds", (0, 1), what="seeds of the static nets' initial weights (NN_phi, NN_psi)"),
    text("static_mu_41", 0.17, "only reduced to 3 X lO-a with J1. = 0.17", what="back-propagation step"),
    text("mse_target_41", 1e-4, "(less than 10-4 ) in the second cycle itself", what="(4.1a): MSE below this "
         "by pass 2"),
    text("static_mse_41", 3e-3, "the mean squared error was only reduced to 3 X lO-a", what="(4.1b): the static "
         "MSE after 200 passes"),
    assumed("about", 3.0, what="\"about x\": within this factor of x"),
    assumed("mse_definitions", MSE_DEFINITIONS, what="the two readings of \"after processing the 400 data "
            "points the mean squared error was computed\": frozen after the pass, a-priori during it"),
    assumed("delays_41", {"phi": (1,), "psi": (0,)}, what="regressors y(k), y(k-1) of NN_phi ((4.21)'s "
            "convention: m past inputs for m_u = m), as B(0) = I (2 x 2) needs"),
    # -- Example 4.4
    text("nodes_44", {"dynamic": (2, 3), "static": (3, 3)}, "the number of hidden nodes in N N if> = 2 and the "
         "number of hidden nodes in N N\", = 3", what="hidden nodes of NN_phi, NN_psi"),
    text("delays_44", 2, "mI = m2 = 2", what="m_1 = m_2: regressors y(k), y(k-1), y(k-2)"),
    text("dyn_mu_44", (0.1, 0.1, 0.0), "P,I = P,2 = 0.1 and P,a = 0 in the dynamic network case",
         what="LMS steps of Example 4.4"),
    text("static_mu_44", 0.01, "step size parameter p, = 0.01 in the static network case",
         what="back-propagation step of Example 4.4"),
    text("claimed_settle", {"dynamic": 14, "static": 55}, "The weights were stabilized after 55 cycles ... and "
         "after 14 cycles", what="(4.4b): the passes the text states"),
    assumed("passes_44", 200, what="cap of the weight-settling runs"),
    assumed("settle_threshold", 1e-3, what="\"stabilized\": the relative weight change per pass stays below "
            "this up to the cap"),
    assumed("settle_probes", (1e-2, 1e-4), what="other settling thresholds shown"),
    assumed("settle_factor", 2.0, what="\"near the claimed count\": within this factor"),
    assumed("settle_thresholds", (1e-2, 3e-3, 1e-3, 3e-4, 1e-4), what="the thresholds of the settled-pass "
            "sensitivity table"),
    assumed("settle_caps", (50, 100, 200), what="the caps of the settled-pass sensitivity table (the look "
            "ends at the cap)"),
    assumed("converged", {"window": 20, "tol": 1e-3, "cap": 500}, what="upper bound of a learned row: the "
            "net trained until its training (a-priori) error stops falling: its lowest value has not fallen by a "
            "relative tol over window passes (or cap passes)", shown="window = 20 passes, tol = 0.001, cap = 500"),
    # -- Examples 4.2 and 4.5: the continuous plant
    text("period", 0.01, "with a sampling rate -of T=O.01 sec", what="T (s); RK4 at the same step"),
    text("samples_42", 800, "the Yd(k) set points are obtained by sampling the Yd(t) function at 800 points",
         what="samples of the 8 s records and runs"),
    text("plant_417", "y'' = -5 y' - 4 cos y + 2 sin(8 y^2) + (1 + abs(y)) u",
         "yet) = -5y(t) - 4cos(y(t)) + 2sin(8y2(t)) + 1 + 1y(t) u(t) (4.17)",
         what="the reading of (4.17): the bars of abs(y) read as 1s"),
    assumed("pd_42", (25.0, 10.0), what="the PD loop u = 25 (r - y) - 10 y' the record is taken in (the "
            "input of Example 4.2 is lost; the plant runs away in open loop)"),
    assumed("reference_42", (0.5, 1.3, 3.1, 7.3), what="frequencies of the PD loop's reference "
            "0.25 sum sin(w t)"),
    text("nodes_42", {"dynamic": (2, 2), "static": (4, 3)}, "The static NNq, network has 4 hidden nodes and the "
         "N N\", has 3 hidden nodes. The dynamic network with N Nq, having 2 hidden nodes and N N\", having 2",
         what="hidden nodes of NN_phi, NN_psi"),
    text("delays_42", (2, 1, 0), "mq,o = 2, mq,I = 1, muq, = 0", what="m_phi0, m_phi1, m_uphi (and psi's)"),
    derived("psi_scale_42", "T^2/2", "(4.16)", "over one period u acts through about g T^2 / 2",
            what="psi^ = (T^2/2) NN_psi"),
    assumed("psi_floor_42", 0.05, what="psi floor of the continuous plant, in units of T^2/2"),
    text("evaluable_42", False, "where WI = 18° 7f. Both the static and dynamic neural networks used to identify",
         alternatives=(True,), what="whether (4.2) can be judged as stated: Example 4.2's input is lost (this "
         "line is all that is left of it) and no step size is given; True judges it on the assumed input and "
         "steps, over the step-size readings of the probes"),
    assumed("passes_42", 20, what="passes over the Example 4.2 record"),
    assumed("steps_42", "Example 4.1's", what="the step sizes the text does not give (Examples 4.2, 4.3, 4.5)"),
    text("omegas_45", (math.pi / 4, math.pi / 2), "where WI = i7l\" and W2 = i7l\"", shown="pi/4, pi/2",
         what="Example 4.5's frequencies"),
    assumed("u_limit_45", 100.0, what="actuator limit of the continuous plant in closed loop"),
    assumed("saturated_share_45", 0.5, what="(4.5) compares identifiers only if neither controller sits at "
            "the command limit in more than this share of the samples (else: not evaluable as stated)"),
    # -- Example 4.3
    text("reference_43", {"u1": "0.25 sin(0.5 r_k) + 0.3 cos(1.1 r_k)",
                          "u2": "0.3 sin(0.4 r_k) + 0.2 cos(1.2 r_k) (reading)"},
         "u(k) = !lI(k) = 0.25sin(0.5rk) + 0.3 cOS(1.1rk) and", what="the reference inputs: the second is lost, "
         "read as the frequencies of the identification input", shown="u1: 0.25 sin(0.5 r_k) + 0.3 cos(1.1 r_k); "
         "u2 (assumed): 0.3 sin(0.4 r_k) + 0.2 cos(1.2 r_k)"),
    assumed("mismatch_43", 0.5, what="initial plant output (the reference starts at 0)"),
    assumed("psi_floor_43", 1e-3, what="psi floor of (4.20) on (4.14)"),
    assumed("settle_skip", 10, what="samples left out of the \"after the transient\" RMS"),
    # -- probes (they explain verdicts, never change one)
    assumed("probes_41", (("psi fixed at the true gain", {"psi_true": True}),
                          ("output c^T g(u*) (the (4.6) reading)", {"dyn_kw": {"output": "sigmoid"}}),
                          ("saturated hidden error (lambda = c)", {"dyn_kw": {"hidden_error": "saturated"}}),
                          ("sigmoid gain 1 (not 20 pi)", {"dyn_kw": {"gain": 1.0}}),
                          ("mu_1 = mu_2 = 0.05", {"dyn_mu": (0.05, 0.05, 0.0)}),
                          ("psi true, mu_1 = mu_2 = 0.05", {"psi_true": True, "dyn_mu": (0.05, 0.05, 0.0)})),
            what="probes of Example 4.1's dynamic net", shown="psi true; c^T g(u*) output; lambda = c; sigmoid "
            "gain 1; mu = 0.05; psi true and mu = 0.05"),
    assumed("probe_seeds_41", (1, 2, 3, 4), what="other initial weights of the static net (probe)"),
    assumed("probes_42", (("dynamic mu_1 = mu_2 = 0.05", (0.05, 0.05, 0.0)),
                          ("dynamic mu_3 = 0.5 (B learns, y' reaches the nodes)", (0.5, 0.5, 0.5)),
                          ("dynamic mu_1 = mu_2 = mu_3 = 0.05", (0.05, 0.05, 0.05))),
            what="step-size probes of Example 4.2", shown="(0.05, 0.05, 0); (0.5, 0.5, 0.5); (0.05, 0.05, 0.05)"),
    assumed("probes_44", (("dynamic mu = 0.01", {"dyn_mu": (0.01, 0.01, 0.0), "which": ("dynamic",)}),
                          ("static mu = 0.1", {"static_lr": 0.1, "which": ("static",)})),
            what="step-size probes of Example 4.4", shown="dynamic mu = 0.01; static mu = 0.1"),
))
