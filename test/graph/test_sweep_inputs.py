"""arm_sweep's inputs (issue 19): the user's files in --out, aliased axes, run counts, --workers,
--scheduler, and specs that are not UTF-8 or repeat a key. Each is refused with one line and
exit code 2 before any run, and leaves what was there byte for byte."""
from __future__ import annotations

import json
import os

import pytest
import yaml

from arm_graph import sweep_spec
from arm_graph.sweep import main

SMALL = {"sweep": 1, "base": {"scenario": "step", "controller": "pid", "duration": 0.05},
         "axes": {"pid.kp": [100.0, 200.0]}}


def write_spec(path, spec):
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def tree(root):
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


def refused(capsys, argv, needle):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("arm_sweep: error: ") and "Traceback" not in err, err
    assert needle in err, err
    return err


@pytest.mark.parametrize("layout", ["results", "plots", "symlink", "sweep_plus_notes"])
def test_a_folder_with_the_users_files_is_refused_and_left_as_it_was(tmp_path, capsys, layout):
    spec = write_spec(tmp_path / "s.yaml", SMALL)
    mine = tmp_path / "mine"
    mine.mkdir()
    if layout in ("results", "symlink"):
        (mine / "results.csv").write_text("my,own\n1,2\n")
    elif layout == "plots":
        (mine / "plots").mkdir()
        (mine / "plots" / "rms_ee_error_vs_pid.kp.png").write_bytes(b"\x89PNG mine")
    else:
        (mine / "runs.jsonl").write_text("")
        (mine / "notes.txt").write_text("my notes")
    out = mine
    if layout == "symlink":
        out = tmp_path / "link"
        out.symlink_to(mine)
    before = tree(mine)
    refused(capsys, [str(spec), "--out", str(out), "--serial"], f"--out {out}")
    assert tree(mine) == before


def test_a_sweeps_own_folder_resumes(tmp_path, capsys):
    spec = write_spec(tmp_path / "s.yaml", SMALL)
    out = tmp_path / "out"
    assert main([str(spec), "--out", str(out), "--serial", "--quiet"]) == 0
    table = (out / "results.csv").read_bytes()
    assert main([str(spec), "--out", str(out), "--serial", "--quiet"]) == 0
    assert (out / "results.csv").read_bytes() == table


@pytest.mark.parametrize("axes", [{"mrac.forgetting": [0.9, 0.95], "mrac2.forgetting": [0.98]},
                                  {"mrac2.forgetting": [0.9, 0.95]}])
def test_two_keys_for_one_parameter_are_refused_before_any_run(tmp_path, capsys, axes):
    spec = {"sweep": 1, "base": {"scenario": "step", "controller": "mrac2", "duration": 0.05,
                                 **({"params": {"mrac.forgetting": 0.98}} if len(axes) == 1 else {})},
            "axes": axes}
    out = tmp_path / "out"
    refused(capsys, [str(write_spec(tmp_path / "s.yaml", spec)), "--out", str(out), "--serial"],
            "both set forgetting of mrac2")
    assert not out.exists()


@pytest.mark.parametrize("spec", [
    {**SMALL, "axes": {"pid.kp": {"grid": {"start": 1, "stop": 900, "num": 1000}},
                       "pid.kd": {"grid": {"start": 1, "stop": 90, "num": 1000}},
                       "pid.ki": {"random": {"count": 1000, "low": 0, "high": 1, "seed": 1}}}},
    {**SMALL, "repeats": 10**9},
    {**SMALL, "axes": {"pid.kp": {"grid": {"start": 1, "stop": 900, "num": 10**9}}}},
], ids=["10^9 grid points", "repeats 10^9", "one axis of 10^9"])
@pytest.mark.parametrize("dry_run", [False, True])
def test_a_spec_of_too_many_runs_is_refused_before_anything_is_expanded(tmp_path, capsys, monkeypatch, spec,
                                                                        dry_run):
    expanded = []

    def observe(name):
        real = getattr(sweep_spec, name)
        monkeypatch.setattr(sweep_spec, name, lambda *a, **k: expanded.append(name) or real(*a, **k))

    for name in ("_axis_values", "_grid", "_random", "_resolve"):
        observe(name)
    argv = [str(write_spec(tmp_path / "s.yaml", spec)), "--out", str(tmp_path / "out"), "--serial"]
    refused(capsys, argv + (["--dry-run"] if dry_run else []), f"more than the {sweep_spec.MAX_RUNS}")
    assert expanded == []


def test_workers_are_bounded(tmp_path, capsys):
    spec = write_spec(tmp_path / "s.yaml", SMALL)
    refused(capsys, [str(spec), "--out", str(tmp_path / "o"), "--workers", str(10**6)], "--workers must be 1 to")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("address", ["foo", "tcp://127.0.0.1:notaport", "bogus://host:1"])
def test_a_bad_scheduler_address_is_one_line(tmp_path, capsys, address):
    spec = write_spec(tmp_path / "s.yaml", SMALL)
    refused(capsys, [str(spec), "--out", str(tmp_path / "o"), "--scheduler", address], f"--scheduler {address}")
    assert not (tmp_path / "o").exists()


def test_a_spec_that_is_not_utf8_or_repeats_a_key_is_one_line(tmp_path, capsys):
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes("sweep: 1\nname: caf\u00e9\n".encode("latin-1"))
    refused(capsys, [str(bad), "--out", str(tmp_path / "o")], f"sweep spec {bad}: not UTF-8")
    twice = tmp_path / "twice.yaml"
    twice.write_text("sweep: 1\nbase: {scenario: step, controller: pid}\naxes:\n  pid.kp: [1.0]\n  pid.kp: [2.0]\n")
    refused(capsys, [str(twice), "--out", str(tmp_path / "o")], f"{twice}:5: key 'pid.kp' given twice")
    assert not (tmp_path / "o").exists()


def test_a_duplicate_key_in_the_store_line_is_not_a_result(tmp_path):
    from arm_graph.sweep import ResultStore

    (tmp_path / "runs.jsonl").write_text(json.dumps({"key": "a", "status": "finished"})[:-1]
                                         + ', "status": "error"}\n')
    assert ResultStore(tmp_path).load() == {}
    assert os.path.exists(tmp_path / "runs.jsonl")


@pytest.mark.slow
def test_ctrl_c_on_a_dask_sweep_is_one_line(tmp_path):
    """A terminal's Ctrl-C reaches the whole process group, the LocalCluster's workers too."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    spec = write_spec(tmp_path / "s.yaml", {"sweep": 1, "base": {"scenario": "composite", "controller": "mrac2"},
                                            "axes": {"mrac.forgetting": [0.9, 0.95, 0.97, 0.98, 0.99, 0.995]}})
    out = tmp_path / "out"
    proc = subprocess.Popen([str(Path(sys.executable).with_name("arm_sweep")), str(spec), "--out", str(out),
                             "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    store = out / "runs.jsonl"
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline and not (
            store.exists() and store.read_text().count("\n") >= 1):
        time.sleep(0.02)
    assert proc.poll() is None, proc.communicate()[0]
    os.killpg(proc.pid, signal.SIGINT)
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, output
    assert "Traceback" not in output and "Nanny failed" not in output, output
    assert output.strip().splitlines()[-1].startswith("arm_sweep: interrupted: ")


def test_a_params_file_is_checked_as_arm_experiment_checks_it(tmp_path, capsys):
    params = tmp_path / "p.yaml"
    params.write_text("arm_sim:\n  ros__parameters:\n    kp: 1.0\n")
    spec = write_spec(tmp_path / "s.yaml", {**SMALL, "base": {**SMALL["base"], "params_file": str(params)}})
    refused(capsys, [str(spec), "--out", str(tmp_path / "o"), "--serial"], "section 'arm_sim' matches no controller")
