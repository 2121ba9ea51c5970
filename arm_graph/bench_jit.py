"""``python -m arm_graph.bench_jit``: NN_a/NN_b's frozen solve compiled by numba, beside the Python kernel (bench-only).

Issue 25 allows "compiled inner loops where that measurably wins", numba among them,
"if it wins clearly with its compile time counted". This probe measures that for
a solve where a compiled kernel can be a drop-in: the frozen dynamical
networks NN_a and NN_b of the adaptive sliding-mode law (Sec. 5.5.1, Chapter 4's
(4.2)-(4.5)), whose weights never change in the loop. numba is a bench-only extra
(``requirements-bench.txt``); nothing else in the project imports it.

The numba kernel is made from the very source the loop runs
(:func:`arm_networks.dynamical._baked_solve_source`, the weights written in as
constants): the same operations in the same order, with the bookkeeping on the
equilibrium state moved out into Python (:func:`numba_solver`), so every result
can be held to the Python kernel's bit for bit. LLVM contracts nothing into an
FMA unless asked (numba's default ``fastmath=False``), and ``math.tanh`` is the
C library's in both.

Reported, on one composite run's inputs (every solve of the six nets):

- per net: the solves, the results that differ from the Python kernel's in any
  bit (every outcome compared: converged, refused input, not converged,
  Gershgorin fallback), the fused multiply-adds in the compiled machine code,
  the time per solve of each (best of ``--passes`` passes), and numba's compile
  time;
- the whole in-process loop (three vsc joints, adaptive, NN_a/NN_b and NN_p), run
  by turns with the Python and the numba solves for about ``--seconds`` each:
  the median time per step of each, and whether the two runs' logs are equal bit
  for bit;
- numba's import time, which every process that used it would pay too.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
import time

import numpy as np

VSC_ALL_NN = {"gain_source": "nn", "adaptive": True, "c": 0.6, "source": "nn"}
MISSING = "numba is not installed (pip install -r requirements-bench.txt)"


def numba_source(net) -> str:
    """``kern(z, uin, k, tol, cap)``: the frozen solve of ``net``
    (:func:`~arm_networks.dynamical._baked_solve_source`) with its writes to the equilibrium state
    returned instead: ``(code, y, u, g, d, iterations)``, code 0 for a refused input, 1 for no
    equilibrium reached, 2 for the fast path's answer, 3 for its answer still to be checked."""
    from arm_networks.dynamical import _baked_solve_source

    cfg = net.config
    n = cfg.n_hidden
    src = _baked_solve_source(cfg.n_hidden, cfg.n_inputs, cfg.sigmoid, cfg.output, net._W, net._B, net._c)
    us, ts, ds = (", ".join(f"{v}{i}" for i in range(n)) + "," for v in "utd")
    nan = ", ".join(["NAN"] * n) + ","
    # Each line of the Python kernel that touches the state, and what the numba kernel has instead.
    rewrites = {
        "def solve(z, eq):": "def kern(z, uin, k, tol, cap):",
        f"({us} ) = eq._u": f"({us}) = uin",
        "for it in range(1, cap + 1):": "it = 0\n{ind}for it in range(1, cap + 1):",
        "return None": f"return 0, NAN, ({nan}), ({nan}), ({nan}), 0",
        "return None, None, None, it, None": f"return 1, NAN, ({nan}), ({nan}), ({nan}), it",
        "return None, None, None, cap, None": f"return 1, NAN, ({nan}), ({nan}), ({nan}), cap",
        "return y": f"return 2, y, ({us}), ({ts}), ({ds}), it",
        f"return ({us} ), ({ts} ), y, it, ({ds} )": f"return 3, y, ({us}), ({ts}), ({ds}), it",
    }
    out, found = [], set()
    for line in src.split("\n"):
        s = line.strip()
        if s.startswith("def bind(") or s == "return solve" or not s:
            continue
        line = line[4:]                                 # out of bind()
        ind = line[:len(line) - len(line.lstrip())]
        if s.startswith("eq.") or s.startswith("if it > eq."):
            continue                                    # the fast path's bookkeeping: numba_solver's
        if s in rewrites:
            found.add(s)
            out.append(ind + rewrites[s].replace("{ind}", ind))
        else:
            out.append(line)
    body = "\n".join(out)
    sigmoid = "math.tanh(" if net._f is math.tanh else "math.atan("
    body = re.sub(r"\bf\(", sigmoid, body)
    if found != set(rewrites) or re.search(r"\beq\b", body):
        raise RuntimeError("the baked solve's source changed: bench_jit cannot translate it "
                           f"(missing: {sorted(set(rewrites) - found)})")
    return body + "\n"


def numba_solver(net, njit):
    """A drop-in for ``net.frozen_solver()`` with :func:`numba_source` compiled by ``njit``:
    ``(solve, compile_seconds)``. The fast path's bookkeeping is the Python kernel's; every
    other outcome goes on to the net's own general path, as there."""
    from arm_networks.dynamical import INPUT_CLIP

    scope = {"INF": math.inf, "CLIP": INPUT_CLIP, "NAN": math.nan, "math": math}
    exec(compile(numba_source(net), f"<bench_jit n={net.config.n_hidden} m={net.config.n_inputs}>", "exec"), scope)
    kern = njit(scope["kern"])
    cfg = net.config
    k, tol, cap = net._k, cfg.tol, cfg.max_iter
    general, read = net._general, net.read
    t0 = time.perf_counter()
    kern((0.0,) * cfg.n_inputs, (0.0,) * cfg.n_hidden, k, tol, cap)      # compiles
    compile_s = time.perf_counter() - t0

    def solve(z, eq):
        code, y, u, g, d, it = kern(z, eq._u, k, tol, cap)
        if code == 2:
            eq.solves += 1
            eq.steps = 0
            eq.iterations = it
            eq._u = u
            eq._g = g
            eq._z = z
            eq.converged = True
            eq.total_iterations += it
            if it > eq.max_iterations:
                eq.max_iterations = it
            return y
        r = None if code == 0 else (None, None, None, it, None) if code == 1 else (u, g, y, it, d)
        y = general(z, eq, r)
        return read(eq) if y is None else y

    solve.kernel = kern
    return solve, compile_s


def _controllers():
    from arm_graph.bench import _joint_names
    from arm_runtime.engine import build_controllers
    from stanford_arm_sim.plant import PlantConfig

    return build_controllers("vsc", _joint_names(), PlantConfig().control_period, overrides=VSC_ALL_NN)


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


def _same(a, b) -> bool:
    """Equal bit for bit: floats by their bytes (NaN payloads, signed zeros), tuples item by item."""
    if isinstance(a, tuple) or isinstance(b, tuple):
        return (isinstance(a, tuple) and isinstance(b, tuple) and len(a) == len(b)
                and all(_same(x, y) for x, y in zip(a, b)))
    if isinstance(a, float) or isinstance(b, float):
        return (isinstance(a, float) and isinstance(b, float)
                and np.float64(a).tobytes() == np.float64(b).tobytes())
    return a == b


def _compare(net, kern, calls) -> int:
    """The solves whose outcome differs in any bit between the Python kernel and ``kern``."""
    from arm_networks.dynamical import _baked_kernel

    cfg = net.config
    fast = _baked_kernel(cfg.n_hidden, cfg.n_inputs, cfg.sigmoid, cfg.output, net._W, net._B,
                         net._c)(net._f, net._k, net._s, cfg.tol, cfg.max_iter)
    differ = 0
    for z, u in calls:
        eq = net.equilibrium()
        eq._u = u
        r = fast(z, eq)
        code, y, un, g, d, it = kern(z, u, net._k, cfg.tol, cfg.max_iter)
        if r is None:
            same = code == 0
        elif isinstance(r, float):
            same = code == 2 and _same(r, y) and _same(eq._u, un) and _same(eq._g, g) and eq.iterations == it
        elif r[0] is None:
            same = code == 1 and r[3] == it
        else:
            same = code == 3 and _same(r, (un, g, y, it, d))
        differ += not same
    return differ


def _product_and_sum(a, b, c):
    return a * b + c


def fma_instructions(kern) -> int:
    """The fused multiply-add instructions in ``kern``'s machine code (x86 FMA3: vfmadd..., vfnmsub...):
    0 means every product is rounded before its sum, as in Python."""
    return sum(len(FMA.findall(asm)) for asm in kern.inspect_asm().values())


FMA = re.compile(r"\bvfn?m(?:add|sub)(?:sub|add)?\d{3}[sp][sd]\b")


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


def _logs_equal(a, b) -> bool:
    fields = ("t", "position", "velocity", "effort", "command", "ref_position", "ref_velocity",
              "ref_acceleration", "power", "load", "saturations", "limit_hits", "variant")
    return a.status == b.status and all(np.asarray(getattr(a, f)).tobytes() == np.asarray(getattr(b, f)).tobytes()
                                        for f in fields)


def measure(seconds: float = 3.0, passes: int = 5) -> dict:
    t0 = time.perf_counter()
    try:
        from numba import __version__ as numba_version
        from numba import njit
    except ImportError:
        return {"error": MISSING}
    import_s = time.perf_counter() - t0
    controllers = _controllers()
    calls = _record_solves(controllers)          # wraps the solves; the nets themselves never change
    nets, solvers = [], {}
    for label, _, _, net in _nets(controllers):
        solve, compile_s = numba_solver(net, njit)
        solvers[label] = solve
        mine = calls[label]
        nets.append({"net": label, "hidden": net.config.n_hidden, "inputs": net.config.n_inputs,
                     "solves": len(mine), "differ": _compare(net, solve.kernel, mine), "compile_s": compile_s,
                     "fma": fma_instructions(solve.kernel),
                     "python_us": _per_solve(net.frozen_solver(), net, mine, passes) * 1e6,
                     "numba_us": _per_solve(solve, net, mine, passes) * 1e6})
    # The whole loop, by turns: the bundled Python kernels, then the same controllers with the numba solves.
    steps = {"python": [], "numba": []}
    logs = {}
    spent = 0.0
    while spent < 2 * seconds or not steps["numba"]:
        for kind in ("python", "numba"):
            controllers = _controllers()
            if kind == "numba":
                for label, ident, which, _ in _nets(controllers):
                    setattr(ident, f"_solve_{which}", solvers[label])
            log, per_step = _run(controllers)
            logs.setdefault(kind, log)
            steps[kind].append(per_step)
            spent += per_step * (len(log.t) - 1)
    py, nb = (float(np.median(steps[k])) * 1e6 for k in ("python", "numba"))
    # The counter's control: a product and a sum that numba may contract (fastmath), on this CPU.
    contracted = njit(fastmath=True)(_product_and_sum)
    contracted(1.0, 2.0, 3.0)
    return {"numba": numba_version, "import_s": import_s, "nets": nets, "passes": passes,
            "fma_control": fma_instructions(contracted),
            "loop": {"runs": len(steps["python"]), "python_us_per_step": py, "numba_us_per_step": nb,
                     "logs_equal": _logs_equal(logs["python"], logs["numba"])}}


def markdown(res: dict) -> str:
    if "error" in res:
        return f"bench_jit: {res['error']}"
    out = [f"NN_a/NN_b's frozen solve, Python kernel and numba {res['numba']} (import {res['import_s']:.2f} s), "
           f"on one composite run's solves (best of {res['passes']} passes):", "",
           "| net | hidden x inputs | solves | results differing in any bit | FMA instructions in its machine code "
           "| Python (us per solve) | numba (us per solve) | numba's compile (s) |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["nets"]:
        out.append(f"| {r['net']} | {r['hidden']} x {r['inputs']} | {r['solves']} | {r['differ']} | {r['fma']} | "
                   f"{r['python_us']:.2f} | {r['numba_us']:.2f} | {r['compile_s']:.2f} |")
    out.append(f"\nThe FMA count's control: `a * b + c` compiled with fastmath=True has {res['fma_control']} "
               "FMA instruction(s) on this CPU.")
    lp = res["loop"]
    py, nb = lp["python_us_per_step"], lp["numba_us_per_step"]
    compile_s = sum(r["compile_s"] for r in res["nets"])
    out += ["", "| in-process loop, three vsc joints (adaptive, NN_a/NN_b + NN_p) | Python kernels | numba solves |",
            "| --- | --- | --- |",
            f"| us per step (median of {lp['runs']} runs each, by turns) | {py:.1f} | {nb:.1f} ({nb / py:.2f}x) |",
            f"| multiple of real time (T = 0.01 s) | {1e4 / py:.1f}x | {1e4 / nb:.1f}x |",
            f"| the two runs' logs equal bit for bit | | {'yes' if lp['logs_equal'] else '**no**'} |",
            f"| start-up a process would add (import + compiling the six nets) | | {res['import_s'] + compile_s:.1f} s |"]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m arm_graph.bench_jit", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="seconds of runs for each of the two loops")
    ap.add_argument("--passes", type=int, default=5, help="passes over the recorded solves; the best is reported")
    args = ap.parse_args(argv)
    if args.seconds <= 0 or args.passes < 1:
        ap.error("--seconds must be positive and --passes at least 1")
    res = measure(args.seconds, args.passes)
    print(markdown(res))
    return 1 if "error" in res else 0


if __name__ == "__main__":
    sys.exit(main())
