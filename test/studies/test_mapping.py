"""The Sec. 3.3 mapping demonstration (arm_studies.mapping), on a tiny budget."""
import pytest

from arm_studies import mapping as mapping_demo


@pytest.mark.slow
def test_mapping_demo_smoke(tmp_path):
    summary = mapping_demo.run(tmp_path, samples=12, epochs=2, inits=1, jobs=1, quiet=True)
    assert {p.name for p in tmp_path.iterdir()} == {"mapping_sine_product.png", "mapping_gaussian_bump.png",
                                                     "summary.json", "table.md", "README.md"}
    assert summary["nets"]["3-layer"]["weights"] == summary["nets"]["4-layer"]["weights"] == 25
    for entry in summary["tasks"].values():
        assert set(entry["runs"]) == {"rls/3-layer", "backprop/3-layer", "rls/4-layer", "backprop/4-layer"}
        assert all(c["verdict"] in ("holds", "holds in part", "does not hold", "undecided")
                   for c in entry["claims"].values())
    assert "python -m arm_studies.mapping --out docs/mapping" in (tmp_path / "README.md").read_text()
