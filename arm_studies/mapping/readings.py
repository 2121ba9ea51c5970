"""The mapping study's readings (Sec. 3.5.3): what the text fixes, and what it leaves to this project."""
from __future__ import annotations

from arm_studies.common.ledger import Ledger, assumed, derived, text

LEDGER = Ledger("mapping", (
    text("nets", {"3-layer": (2, 6, 1), "4-layer": (2, 3, 3, 1)},
         "By selecting 6 hidden nodes in the 3-layered network and 3 hidden nodes in each hidden layer of the "
         "4-layered network", what="layer sizes (2 inputs, 1 output)", shown="(2, 6, 1) and (2, 3, 3, 1)"),
    text("same_start", True, "The same initial estimation of interconnection weights are assigned",
         what="RLS and back-propagation start from the same weights, per initialisation"),
    assumed("tasks", ("sine_product", "gaussian_bump"), what="the maps standing for (3.37) and (3.38), lost in "
            "the scan", shown="y = sin(pi x1) cos(pi x2 / 2); y = exp(-3 ((x1 - 0.2)^2 + (x2 + 0.1)^2))"),
    text("inputs", "uniform on [-1, 1]^2", "randomly distributed input signals are used for both the networks",
         what="training inputs (the interval is assumed)"),
    assumed("samples", 100, what="training inputs per task"),
    assumed("epochs", 200, what="passes over the training set, on-line, one sample at a time"),
    assumed("inits", 5, what="initialisations per net"),
    assumed("order", "shuffle", what="sample order: reshuffled each epoch, the same for every run of one "
            "initialisation"),
    assumed("seed", 0, what="seed of data, initial weights and sample order"),
    assumed("test_grid", 21, what="test points per axis of the grid on [-1, 1]^2"),
    assumed("rls_lam", (0.95, 0.98, 0.99, 1.0), what="RLS forgetting factor grid (3.34)-(3.36)"),
    assumed("rls_p0", 100.0, what="RLS P(0) = p0 I"),
    derived("rls_trace_max", "trace(P(0))", "(3.35)", "the trace of P is scaled back to trace(P(0)) whenever an "
            "update exceeds it (forgetting with lam < 1 inflates the unexcited directions without limit)",
            what="bound on P"),
    assumed("backprop_lr", (0.03, 0.1, 0.3, 1.0), what="back-propagation step mu grid (3.23)"),
    assumed("selection", "lowest median final training MSE",
            what="which setting of each grid is reported, per task and net"),
    assumed("thresholds", {"coarse": 0.10, "fine": 0.02},
            what="MSE thresholds, fractions of the target's variance (R^2 >= 0.90, 0.98)"),
    assumed("early_epochs", (1, 10), what="epochs after which the early MSE is compared"),
    assumed("statistic", "median over the initialisations", what="what the claims compare"),
))
