"""arm_bag_report: a lockstep bag's report equals what arm_experiment writes for the same run."""
from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest

from arm_graph.bag import read_bag
from arm_graph.bag_report import run_title
from arm_graph.topic_export import flat_row
from browser import browse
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
                        "--out", str(tmp / "report"), "--csv", "--html"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return tmp, r


def test_metrics_variants_and_decisions_equal_arm_experiments(runs):
    tmp, _ = runs
    expected_dir = tmp / "experiment" / "composite" / "mrac2+rules"
    got_dir = tmp / "report" / "supervised"
    expected = json.loads((expected_dir / "metrics.json").read_text())
    got = json.loads((got_dir / "metrics.json").read_text())
    assert set(got) == set(expected)
    # wall_time: the engine's compute time there; a bag logged on simulated time has none.
    assert got["wall_time"] is None and expected["wall_time"] > 0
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
        assert int(row["log_time_ns"]) == t
        assert float(row["t"]) == (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) / 1e9   # simulated s
        assert [float(row[f"{j}.position"]) for j in m.name] == list(m.position)   # by joint, bit-exact
    assert [float(r["t"]) for r in rows[:3]] == [0.0, 0.01, 0.02]
    # Each controller sends its own joint: a column is one joint in every row.
    with (folder / "joint_commands.csv").open() as f:
        commands = list(csv.DictReader(f))
    assert len(commands) == len(bag["/joint_commands"]) > 0
    for row, (_, m) in zip(commands, bag["/joint_commands"]):
        assert {k: v for k, v in row.items() if k.endswith(".effort") and v} == \
            {f"{j}.effort": repr(e) for j, e in zip(m.name, m.effort)}
    with (folder / "arm_status.csv").open() as f:
        status = list(csv.DictReader(f))
    assert status[-1]["status.0.message"] == "finished"
    assert status[-1]["status.0.values.saturations.joint_2"] == \
        str(json.loads((tmp / "report" / "supervised" / "metrics.json").read_text())["saturations"][1])
    assert {p.name for p in folder.glob("*.csv")} >= {"supervisor__decisions.csv", "joint_1_controller__status.csv",
                                                       "robot_description.csv", "parameter_events.csv"}
    assert flat_row(states[0][1])["header.stamp.sec"] == 0
    # A controller's numbers by the names of its latched layout, t = sample x T, each value exact.
    with (folder / "joint_3_controller__status__values.csv").open() as f:
        values = list(csv.DictReader(f))
    sent = bag["/joint_3_controller/status/values"]
    assert len(values) == len(sent) > 0
    assert list(values[0])[:5] == ["t", "log_time_ns", "sample", "command.joint_3", "variant"]
    number = lambda text: {"True": 1.0, "False": 0.0}.get(text) if text in ("True", "False") else float(text)  # noqa: E731
    for row, (_, m) in zip(values, sent):
        assert [number(row[c]) for c in list(row)[2:]] == list(m.data)
        assert row["variant"] in ("1", "2", "3") and row["held"] in ("True", "False")   # by the layout's kinds
        assert float(row["t"]) == m.data[0] * 10_000_000 / 1e9   # as the /arm_status/values rows


def test_parquet_beside_each_csv_round_trips_in_pandas_with_units(runs):
    import pandas as pd
    import pyarrow.parquet as pq

    tmp, _ = runs
    folder = tmp / "report" / "supervised" / "topics"
    csvs = sorted(folder.glob("*.csv"))
    assert csvs and sorted(p.with_suffix(".csv") for p in folder.glob("*.parquet")) == csvs
    for path in csvs:
        df = pd.read_parquet(path.with_suffix(".parquet"))
        assert list(df.columns) == list(pd.read_csv(path, nrows=0).columns), path
    states = pd.read_parquet(folder / "joint_states.parquet")
    from_csv = pd.read_csv(folder / "joint_states.csv")
    for column in ("t", "joint_1.position", "joint_3.velocity", "joint_2.effort"):
        assert states[column].tolist() == from_csv[column].tolist()   # the same doubles
    units = states.attrs["units"]
    assert (units["t"], units["joint_1.position"], units["joint_3.position"], units["joint_2.velocity"],
            units["joint_1.effort"], units["joint_3.effort"]) == ("s", "rad", "m", "rad/s", "N m", "N")
    assert pq.read_schema(folder / "joint_states.parquet").field("joint_3.velocity").metadata == {b"unit": b"m/s"}
    reference = pd.read_parquet(folder / "reference.parquet")
    assert reference.attrs["units"]["points.0.joint_2.accelerations"] == "rad/s^2"
    # A controller's numbers with the layout's units, the joint's own for q, v and u (joint 3 is prismatic).
    units = pd.read_parquet(folder / "joint_3_controller__status__values.parquet").attrs["units"]
    assert (units["command.joint_3"], units["prediction_error"], units["b0"], units["variant"]) == \
        ("N", "m/s", "v/u", "1")
    assert "held" not in units    # a flag has no unit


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
            if c.topic != "/joint_2_controller/status/values":
                w.write(c.topic, m.log_time, m.data)
    from arm_graph.bag import read_metadata
    assert read_metadata(copy)["topics_with_message_count"]
    r = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(copy), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "warning" in r.stderr and "/joint_2_controller/status/values: 0 of 60 samples recorded" in r.stderr
    full = subprocess.run([sys.executable, "-m", "arm_graph.bag_report", str(source), "--out", str(tmp_path / "o2")],
                          capture_output=True, text=True, timeout=120)
    assert full.returncode == 0 and "warning" not in full.stderr, full.stderr


def test_the_html_report_renders_offline_in_headless_chromium_with_its_plots_and_the_arm(runs, tmp_path):
    import matplotlib.image as mpimg
    import numpy as np

    from arm_graph.html_report import ARM_COLOR

    tmp, _ = runs
    page = tmp / "report" / "supervised" / "report.html"
    text = page.read_text()
    assert "<script src=" not in text and "<link " not in text   # everything embedded
    dom = browse(page, "--dump-dom", tmp_path=tmp_path).stdout
    plots = dom[dom.index('id="timeplots"'):]
    # 3 joints x (y, y_d, error, applied effort, command) + 3 variants + 3 decision series, drawn as SVG.
    assert plots.count('class="trace scatter') == 21, plots.count('class="trace scatter')
    arm = dom[dom.index('id="arm3d"'):dom.index('id="metrics"')]
    assert "<canvas" in arm and "gl-container" in arm
    assert 'id="metrics"' in dom and ">rms_ee_error<" in dom
    shot = tmp_path / "shot.png"
    browse(page, f"--screenshot={shot}", tmp_path=tmp_path)
    pixels = (mpimg.imread(shot)[:, :, :3] * 255).round()
    arm_rgb = np.array([int(ARM_COLOR[i:i + 2], 16) for i in (1, 3, 5)])
    drawn = np.all(np.abs(pixels - arm_rgb) < 40, axis=2)
    # The arm's links, drawn in the WebGL canvas in a colour nothing else on the page uses.
    assert drawn.sum() > 300, drawn.sum()
    rows = np.flatnonzero(drawn.any(axis=1))
    assert rows.max() < 700   # in the 3-D view at the top of the page


def test_the_bench_floor_sends_per_sample_what_the_graph_sends(runs):
    """arm_graph.bench_floor's skeleton (the floor issue 25's lockstep rows are measured against) sends,
    sample by sample, the topics the real supervised graph sent into this bag, as often."""
    from collections import Counter

    from arm_graph.bench_floor import pattern

    tmp, _ = runs
    bag = read_bag(tmp / "supervised")
    samples = len({(m.header.stamp.sec, m.header.stamp.nanosec) for _, m in bag["/joint_commands"]})
    assert samples == int(round(float(DURATION) / 0.01))
    # Parameter events and log lines come with switches and start-up, not with samples: how many of them
    # the recorder catches depends on when it matched each node.
    events = {"/parameter_events", "/rosout"}
    per_sample = {topic: round(len(msgs) / samples) for topic, msgs in bag.items()
                  if len(msgs) >= samples / 2 and topic not in events}
    want = Counter(t for role in pattern(3, supervised=True, recorded=True) for t in role.publishes)
    assert per_sample == dict(want)
    # The skeleton's recorder takes every topic it sends; its supervisor and controllers wait for what the nodes do.
    roles = {r.name: r for r in pattern(3, supervised=True, recorded=True)}
    assert set(roles["bag_recorder"].raw) == set(want)
