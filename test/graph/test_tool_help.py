"""Every tool's --help: help text for every option, and examples (what a ROS user reads first)."""
from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from arm_graph import bag_info, bag_play_node, bag_report, launcher, sweep

TOOLS = {"arm_launch": launcher.main, "arm_bag_play": bag_play_node.main, "arm_bag_report": bag_report.main,
         "arm_sweep": sweep.main, "arm_bag_info": bag_info.main}
BIN = Path(sys.executable).parent


def _parser(main, monkeypatch) -> argparse.ArgumentParser:
    captured = []

    def capture(self, *args, **kwargs):
        captured.append(self)
        raise SystemExit(0)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    try:
        main(["x"])
    except SystemExit:
        pass
    return captured[0]


@pytest.mark.parametrize("tool", sorted(TOOLS))
def test_every_option_has_help_and_the_epilog_has_examples_that_parse(tool, monkeypatch):
    parser = _parser(TOOLS[tool], monkeypatch)
    assert parser.prog == tool
    shown = [a for a in parser._actions if a.help != argparse.SUPPRESS and not isinstance(a, argparse._HelpAction)]
    assert [a.dest for a in shown if not (a.help or "").strip()] == []
    examples = [line.split("#")[0].strip() for line in (parser.epilog or "").splitlines()[1:] if line.strip()]
    assert parser.epilog.startswith("examples:") and examples
    monkeypatch.undo()
    for example in examples:
        words = shlex.split(example)
        assert words[0] == tool
        parser.parse_args(words[1:])   # every example is a valid command line (SystemExit 2 otherwise)


def test_help_prints_the_examples():
    out = subprocess.run([str(BIN / "arm_launch"), "--help"], capture_output=True, text=True, timeout=60).stdout
    assert "examples:\n  arm_launch --scenario composite" in out and "--mode {lockstep,realtime}" in out
