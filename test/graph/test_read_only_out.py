"""A read-only output (issue 19): every tool that writes results refuses, before any work, an
output on a read-only file system with one line naming the option, exit code 2, and loses
nothing. The tests run as root, for whom file modes do not stop a write, so the file system
itself is read-only: a tmpfs mounted for the test, filled, then remounted read-only.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from arm_graph import bag
from arm_interfaces.topics import DATA_QOS, JOINT_STATES
from ros_harness import fresh_domain

SPEC = {"sweep": 1, "name": "tiny", "base": {"scenario": "step", "controller": "pid", "duration": 0.05},
        "axes": {"pid.kp": [100.0, 200.0]}}


def tool(*args):
    r = subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=300)
    return r.returncode, r.stdout, r.stderr


def tree(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


@pytest.fixture
def read_only(tmp_path):
    """A read-only file system holding an empty folder ``empty``, a file ``file``, a sweep's
    finished results ``sweep`` (its runs.jsonl, results.csv and plots) and a complete bag
    ``bag``, unmounted after the test."""
    mount = tmp_path / "ro"
    mount.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(mount)], check=True)
    try:
        (mount / "empty").mkdir()
        (mount / "file").write_text("mine\n")
        spec = tmp_path / "spec.yaml"
        spec.write_text(yaml.safe_dump(SPEC, sort_keys=False))
        code, out, err = tool("arm_graph.sweep", str(spec), "--out", str(mount / "sweep"), "--serial", "--quiet")
        assert code == 0, out + err
        a_bag(mount / "bag")
        subprocess.run(["mount", "-o", "remount,ro", str(mount)], check=True)
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=True)


def a_bag(folder: Path) -> Path:
    from test_bag_safety import joint_state

    with bag.BagWriter(folder) as writer:
        writer.add_topic(bag.TopicSpec.for_type(JOINT_STATES, "sensor_msgs/msg/JointState",
                                                [bag.OfferedQos.from_table(DATA_QOS)]))
        writer.write(JOINT_STATES, 1_000, joint_state(0))
    return folder


RUN = ["--scenario", "step", "--controller", "pid", "--duration", "0.05"]
LAUNCH = ["arm_graph.launcher", "--isolated", "--domain-id", "{domain}", *RUN, "--quiet"]
CASES = [
    # (tool and arguments, the option the one line names; it says "not writable" unless it names a file)
    (["arm_graph.sweep", "{spec}", "--out", "{ro}/new", "--serial"], "--out {ro}/new"),
    (["arm_graph.sweep", "{spec}", "--out", "{ro}/empty", "--serial"], "--out {ro}/empty"),
    (["arm_graph.sweep", "{spec}", "--out", "{ro}/sweep", "--serial"], "--out {ro}/sweep"),   # a resume
    (["arm_graph.experiment", *RUN, "--out", "{ro}/new"], "--out {ro}/new"),
    (["arm_graph.experiment", *RUN, "--out", "{ro}/empty"], "--out {ro}/empty"),
    (["arm_graph.experiment", *RUN, "--out", "{ro}/file/x"], "--out {ro}/file/x: cannot create it ({ro}/file is a file"),
    (["arm_graph.bag_report", "{bag}", "--out", "{ro}/new"], "--out {ro}/new"),
    (["arm_graph.bag_report", "{bag}", "--out", "{ro}/empty", "--csv"], "--out {ro}/empty"),
    (["arm_graph.bag_report", "{bag}", "--out", "{tmp}/report", "--foxglove", "{ro}/fox"], "--foxglove {ro}/fox"),
    ([*LAUNCH, "--bag", "{ro}/new"], "--bag {ro}/new"),
    ([*LAUNCH, "--bag", "{ro}/empty/new"], "--bag {ro}/empty/new"),
    ([*LAUNCH, "--metrics-out", "{ro}/m.json"], "--metrics-out {ro}/m.json"),
    ([*LAUNCH, "--bag", "{tmp}/bag2", "--plot", "{ro}/p.png"], "--plot {ro}/p.png"),
    (["arm_runtime.train_classifier", "--out", "{ro}/empty/classifier.json"], "--out {ro}/empty/classifier.json"),
    (["arm_graph.bag_repair", "{ro}/bag"], "{ro}/bag: cannot take the bag's lock .recording.lock (Read-only"),
]


@pytest.mark.slow
def test_a_read_only_output_is_refused_up_front_with_one_line_and_nothing_is_lost(tmp_path, read_only):
    spec = tmp_path / "spec.yaml"
    source = a_bag(tmp_path / "input")
    before, before_bag = tree(read_only), tree(source)
    for args, names in CASES:
        fill = dict(ro=read_only, spec=spec, bag=source, tmp=tmp_path, domain=fresh_domain())
        code, out, err = tool(*[a.format(**fill) for a in args])
        assert code == 2, (args, out, err)
        assert "Traceback" not in out + err
        lines = err.strip().splitlines()
        assert len(lines) == 1, (args, err)
        assert names.format(**fill) in lines[0], (args, err)
        assert "not writable" in lines[0] or "is a file" in names or "Read-only" in names, (args, err)
        assert "ROS_DOMAIN_ID" not in out, "refused before any node started"
    assert tree(read_only) == before and tree(source) == before_bag
    assert not (tmp_path / "report").exists() and not (tmp_path / "bag2").exists()
