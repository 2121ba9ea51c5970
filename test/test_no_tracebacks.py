"""The suite-wide check of test/conftest.py: a traceback in any output fails the test."""
from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

CONFTEST = Path(__file__).with_name("conftest.py")


@pytest.mark.traceback_expected   # the inner run's report prints the tracebacks it found
@pytest.mark.parametrize("workers", [[], ["-n", "2"]], ids=["one process", "two xdist workers"])
def test_a_traceback_in_a_child_process_or_the_captured_output_fails_the_test(pytester, workers):
    pytester.makeconftest(CONFTEST.read_text())
    pytester.makepyfile(test_cases='''
        import subprocess, sys

        def test_captured_by_the_test():
            r = subprocess.run([sys.executable, "-c", "1/0"], capture_output=True, text=True)
            assert r.returncode == 1          # the test looks only at the code

        def test_a_node_harness_style_popen():
            p = subprocess.Popen([sys.executable, "-c", "1/0"],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            p.communicate()

        def test_inherited_output():
            subprocess.run([sys.executable, "-c", "1/0"])

        def test_one_line_errors_pass():
            r = subprocess.run([sys.executable, "-c", "import sys; sys.exit('tool: error: bad input')"],
                               capture_output=True, text=True)
            assert r.returncode == 1 and r.stderr == "tool: error: bad input\\n"
    ''')
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", *workers)   # as `make test` runs it
    outcomes = result.parseoutcomes()
    assert outcomes.get("passed") == 3 and outcomes.get("failed") == 1 and outcomes.get("errors") == 2, outcomes
    result.stdout.fnmatch_lines(["FAILED test_cases.py::test_inherited_output - a Python traceback*",
                                 "ERROR test_cases.py::test_captured_by_the_test - Failed: a Python traceback*",
                                 "ERROR test_cases.py::test_a_node_harness_style_popen - Failed: a Python*"])


def test_no_other_test_is_excused_from_the_check():
    excused = [p.relative_to(CONFTEST.parent) for p in CONFTEST.parent.rglob("test_*.py")
               if "mark.traceback_expected" in p.read_text() and p != Path(__file__)]
    assert excused == []
