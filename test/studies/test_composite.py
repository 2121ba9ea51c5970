"""The composite experiment's helpers (arm_studies.composite): the dissertation's schedule and the verdicts."""
import numpy as np

from arm_studies import composite

T = 0.01


def test_composite_schedule_and_verdicts():
    changes = composite.schedule_changes(T)
    assert sorted({c.k for c in changes}) == [40, 258, 300]
    assert [c.values["variant"] for c in changes if c.joint == "joint_1"] == [1, 2, 1]
    t = np.arange(360) * T
    v = composite.schedule_variant(t)
    assert v[39] == 2 and v[40] == 1 and v[257] == 1 and v[258] == 2 and v[299] == 2 and v[300] == 1
    m = {label: {"status": "finished", "rms_ee_error": x, "rms_ee_error_after": y}
         for label, x, y in [("control 1 only", 4.0, 1.0), ("control 2 only", 4.5, 1.2),
                             ("rule-switched", 3.9, 1.1), ("classifier-switched", 4.2, 0.9),
                             ("dissertation's schedule", 3.0, 0.5)]}
    got = {(r["run"], r["window"]): r["beats_both"] for r in composite.verdicts(m)}
    assert got[("rule-switched", "whole run")] and not got[("rule-switched", "after 0.4 s")]
    assert not got[("classifier-switched", "whole run")] and got[("classifier-switched", "after 0.4 s")]
