"""``python -m arm_graph.bench_jit``: the frozen nets' compiled solve beside the Python kernel, and what numba costs at start-up.

Issue 25 allows "compiled inner loops where that measurably wins", numba among them,
"if it wins clearly with its compile time counted". The frozen dynamical networks
NN_a and NN_b of the adaptive sliding-mode law (Sec. 5.5.1, Chapter 4's
(4.2)-(4.5)) solve with numba (:mod:`arm_networks.frozen_solve`, through
``DynamicalNetwork.frozen_solver``); a net that learns solves with the Python
kernel (``output_floats``), the same operations in the same order. The compiled
solve is called through its entry point (``frozen_solve.entry``), not numba's
dispatcher, which types every call's arguments. This bench holds the compiled
solve to the Python kernel and measures three ways of solving: the Python kernel,
the compiled solve through the dispatcher, and through the entry point, on one
composite run's inputs (every solve of the six nets):

- per net: the solves, those whose answer or state differs in any bit (either
  way of calling the compiled solve), and the time per solve of each way (best of
  ``--passes`` passes);
- the whole in-process loop, run by turns each of the three ways for about
  ``--seconds`` each: the median time per step of each, and whether the runs'
  logs equal the Python kernels' bit for bit; with three vsc joints (adaptive, NN_a/NN_b
  and NN_p), and with three dnn joints (Sec. 4.5: NN_phi and NN_psi, frozen while
  ``online_learning`` is off, as by default);
- what a fresh process pays before its first solve, each in its own interpreter:
  importing numba, then loading the kernels of the six nets from numba's disk
  cache, or compiling them where the cache is empty (once per machine and
  source);
- the same for the plant's RK4 stage (:mod:`stanford_arm_sim.integrator`, compiled
  by numba too), which every process that builds a plant readies: the simulator
  node, an in-process run, a sweep's worker.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from unittest import mock

import numpy as np

from arm_networks import frozen_solve
from arm_networks.dynamical import DynamicalNetwork, Equilibrium

VSC_ALL_NN = {"gain_source": "nn", "adaptive": True, "c": 0.6, "source": "nn"}


def _controllers(family: str = "vsc"):
    from arm_graph.bench import _joint_names
    from arm_runtime.engine import build_controllers
    from stanford_arm_sim.plant import PlantConfig

    return build_controllers(family, _joint_names(), PlantConfig().control_period,
                             overrides=VSC_ALL_NN if family == "vsc" else None)


def _run(controllers):
    from arm_graph.bench import SCENARIO
    from arm_runtime.engine import run_closed_loop
    from stanford_arm_sim.plant import PlantConfig
    from stanford_arm_sim.scenario import load_scenario

    t0 = time.perf_counter()
    log = run_closed_loop(load_scenario(SCENARIO), controllers, PlantConfig())
    dt = time.perf_counter() - t0
    if log.status != "finished":
        raise RuntimeError(f"the run ended {log.status}: {log.message}")
    return log, dt / (len(log.t) - 1)


def _nets(controllers):
    """``[(label, identifier, 'a' | 'b', net)]`` of the loop's identifiers."""
    out = []
    for c in controllers:
        ident = c.identifier
        for which in "ab":
            out.append((f"joint {ident.joint + 1} NN_{which}", ident, which, getattr(ident, f"net_{which}")))
    return out


@contextlib.contextmanager
def python_frozen_solves():
    """Every frozen solver built inside is the Python kernel's on the same weights (``output_floats``).
    A patch rather than a swap after the build: the dnn law builds its nets anew at each reset."""
    with mock.patch.object(DynamicalNetwork, "frozen_solver", lambda net: net.output_floats):
        yield


@contextlib.contextmanager
def dispatched_frozen_solves():
    """Every frozen solver built inside calls the compiled kernel through numba's dispatcher, which
    types each call's arguments, instead of its entry point (``frozen_solve.entry``): the compiled
    solve as it was called before the entry point (docs/decisions.md)."""
    with mock.patch.object(frozen_solve, "entry", lambda m, n: frozen_solve.kernel()):
        yield


# The three ways the loops are run by turns: the Python kernels, the compiled solve through numba's
# dispatcher, and the compiled solve through its entry point (what the controllers use).
KINDS = {"python": python_frozen_solves, "dispatched": dispatched_frozen_solves, "numba": contextlib.nullcontext}


def solve_kind(solve, net) -> str:
    """Which of :data:`KINDS` a net's solve is: the Python kernel, or the frozen solver calling the compiled
    solve through numba's dispatcher or through its entry point."""
    from numba.core.dispatcher import Dispatcher

    if solve == net.output_floats:
        return "python"
    call = solve.__closure__[solve.__code__.co_freevars.index("call")].cell_contents
    return "dispatched" if isinstance(call, Dispatcher) else "numba"


def solve_kinds(controllers, family: str) -> set:
    """The kinds of solve the frozen nets of ``family``'s controllers use (as built, or as reset by a run)."""
    if family == "vsc":
        return {solve_kind(getattr(c.identifier, f"_solve_{w}"), getattr(c.identifier, f"net_{w}"))
                for c in controllers for w in "ab"}
    return {solve_kind(n._solve, n.net) for c in controllers for n in (c.model.phi_net, c.model.psi_net)}


def by_turns(seconds: float, family: str) -> dict:
    """Runs of ``family``'s bench loop by turns, each of :data:`KINDS` for about ``seconds``: the median
    us per step of each, the runs, and whether each kind's log equals the Python kernels' bit for bit."""
    steps = {kind: [] for kind in KINDS}
    logs = {}
    spent = 0.0
    while spent < len(KINDS) * seconds or not steps["numba"]:
        for kind, patch in KINDS.items():
            with patch():      # around the run too: the dnn law builds its nets anew at each reset
                controllers = _controllers(family)
                log, per_step = _run(controllers)
            used = solve_kinds(controllers, family)
            if used != {kind}:
                raise RuntimeError(f"the {kind} runs of {family} solved with {', '.join(sorted(used))}")
            logs.setdefault(kind, log)
            steps[kind].append(per_step)
            spent += per_step * (len(log.t) - 1)
    us = {kind: float(np.median(steps[kind])) * 1e6 for kind in KINDS}
    return {"runs": len(steps["python"]), "python_us_per_step": us["python"],
            "dispatched_us_per_step": us["dispatched"], "numba_us_per_step": us["numba"],
            "logs_equal": all(logs_equal(logs["python"], logs[kind]) for kind in KINDS)}


def _record_solves(controllers) -> dict:
    """Every solve's (z, starting u) of one run, per net label."""
    calls: dict = {}
    for label, ident, which, _ in _nets(controllers):
        solve = getattr(ident, f"_solve_{which}")
        seen = calls.setdefault(label, [])

        def recording(z, eq, solve=solve, seen=seen):
            seen.append((z, eq._u))
            return solve(z, eq)
        setattr(ident, f"_solve_{which}", recording)
    _run(controllers)
    return calls


def _bits(x):
    """A value to compare by its bits: floats by their bytes (NaN payloads, signed zeros), containers
    item by item."""
    if isinstance(x, (tuple, list)):
        return tuple(_bits(v) for v in x)
    if isinstance(x, dict):
        return tuple((k, _bits(v)) for k, v in sorted(x.items()))
    return np.float64(x).tobytes() if isinstance(x, float) else x


def _state(eq: Equilibrium):
    return _bits([getattr(eq, f) for f in Equilibrium.__slots__])


def differing(net, solve, reference, calls) -> int:
    """The solves of ``calls`` after which ``solve`` and ``reference`` differ in any bit: the answer or
    any field of the equilibrium state (each solve from its recorded start)."""
    differ = 0
    for z, u in calls:
        eqs = net.equilibrium(), net.equilibrium()
        for eq in eqs:
            eq._u = u
        a, b = solve(z, eqs[0]), reference(z, eqs[1])
        differ += _bits(a) != _bits(b) or _state(eqs[0]) != _state(eqs[1])
    return differ


def _per_solve(solve, net, calls, passes: int) -> float:
    """Best mean seconds per solve over ``passes`` passes of ``calls``, each from its recorded start."""
    best = math.inf
    for _ in range(passes):
        eqs = [net.equilibrium() for _ in calls]
        for eq, (_, u) in zip(eqs, calls):
            eq._u = u
        t0 = time.perf_counter()
        for eq, (z, _) in zip(eqs, calls):
            solve(z, eq)
        best = min(best, (time.perf_counter() - t0) / len(calls))
    return best


def logs_equal(a, b) -> bool:
    fields = ("t", "position", "velocity", "effort", "command", "ref_position", "ref_velocity",
              "ref_acceleration", "power", "load", "saturations", "limit_hits", "variant")
    return a.status == b.status and all(np.asarray(getattr(a, f)).tobytes() == np.asarray(getattr(b, f)).tobytes()
                                        for f in fields)


# A fresh interpreter's start-up: numba's import, then the six nets' frozen solvers built and each
# solved once (the kernel loaded from the cache, or compiled); seconds of each, and numba's counts
# (before the timed solvers too: none, or the kernels were loaded outside the timing).
STARTUP = """
import json, time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
from arm_networks import frozen_solve
from nn_controllers.vsc_identifiers import load_identifiers
nets = [net for a, b, _ in load_identifiers().values() for net in (a, b)]
stats = frozen_solve.kernel().stats
before = sum(stats.cache_hits.values()) + sum(stats.cache_misses.values())
t2 = time.perf_counter()
for net in nets:
    net.frozen_solver()((0.0,) * net.config.n_inputs, net.equilibrium())
t3 = time.perf_counter()
print(json.dumps({"nets": len(nets), "import_s": t1 - t0, "kernels_s": t3 - t2, "before": before,
                  "hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values())}))
"""


# The same for the plant: numba's import, then the RK4 stage readied as a plant readies it.
PLANT_STARTUP = """
import json, time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
from stanford_arm_sim import integrator
stats = integrator.kernel().stats
t2 = time.perf_counter()
integrator.prepare(3)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "kernels_s": t3 - t2,
                  "hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values())}))
"""


def startup(cache_dir: str | None = None, probe: str = STARTUP) -> dict:
    """``probe`` (:data:`STARTUP` or :data:`PLANT_STARTUP`) in a fresh interpreter, with numba's cache
    where it is by default, or in ``cache_dir``."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(seconds: float = 3.0, passes: int = 5) -> dict:
    from numba import __version__ as numba_version

    controllers = _controllers()
    calls = _record_solves(controllers)          # wraps the identifiers' solves; the nets stay as built
    nets = []
    for label, _, _, net in _nets(controllers):
        mine = calls[label]
        frozen = net.frozen_solver()
        with dispatched_frozen_solves():
            dispatched = net.frozen_solver()
        nets.append({"net": label, "hidden": net.config.n_hidden, "inputs": net.config.n_inputs,
                     "solves": len(mine), "differ": differing(net, frozen, net.output_floats, mine)
                     + differing(net, dispatched, net.output_floats, mine),
                     "python_us": _per_solve(net.output_floats, net, mine, passes) * 1e6,
                     "dispatched_us": _per_solve(dispatched, net, mine, passes) * 1e6,
                     "numba_us": _per_solve(frozen, net, mine, passes) * 1e6})
    loops = {family: by_turns(seconds, family) for family in ("vsc", "dnn")}
    warm, plant_warm = startup(), startup(probe=PLANT_STARTUP)
    with tempfile.TemporaryDirectory(prefix="bench_jit_cache_") as d:
        cold = startup(d)
    with tempfile.TemporaryDirectory(prefix="bench_jit_cache_") as d:
        plant_cold = startup(d, PLANT_STARTUP)
    return {"numba": numba_version, "nets": nets, "passes": passes, "warm": warm, "cold": cold, "loops": loops,
            "plant_warm": plant_warm, "plant_cold": plant_cold}


def markdown(res: dict) -> str:
    out = [f"NN_a/NN_b's frozen solve, the Python kernel and numba {res['numba']}'s, on one composite run's "
           f"solves (best of {res['passes']} passes):", "",
           "| net | hidden x inputs | solves | solves differing in any bit (answer or state; both ways of calling "
           "the compiled solve, added) "
           "| Python (us per solve) | numba, dispatched (us per solve) | numba, entry point (us per solve) |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["nets"]:
        out.append(f"| {r['net']} | {r['hidden']} x {r['inputs']} | {r['solves']} | {r['differ']} | "
                   f"{r['python_us']:.2f} | {r['dispatched_us']:.2f} | {r['numba_us']:.2f} |")
    warm, cold = res["warm"], res["cold"]
    for family, label in (("vsc", "three vsc joints (adaptive, NN_a/NN_b + NN_p)"),
                          ("dnn", "three dnn joints (NN_phi, NN_psi; no on-line learning)")):
        lp = res["loops"][family]
        py, dp, nb = lp["python_us_per_step"], lp["dispatched_us_per_step"], lp["numba_us_per_step"]
        out += ["", f"| in-process loop, {label} | Python kernels | numba, dispatched | numba, entry point |",
                "| --- | --- | --- | --- |",
                f"| us per step (median of {lp['runs']} runs each, by turns) | {py:.1f} | {dp:.1f} ({dp / py:.2f}x) "
                f"| {nb:.1f} ({nb / py:.2f}x) |",
                f"| multiple of real time (T = 0.01 s) | {1e4 / py:.1f}x | {1e4 / dp:.1f}x | {1e4 / nb:.1f}x |",
                f"| the runs' logs equal the Python kernels' bit for bit | | "
                f"{'yes' if lp['logs_equal'] else '**no**'} | |"]
    for what, items, w, c in (("its first solve", "the six nets' kernels", warm, cold),
                              ("its first plant step", "the plant's RK4 stage", res["plant_warm"], res["plant_cold"])):
        out += ["", f"| a fresh process, before {what} | import numba (s) | {items} (s) "
                "| kernels loaded from numba's cache / compiled |", "| --- | --- | --- | --- |",
                f"| numba's cache as it is | {w['import_s']:.2f} | {w['kernels_s']:.2f} | {w['hits']} / {w['misses']} |",
                f"| an empty cache (once per machine and source) | {c['import_s']:.2f} | {c['kernels_s']:.2f} | "
                f"{c['hits']} / {c['misses']} |"]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench_jit", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="seconds of runs of each of the three ways, for each of the two loops")
    ap.add_argument("--passes", type=int, default=5, help="passes over the recorded solves; the best is reported")
    args = ap.parse_args(argv)
    if args.seconds <= 0 or args.passes < 1:
        ap.error("--seconds must be positive and --passes at least 1")
    print(markdown(measure(args.seconds, args.passes)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
