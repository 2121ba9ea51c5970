"""The numeric kernels are pinned (arm_interfaces/kernels.py): the suite runs at them, and so do its children."""
import os
import subprocess
import sys

import numpy as np

from arm_interfaces import kernels

PROBE = ("import hashlib, numpy as np; x = np.linspace(-5, 5, 10001); "
         "print(hashlib.sha256(np.exp(x).tobytes() + np.log1p(x + 5.5).tobytes()).hexdigest())")


def _child(env):
    return subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True).stdout


def test_the_suite_runs_at_the_pinned_kernels():
    assert kernels.pinned()
    for key, value in kernels.PINNED.items():
        assert os.environ[key] == value


def test_a_child_at_the_pinned_kernels_computes_the_bits_of_this_process():
    x = np.linspace(-5, 5, 10001)
    import hashlib
    here = hashlib.sha256(np.exp(x).tobytes() + np.log1p(x + 5.5).tobytes()).hexdigest()
    assert _child(dict(os.environ)).strip() == here


def test_the_hint_names_every_pinned_variable():
    for key in kernels.PINNED:
        assert key in kernels.HINT
