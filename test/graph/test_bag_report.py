"""arm_bag_report: a lockstep bag's report equals what arm_experiment writes for the same run."""
from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from arm_graph.bag import read_bag
from arm_graph.bag_report import flat_row, run_title
from ros_harness import fresh_domain

pytestmark = pytest.mark.ros   # starts real nodes over DDS (`make stress`)

DURATION = "0.6"


def _launch(bag, *args):
    r = subprocess.run([sys.executable, "-m", "arm_graph.launcher", "--isolated", "--domain-id", str(fresh_domain()),
                        "--bag", str(bag), "--quiet", *args], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A rule-supervised MRAC run through the graph and the same run in process; a short PID run."""
    tmp = tmp_path_factory.mktemp("report")
    _launch(tmp / "supervised", "--scenario", "composite", "--controller", "mrac2", "--supervisor", "rules",
            "--duration", DURATION, "--drop-late-events")
    _launch(tmp / "pid", "--scenario", "step", "--controller", "pid", "--duration", "0.3")
    e = subprocess.run([sys.executable, "-m", "arm_graph.experiment", "--scenario", "composite", "--controller",
                        "mrac2", "--supervisor", "rules", "--duration", DURATION, "--drop-late-events", "--out", str(tmp / "experiment"),
                        "--quiet"], capture_output=True, text=True, timeout=300)
    assert e.returncode == 0, e.stdout + e.stderr
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(tmp / "supervised"), str(tmp / "pid"),
                        "--out", str(tmp / "report"), "--csv"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return tmp, r


def test_metrics_variants_and_decisions_equal_arm_experiments(runs):
    tmp, _ = runs
    expected_dir = tmp / "experiment" / "composite" / "mrac2+rules"
    got_dir = tmp / "report" / "supervised"
    expected = json.loads((expected_dir / "metrics.json").read_text())
    got = json.loads((got_dir / "metrics.json").read_text())
    assert set(got) == set(expected)
    # wall_time: the engine's compute time there, the recorded span of the run here.
    assert got["wall_time"] > 0
    assert {k: v for k, v in got.items() if k != "wall_time"} == \
        {k: v for k, v in expected.items() if k != "wall_time"}
    assert expected["controller"] == "mrac2+rules" and any(expected["saturations"])   # nothing vacuous
    # The trajectory, commands, variants in force: the whole run.csv, and every decision.
    assert (got_dir / "run.csv").read_text() == (expected_dir / "run.csv").read_text()
    decisions = (got_dir / "decisions.csv").read_text()
    assert decisions == (expected_dir / "decisions.csv").read_text()
    assert ",1\n" in decisions   # at least one decision switched a variant
    assert (got_dir / "plot.png").stat().st_size > 10_000


def test_several_bags_give_one_comparison_and_one_table(runs):
    tmp, r = runs
    report = tmp / "report"
    assert (report / "comparison.png").stat().st_size > 10_000
    with (report / "summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(row["bag"], row["scenario"], row["controller"]) for row in rows] == \
        [("supervised", "composite", "mrac2+rules"), ("pid", "step", "pid")]
    pid = json.loads((report / "pid" / "metrics.json").read_text())
    assert float(rows[1]["rms_ee_error"]) == pid["rms_ee_error"]
    md = (report / "summary.md").read_text()
    assert "| supervised | composite | mrac2+rules |" in md and "| pid | step | pid |" in md
    assert not (report / "pid" / "decisions.csv").exists()


def test_csv_export_is_one_row_per_message_one_column_per_field(runs):
    tmp, _ = runs
    bag = read_bag(tmp / "supervised")
    folder = tmp / "report" / "supervised" / "topics"
    with (folder / "joint_states.csv").open() as f:
        rows = list(csv.DictReader(f))
    states = bag["/joint_states"]
    assert len(rows) == len(states)
    for row, (t, m) in zip(rows, states):
        assert int(row["log_time_ns"]) == t and row["name.1"] == m.name[1]
        assert [float(row[f"position.{i}"]) for i in range(3)] == list(m.position)   # bit-exact
    with (folder / "arm_status.csv").open() as f:
        status = list(csv.DictReader(f))
    assert status[-1]["status.0.message"] == "finished"
    assert status[-1]["status.0.values.saturations.joint_2"] == \
        str(json.loads((tmp / "report" / "supervised" / "metrics.json").read_text())["saturations"][1])
    assert {p.name for p in folder.glob("*.csv")} >= {"supervisor__decisions.csv", "joint_1_controller__status.csv",
                                                       "robot_description.csv", "parameter_events.csv"}
    assert flat_row(states[0][1])["header.stamp.sec"] == 0


def test_titles_name_the_supervisor():
    assert run_title("composite", "mrac2", "classifier", "lockstep") == \
        "composite - mrac2, variants by the classifier supervisor (lockstep, from the bag)"
    assert run_title("step", "pid", None) == "step - pid"


def test_an_unreadable_bag_is_one_line_exit_2(runs, tmp_path):
    tmp, _ = runs
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(tmp_path / "missing"), "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert "no such bag" in r.stderr


def test_a_bag_missing_a_controllers_messages_is_reported_as_incomplete(runs, tmp_path):
    """The recorder can miss a node it matched late; the report says so instead of plotting gaps silently."""
    from mcap.reader import make_reader

    from arm_graph.bag import BagWriter, TopicSpec, mcap_file

    tmp, _ = runs
    source, copy = tmp / "supervised", tmp_path / "incomplete"
    with open(mcap_file(source), "rb") as f, BagWriter(copy) as w:
        reader = make_reader(f)
        summary = reader.get_summary()
        for c in summary.channels.values():
            s = summary.schemas[c.schema_id]
            w.add_topic(TopicSpec(c.topic, s.name, c.metadata["offered_qos_profiles"],
                                  c.metadata["topic_type_hash"], s.data.decode()))
        for _, c, m in reader.iter_messages(log_time_order=True):
            if c.topic != "/joint_2_controller/status":
                w.write(c.topic, m.log_time, m.data)
    from arm_graph.bag import read_metadata
    assert read_metadata(copy)["topics_with_message_count"]
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(copy), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "warning" in r.stderr and "/joint_2_controller/status: 0 of 60 samples recorded" in r.stderr
    full = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(source), "--out", str(tmp_path / "o2")],
                          capture_output=True, text=True, timeout=120)
    assert full.returncode == 0 and "warning" not in full.stderr, full.stderr
