"""RLS against back-propagation on two nonlinear mappings (Sec. 3.5.3, Figs. 3.15-3.16).

    python -m arm_studies.mapping --out docs/mapping

The dissertation trains a 3-layer net (2-6-1) and a 4-layer net (2-3-3-1),
which have the same number of weights (2*6 + 6 + 6*1 + 1 = 25 and
2*3 + 3 + 3*3 + 3 + 3*1 + 1 = 25, biases counted), with the RLS scheme
(3.34)-(3.36) and with gradient-descent back-propagation (3.23), from the same
initial weights and on randomly distributed inputs, on two nonlinear relations
(3.37) and (3.38), and states: RLS learns faster and reaches a smaller
steady-state error; the 4-layer net does better than the 3-layer one.

The relations (3.37) and (3.38) are lost in the scan; two smooth 2-input maps
on ``[-1, 1]^2`` stand in for them (:data:`TASKS`)::

    A: y = sin(pi x1) cos(pi x2 / 2)                       (a product of sines)
    B: y = exp(-3 ((x1 - 0.2)^2 + (x2 + 0.1)^2))            (a Gaussian bump)

Protocol (everything deterministic from ``--seed``):

* training set: ``--samples`` inputs uniform on ``[-1, 1]^2`` (one draw per
  task), trained on-line, one sample at a time, ``--epochs`` passes, the
  sample order reshuffled each epoch (the same order for every run of one
  initialisation); test set: the 21 x 21 grid on ``[-1, 1]^2``;
* ``--inits`` initialisations per net (``Mlp.create(sizes, seed)``); for each
  one RLS and back-propagation start from the same weights;
* each algorithm gets a small grid of four settings (RLS: forgetting factor
  ``lam`` in {0.95, 0.98, 0.99, 1} with ``P(0) = 100 I``; back-propagation:
  ``mu`` in {0.03, 0.1, 0.3, 1}), and the setting with the lowest median final training
  MSE is the one reported, per task and net: neither algorithm is handicapped
  by an arbitrary choice;
* curves: training MSE per epoch (median over the initialisations, band
  min..max); "epochs to threshold": first epoch with MSE at most 10 %
  (coarse, R^2 >= 0.90) or 2 % (fine, R^2 >= 0.98) of the target's variance;
  never reached counts as infinitely many.

Claims, computed from the medians over the initialisations, per task:
(a) RLS reaches each threshold in fewer epochs than back-propagation, for both
nets (undecided where neither reaches it), and (a') has the lower MSE after 1
and after 10 epochs; (b) RLS's final MSE is smaller, for
both nets; (c) the 4-layer net's final MSE is smaller than the 3-layer's, for
both algorithms. A claim "holds" if all its decided checks do, "holds in part"
if some do. The outputs: ``mapping_<task>.png``, ``summary.json``, ``table.md`` and ``README.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from arm_networks.mlp import Mlp
from arm_networks.training import epochs_to_reach, train_backprop, train_rls


@dataclass(frozen=True)
class Task:
    name: str
    formula: str
    stands_for: str
    f: Callable[[np.ndarray], np.ndarray]


def _sine_product(X):
    return np.sin(np.pi * X[:, 0]) * np.cos(0.5 * np.pi * X[:, 1])


def _gaussian_bump(X):
    return np.exp(-3.0 * ((X[:, 0] - 0.2) ** 2 + (X[:, 1] + 0.1) ** 2))


TASKS = {
    "sine_product": Task("sine_product", "y = sin(pi x1) cos(pi x2 / 2)", "(3.37), Fig. 3.15", _sine_product),
    "gaussian_bump": Task("gaussian_bump", "y = exp(-3 ((x1 - 0.2)^2 + (x2 + 0.1)^2))", "(3.38), Fig. 3.16",
                          _gaussian_bump),
}
NETS = {"3-layer": (2, 6, 1), "4-layer": (2, 3, 3, 1)}
ALGORITHMS = ("rls", "backprop")
GRID = {"rls": [{"lam": lam, "p0": 100.0} for lam in (0.95, 0.98, 0.99, 1.0)],
        "backprop": [{"lr": lr} for lr in (0.03, 0.1, 0.3, 1.0)]}
THRESHOLDS = {"coarse": 0.10, "fine": 0.02}      # fractions of the target's variance (R^2 >= 0.90, 0.98)
EARLY = (1, 10)                                   # epochs after which the early MSE is compared
COLORS = {("rls", "3-layer"): "tab:blue", ("rls", "4-layer"): "tab:green",
          ("backprop", "3-layer"): "tab:orange", ("backprop", "4-layer"): "tab:red"}
LABEL = {"rls": "RLS", "backprop": "backprop"}


def task_data(task: Task, samples: int, seed: int):
    """Training inputs (uniform on [-1, 1]^2, drawn from ``seed`` and the task) and the 21 x 21 test grid."""
    rng = np.random.default_rng([seed, list(TASKS).index(task.name)])
    X = rng.uniform(-1.0, 1.0, size=(samples, 2))
    g = np.linspace(-1.0, 1.0, 21)
    G = np.array([(a, b) for a in g for b in g])
    return X, task.f(X)[:, None], G, task.f(G)[:, None]


def _run(job):
    """One training run; a top-level function so that it can run in a worker process."""
    task_name, net_name, init, algorithm, setting, samples, epochs, seed = job
    X, Y, G, YG = task_data(TASKS[task_name], samples, seed)
    net = Mlp.create(NETS[net_name], seed=seed * 1000 + init)
    order_seed = seed * 1000 + 500 + init
    if algorithm == "rls":
        trained, curve = train_rls(net, X, Y, epochs, lam=setting["lam"], p0=setting["p0"], seed=order_seed)
    else:
        trained, curve = train_backprop(net, X, Y, epochs, lr=setting["lr"], seed=order_seed)
    return job, curve, trained.mse(G, YG)


def _rounded(curve: np.ndarray) -> list[float]:
    """A curve with 4 significant digits (the plot's resolution), to keep summary.json small."""
    return [float(f"{v:.4g}") for v in curve]


def _median_or_inf(values) -> float:
    return float(np.median([np.inf if v is None else v for v in values]))


def run(out: Path, samples: int = 100, epochs: int = 200, inits: int = 5, seed: int = 0,
        jobs: int | None = None, quiet: bool = False) -> dict:
    """Run the comparison, write the plots and the summary into ``out``; returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    work = [(t, n, i, a, s, samples, epochs, seed) for t in TASKS for n in NETS for i in range(inits)
            for a in ALGORITHMS for s in GRID[a]]
    workers = jobs or min(len(work), os.cpu_count() or 1)
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(_run, work, chunksize=2))
    else:
        results = [_run(j) for j in work]
    by_key = {}
    for (t, n, i, a, s, *_), curve, test_mse in results:
        by_key.setdefault((t, n, a, json.dumps(s, sort_keys=True)), []).append((i, curve, test_mse))

    summary = {"command": "python -m arm_studies.mapping --out docs/mapping",
               "samples": samples, "epochs": epochs, "inits": inits, "seed": seed,
               "thresholds": {k: f"MSE <= {v:g} x variance of the target (training set)"
                              for k, v in THRESHOLDS.items()},
               "nets": {n: {"sizes": list(s), "weights": Mlp.create(s).n_params} for n, s in NETS.items()},
               "grid": GRID, "tasks": {}}
    for t, task in TASKS.items():
        X, Y, _, _ = task_data(task, samples, seed)
        var = float(np.var(Y))
        thresholds = {k: f * var for k, f in THRESHOLDS.items()}
        entry = {"formula": task.formula, "stands_for": task.stands_for, "target_variance": var,
                 "threshold_mse": thresholds, "runs": {}}
        for n in NETS:
            for a in ALGORITHMS:
                options = []
                for s in GRID[a]:
                    rows = sorted(by_key[(t, n, a, json.dumps(s, sort_keys=True))], key=lambda r: r[0])
                    curves = np.array([r[1] for r in rows])
                    finals = curves[:, -1]
                    reach = {k: [epochs_to_reach(c, v) for c in curves] for k, v in thresholds.items()}
                    options.append({"setting": s, "median_final_mse": float(np.median(finals)),
                                    "final_mse": finals.tolist(), "epochs_to_threshold": reach,
                                    "median_epochs_to_threshold": {k: _median_or_inf(v) for k, v in reach.items()},
                                    "median_test_mse": float(np.median([r[2] for r in rows])),
                                    "median_mse_after": {str(e): float(np.median(curves[:, e])) for e in EARLY
                                                         if e < curves.shape[1]},
                                    "median_curve": _rounded(np.median(curves, axis=0)),
                                    "min_curve": _rounded(curves.min(axis=0)),
                                    "max_curve": _rounded(curves.max(axis=0))})
                best = min(options, key=lambda o: o["median_final_mse"])
                entry["runs"][f"{a}/{n}"] = {**best, "grid": [
                    {"setting": o["setting"], "median_final_mse": o["median_final_mse"],
                     "median_epochs_to_threshold": o["median_epochs_to_threshold"]} for o in options]}
        entry["claims"] = _claims(entry["runs"])
        summary["tasks"][t] = entry
        _plot(out / f"mapping_{t}.png", task, entry, epochs)
    table = _table(summary)
    (out / "summary.json").write_text(json.dumps(_jsonable(summary), indent=1, allow_nan=False) + "\n")
    (out / "table.md").write_text(table)
    (out / "README.md").write_text(_readme(summary, table))
    if not quiet:
        print(table)
        print(f"wrote {out}/: mapping_*.png, summary.json, table.md, README.md "
              f"({time.perf_counter() - t0:.0f} s, {workers} worker process{'es' if workers > 1 else ''})")
    return summary


def _jsonable(o):
    """The summary with "never reached" (an infinite median) written as null."""
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return o


CLAIMS = {
    "rls_faster": "RLS learns faster: fewer epochs (median) to the coarse and to the fine threshold, both nets",
    "rls_lower_early": "RLS is ahead early: lower median MSE after 1 and after 10 epochs, both nets",
    "rls_smaller_final_error": "RLS reaches a smaller final error (median final MSE), both nets",
    "four_layer_better": "the 4-layer net beats the 3-layer one (median final MSE), both algorithms",
}


def _claims(runs: dict) -> dict:
    """Each claim as a list of checks ``{"case", "holds"}``; ``holds`` None when undecidable
    (neither algorithm reaches the threshold), and a verdict over the decided checks."""
    def r(a, n):
        return runs[f"{a}/{n}"]
    checks = {k: [] for k in CLAIMS}
    for n in NETS:
        for k in THRESHOLDS:
            er = r("rls", n)["median_epochs_to_threshold"][k]
            eb = r("backprop", n)["median_epochs_to_threshold"][k]
            holds = None if not (np.isfinite(er) or np.isfinite(eb)) else bool(er < eb)
            checks["rls_faster"].append({"case": f"{n}, {k} threshold: RLS {_fmt_epochs(er)}, "
                                                 f"backprop {_fmt_epochs(eb)} epochs", "holds": holds})
        for e in r("rls", n)["median_mse_after"]:
            mr, mb = r("rls", n)["median_mse_after"][e], r("backprop", n)["median_mse_after"][e]
            checks["rls_lower_early"].append({"case": f"{n}, after {e} epoch{'s' if e != '1' else ''}: "
                                                      f"RLS {mr:.3g}, backprop {mb:.3g}", "holds": bool(mr < mb)})
        fr, fb = r("rls", n)["median_final_mse"], r("backprop", n)["median_final_mse"]
        wins = sum(x < y for x, y in zip(r("rls", n)["final_mse"], r("backprop", n)["final_mse"]))
        checks["rls_smaller_final_error"].append(
            {"case": f"{n}: RLS {fr:.3g}, backprop {fb:.3g} (RLS smaller in {wins}/{len(r('rls', n)['final_mse'])} "
                     f"initialisations)", "holds": bool(fr < fb)})
    for a in ALGORITHMS:
        f3, f4 = r(a, "3-layer")["median_final_mse"], r(a, "4-layer")["median_final_mse"]
        checks["four_layer_better"].append({"case": f"{LABEL[a]}: 4-layer {f4:.3g}, 3-layer {f3:.3g}",
                                            "holds": bool(f4 < f3)})
    return {k: {"checks": v, "verdict": _verdict([c["holds"] for c in v])} for k, v in checks.items()}


def _verdict(holds: list) -> str:
    decided = [h for h in holds if h is not None]
    if not decided:
        return "undecided"
    return "holds" if all(decided) else ("does not hold" if not any(decided) else "holds in part")


def _fmt_epochs(v: float) -> str:
    return "never" if not np.isfinite(v) else f"{v:g}"


def _mark(h) -> str:
    return {True: "yes", False: "no", None: "undecided"}[h]


def _table(summary: dict) -> str:
    lines = []
    for t, entry in summary["tasks"].items():
        th = entry["threshold_mse"]
        lines.append(f"### {t}: `{entry['formula']}` (stands for {entry['stands_for']})\n")
        lines.append(f"Target variance {entry['target_variance']:.3g}; thresholds: coarse {th['coarse']:.3g} "
                     f"(10 %), fine {th['fine']:.3g} (2 %). Medians over {summary['inits']} initialisations; "
                     f"final = after {summary['epochs']} epochs; test = 21 x 21 grid.\n")
        lines.append("| algorithm | net | best setting | MSE after 1 epoch | after 10 | final MSE | test MSE "
                     "| epochs to coarse | epochs to fine | final MSE per initialisation |")
        lines.append("|---|---|---|---|---|---|---|---|---|---|")
        for key, run_ in entry["runs"].items():
            a, n = key.split("/")
            setting = ", ".join(f"{k} = {v:g}" for k, v in run_["setting"].items())
            per = " ".join(f"{v:.2g}" for v in run_["final_mse"])
            e = run_["median_epochs_to_threshold"]
            early = " | ".join(f"{run_['median_mse_after'].get(str(x), float('nan')):.3g}" for x in EARLY)
            lines.append(f"| {LABEL[a]} | {n} {tuple(NETS[n])} | {setting} | {early} | "
                         f"{run_['median_final_mse']:.3g} | "
                         f"{run_['median_test_mse']:.3g} | {_fmt_epochs(e['coarse'])} | {_fmt_epochs(e['fine'])} | "
                         f"{per} |")
        lines.append("")
        for k, c in entry["claims"].items():
            cases = "; ".join(f"{x['case']}: {_mark(x['holds'])}" for x in c["checks"])
            lines.append(f"- {CLAIMS[k]}: **{c['verdict']}** ({cases})")
        lines.append("")
    return "\n".join(lines)


def _readme(summary: dict, table: str) -> str:
    tasks = summary["tasks"]
    rows = []
    for k, text in CLAIMS.items():
        overall = _verdict([c["holds"] for t in tasks for c in tasks[t]["claims"][k]["checks"]])
        per = ", ".join(f"{t}: {tasks[t]['claims'][k]['verdict']}" for t in tasks)
        rows.append(f"| {text} | {overall} | {per} |")
    n3, n4 = summary["nets"]["3-layer"], summary["nets"]["4-layer"]
    grid = "; ".join(f"{LABEL[a]}: " + ", ".join(
        f"{k} in {{{', '.join(f'{v:g}' for v in dict.fromkeys(x[k] for x in g))}}}" if len({x[k] for x in g}) > 1
        else f"{k} = {g[0][k]:g}" for k in g[0]) for a, g in summary["grid"].items())
    sens = ["| task | net | " + " | ".join(f"{LABEL[a]} " + ", ".join(f"{k} {v:g}" for k, v in st.items()
                                                                      if len({x[k] for x in GRID[a]}) > 1)
                                         for a in ALGORITHMS for st in GRID[a]) + " |",
            "|---|---|" + "---|" * sum(len(GRID[a]) for a in ALGORITHMS)]
    for t in tasks:
        for n in NETS:
            cells = [f"{o['median_final_mse']:.2g}" for a in ALGORITHMS for o in tasks[t]["runs"][f"{a}/{n}"]["grid"]]
            sens.append(f"| {t} | {n} | " + " | ".join(cells) + " |")
    sens_text = "\n".join(sens)
    rows_text = "\n".join(rows)
    return f"""# RLS against back-propagation on two mappings (Sec. 3.5.3, Figs. 3.15-3.16)

Generated by `arm_studies/mapping.py`: the verdicts are computed from
the runs, not written by hand. Regenerate (from the repository root; two to
three minutes on two cores; the same files on every run):

```
python -m arm_studies.mapping --out docs/mapping
```

- Nets: 3-layer {tuple(n3['sizes'])} and 4-layer {tuple(n4['sizes'])}, {n3['weights']} and {n4['weights']}
  weights each, biases included (2*6 + 6 + 6*1 + 1 = 2*3 + 3 + 3*3 + 3 + 3*1 + 1 = 25):
  the equal weight count of the dissertation.
- Maps (the scan lost (3.37) and (3.38)): {'; '.join(f"`{t['formula']}` for {t['stands_for']}" for t in tasks.values())},
  on [-1, 1]^2.
- Training: on-line, one sample at a time, {summary['samples']} uniformly random inputs, {summary['epochs']}
  epochs, {summary['inits']} initialisations per net; for each initialisation RLS and
  back-propagation start from the same weights and see the samples in the same order.
  Each algorithm is shown at the best (lowest median final MSE) of four settings
  ({grid}); the whole grid is under "Sensitivity".
- Speed is read two ways: epochs to a coarse (10 % of the target variance) and a
  fine (2 %) MSE threshold, and the MSE after 1 and after 10 epochs.
- Plots: {', '.join(f'[mapping_{t}.png](mapping_{t}.png)' for t in tasks)} (median over the
  initialisations, band min..max, thresholds dotted). Numbers: `summary.json`, `table.md`.

## The dissertation's claims, here

| claim | verdict | per task |
|---|---|---|
{rows_text}

## Notes

- What the scan fixes and what it does not: the sigmoid (3.22), the delta rule
  (3.23)-(3.33) and the per-neuron RLS (3.34)-(3.36) with e_j = delta_j (the
  error at neuron j's linear sum: the output error back-propagated and
  multiplied by the sigmoid derivative (1 - x_j^2)/2) are implemented as
  printed (`arm_networks/training.py`). The maps, the number of samples, the
  forgetting factor, P(0), the learning rate and the initial weights are not
  given; they are the choices stated above, so the comparison is of these
  algorithms, not a replot of Figs. 3.15-3.16.
- P is bounded: its trace is scaled back to trace(P(0)) whenever an update
  exceeds it (forgetting with lam < 1 would otherwise inflate the unexcited
  directions without limit).
- Medians over initialisations are compared because single runs differ a lot
  (some initialisations stall on a plateau with either algorithm: see the
  per-initialisation column and the bands of the plots).

## Results

{table}
## Sensitivity: median final MSE for every setting of the grid

{sens_text}
"""


def _plot(path: Path, task: Task, entry: dict, epochs: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    e = np.arange(epochs + 1)
    for key, run_ in entry["runs"].items():
        a, n = key.split("/")
        color = COLORS[(a, n)]
        style = "-" if a == "rls" else "--"
        setting = ", ".join(f"{k}={v:g}" for k, v in run_["setting"].items())
        ax.fill_between(e, run_["min_curve"], run_["max_curve"], color=color, alpha=0.12, linewidth=0)
        ax.semilogy(e, run_["median_curve"], style, color=color, lw=1.6,
                    label=f"{LABEL[a]}, {n} {tuple(NETS[n])} ({setting})")
    for k, v in entry["threshold_mse"].items():
        ax.axhline(v, color="gray", lw=0.8, ls=":")
        ax.text(epochs, v, f" {k}", fontsize=7, color="gray", va="bottom", ha="right")
    ax.set_xlabel("epoch")
    ax.set_ylabel("training MSE")
    ax.set_title(f"{task.formula}  [stands for {task.stands_for}]", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="output directory (docs/mapping for the committed copy)")
    p.add_argument("--samples", type=int, default=100, help="training inputs per task (default 100)")
    p.add_argument("--epochs", type=int, default=200, help="passes over the training set (default 200)")
    p.add_argument("--inits", type=int, default=5, help="initialisations per net (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of data, initial weights and sample order")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: CPU count)")
    args = p.parse_args(argv)
    run(args.out, args.samples, args.epochs, args.inits, args.seed, args.jobs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
