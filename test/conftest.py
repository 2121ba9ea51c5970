"""Shared fixtures of the unit tests, and one check over the whole suite (keep this file small)."""
import subprocess

from arm_interfaces import kernels

kernels.pin()   # before numpy is imported: the committed files were generated at these kernels

import numpy as np  # noqa: E402
import pytest

TRACEBACK = "Traceback (most recent call last)"


@pytest.fixture
def rng():
    """A seeded generator: every test draws the same "random" poses on every run."""
    return np.random.default_rng(20240521)


@pytest.fixture
def random_q(rng):
    """``random_q(arm, n)``: n joint vectors drawn uniformly inside the arm's limits, shape (n, joints)."""
    def draw(arm, n, margin=0.0):
        span = arm.upper - arm.lower
        return arm.lower + margin * span + (1 - 2 * margin) * span * rng.random((n, arm.joints))
    return draw


# -- no Python traceback anywhere in the suite (issue 8) ------------------------------------
# Whatever a test feeds a command or a node, good input or bad, what it prints must never
# hold a traceback: bad input gets one line. Checked on the output of every child process a
# test reads (subprocess.run and Popen.communicate, the ros_harness nodes included) and on the
# output pytest captures, so a test need not remember to look.

def _tracebacks(texts) -> list:
    found = []
    for text in texts:
        if isinstance(text, bytes):
            text = text.decode(errors="replace")
        if text and TRACEBACK in text:
            found.append(text[text.index(TRACEBACK) - 2000 if text.index(TRACEBACK) > 2000 else 0:][:6000])
    return found


def _expects_tracebacks(item) -> bool:
    return item.get_closest_marker("traceback_expected") is not None


@pytest.fixture(autouse=True)
def _no_traceback_from_child_processes(request, monkeypatch):
    if _expects_tracebacks(request.node):
        yield
        return
    found = []
    communicate = subprocess.Popen.communicate

    def checked(self, *args, **kwargs):
        out, err = communicate(self, *args, **kwargs)
        found.extend(f"{self.args!r} printed:\n{t}" for t in _tracebacks((out, err)))
        return out, err

    monkeypatch.setattr(subprocess.Popen, "communicate", checked)
    yield
    if found:
        pytest.fail("a Python traceback in a child process's output:\n" + "\n---\n".join(found), pytrace=False)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    # At "call" the sections hold the set-up's output too.
    if report.when == "call" and report.passed and not _expects_tracebacks(item):
        # stdout and stderr: what a user would see. Not "Captured log": pytest collects every
        # record there, also those the program's own handlers do not print (Dask logs an INFO
        # record with a traceback when a client disconnects; arm_sweep prints ERROR and up).
        found = _tracebacks(text for name, text in report.sections if not name.startswith("Captured log"))
        if found:
            report.outcome = "failed"
            report.longrepr = f"a Python traceback in the captured output ({report.when}):\n" + "\n---\n".join(found)


# -- ROS domains: one per test, given back when it ends ----------------------------------------
# Every DDS test claims a private domain (ros_harness.fresh_domain); a lock held to the end of
# the pytest process would use up the 200 once the suite has that many such tests.

@pytest.fixture(autouse=True)
def _give_back_domains():
    import sys

    launcher = sys.modules.get("arm_graph.launcher")
    mark = launcher.claimed_domains() if launcher else 0
    yield
    launcher = sys.modules.get("arm_graph.launcher")
    if launcher:
        launcher.release_domains(mark)
