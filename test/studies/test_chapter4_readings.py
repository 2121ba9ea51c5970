"""arm_studies/chapter4 (inputs.py, sensitivity.py): the r_k readings and Example 4.1's input forms, the MSE
baselines, the settled pass over thresholds and caps."""
import math

import numpy as np
import pytest

from arm_studies.chapter4 import inputs, runs, sensitivity



def test_the_page_reading_is_the_texts_formula():
    """Under pi k / 4 and the product form the inputs are the OCR's formulas written out, bit for bit."""
    r = np.pi * np.arange(1, 401) / 4.0
    u41 = 0.1 * (np.sin(0.03 * np.pi * r) - np.cos(0.4 * r) + np.sin(0.5 * r) ** 2 - np.cos(0.8 * r) ** 3
                 - np.cos(1.2 * r) * np.sin(4.1 * r))
    u44 = 0.2 * (np.sin(0.5 * r) + np.cos(2 * r) + np.sin(3 * r) ** 2 + np.cos(4 * r) ** 3 + np.cos(5 * r)
                 + np.sin(20 * r))
    assert np.array_equal(inputs.input_41("pi k/4", "product"), u41)
    assert np.array_equal(inputs.input_44("pi k/4"), u44)


def test_six_terms_differ_from_the_product_only_in_the_last_term():
    r = inputs.r_k(np.arange(1, 401), "pi k/100")
    diff = inputs.input_41("pi k/100", "six terms") - inputs.input_41("pi k/100", "product")
    expected = 0.1 * (np.cos(1.2 * r) * np.sin(4.1 * r) - np.cos(1.2 * r) - np.sin(4.1 * r))
    np.testing.assert_allclose(diff, expected, atol=1e-15)


def test_evidence_of_the_pi_k_over_4_reading():
    """Under pi k / 4, sin(20 r_k) = sin(5 pi k) vanishes, cos^3(4 r_k) = (-1)^k, and the input repeats every
    16 samples; 4.1 r_k is above the Nyquist frequency (4.1 pi / 4 > pi)."""
    e44 = inputs.input_evidence("4.4", "pi k/4")
    assert e44["vanishing"] == ["sin(20 r)"] and e44["period"] == 16 and e44["distinct_values"] <= 16
    assert "sin(20 r)" in e44["above_nyquist"]
    e41 = inputs.input_evidence("4.1", "pi k/4", "six terms")
    assert "sin(4.1 r)" in e41["above_nyquist"]
    for reading in ("pi k/100", "k/100"):
        for ex in ("4.1", "4.4"):
            e = inputs.input_evidence(ex, reading)
            assert e["above_nyquist"] == [] and e["vanishing"] == [] and e["period"] is None, (ex, reading)
            assert e["distinct_values"] > 300      # (pi k / 100 spans one period of 4.4's input: symmetric values)


def test_bad_readings_are_refused():
    with pytest.raises(ValueError, match="reading"):
        inputs.input_41("pi k/8")
    with pytest.raises(ValueError, match="form"):
        inputs.input_41("pi k/4", "sum")
    with pytest.raises(ValueError, match="example"):
        inputs.input_evidence("4.2", "pi k/4")


def test_baselines_on_a_record_the_linear_model_fits_exactly():
    """y(k+1) = 0.5 y(k) - 0.2 y(k-1) + 0.1 + u(k): least squares (psi fixed at 1) leaves 0 in both readings,
    the repeat-last predictor does not."""
    rng = np.random.default_rng(0)
    u = rng.uniform(-0.1, 0.1, 300)
    y = np.zeros(300)
    for k in range(299):
        y[k + 1] = 0.5 * y[k] - 0.2 * (y[k - 1] if k else 0.0) + 0.1 + u[k]
    b = sensitivity.baselines(y, u, 1, psi_fixed=1.0, passes=2)
    assert b["least_squares"]["frozen"] < 1e-25
    assert b["least_squares"]["a-priori"][1] < 1e-12 < b["least_squares"]["a-priori"][0]
    ks = np.arange(1, 299)
    assert b["repeat_last"] == pytest.approx(np.mean((y[ks + 1] - y[ks]) ** 2)) and b["repeat_last"] > 1e-4
    assert b["n_parameters"] == 3
    assert sensitivity.baselines(y, u, 2, passes=1)["n_parameters"] == 8     # phi and psi affine in 3 regressors


def test_run_41_under_the_page_reading_is_the_pages_run():
    """The dynamic net of Example 4.1 run by the readings module equals the page's, pass by pass."""
    page = runs.example_41(0.8, {"dynamic": 2}, static=False)
    mine = sensitivity.run_41(0.8, "pi k/4", "product", passes=2)
    assert mine["frozen"] == page["dynamic"]["frozen"] and mine["a-priori"] == page["dynamic"]["a-priori"]
    assert mine["solver"]["solves"] == page["dynamic_solver"]["phi"]["solves"]


def test_start_state_and_reading_are_used():
    a = sensitivity.run_41(0.8, "pi k/100", "six terms", passes=1, u0=0.0)
    b = sensitivity.run_41(0.8, "pi k/100", "six terms", passes=1, u0=1e-6)
    c = sensitivity.run_41(0.8, "k/100", "six terms", passes=1, u0=0.0)
    # From u = 0 the first sample's equilibrium is u = 0 itself, unstable (W = I): refused and recorded;
    # 1e-6 away the nodes relax to stable equilibria.
    assert a["solver"]["failures"] == 1 and b["solver"]["failures"] == 0
    assert a["frozen"] != b["frozen"]
    assert a["baselines"] == b["baselines"] and a["baselines"] != c["baselines"]
    assert all(math.isfinite(x) for x in a["frozen"] + a["a-priori"])


def test_settled_table_ends_the_look_at_each_cap():
    changes = [1e-1] * 10 + [5e-4] * 10 + [2e-3] + [5e-4] * 9       # above 1e-3 once at pass 21
    t = sensitivity.settled_table(changes, thresholds=(1e-3, 1e-2), caps=(20, 30))
    assert t[20] == {1e-3: 11, 1e-2: 11}
    assert t[30] == {1e-3: 22, 1e-2: 11}
    assert sensitivity.settled_table([2e-3] * 5, thresholds=(1e-3,), caps=(5,))[5][1e-3] is None
    with pytest.raises(ValueError, match="cap"):
        sensitivity.settled_table(changes, caps=(40,))


def test_run_44_reports_settling_per_threshold_and_cap_and_the_solver():
    r = sensitivity.run_44("dynamic", "pi k/4", passes=4, thresholds=(1e-2, 1e-3), caps=(2, 4))
    assert set(r["settled"]) == {2, 4} and len(r["changes"]) == 4 and len(r["mse"]) == 5
    assert r["solver"]["psi"]["solves"] > 0 and set(r["baselines"]) >= {"repeat_last", "least_squares"}
    page = runs.example_44({"passes": 4, "which": ["dynamic"]})
    assert r["changes"] == page["dynamic"]["changes"] and r["mse"] == page["dynamic"]["mse"]
