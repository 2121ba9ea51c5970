"""The mapping study's ``table.md`` and ``README.md``: numbers formatted here, prose in the templates."""
from __future__ import annotations

from arm_studies.common.claims import verdict_cell
from arm_studies.common.tables import markdown_table
from arm_studies.common.templates import render

from .claims import ALGORITHMS, BY_ID, LABEL, fmt_epochs, verdict
from .runs import grid as settings_grid
from .runs import setting_label

BEST = "best setting of each grid (this page's reading)"
CLOSEST = "the reading closest to the text"


def _mark(h) -> str:
    return {True: "yes", False: "no", None: "undecided"}[h]


def _result_rows(summary: dict, entry: dict, ledger) -> list[list[str]]:
    nets, early = summary["nets"], ledger.value("early_epochs")
    rows = []
    for key, run_ in entry["runs"].items():
        a, n = key.split("/")
        e = run_["median_epochs_to_threshold"]
        setting = ", ".join(f"{k} = {v:g}" for k, v in run_["setting"].items())
        rows.append([LABEL[a], f"{n} {tuple(nets[n]['sizes'])}", setting,
                     *(f"{run_['median_mse_after'].get(str(x), float('nan')):.3g}" for x in early),
                     f"{run_['median_final_mse']:.3g}", f"{run_['median_test_mse']:.3g}", fmt_epochs(e["coarse"]),
                     fmt_epochs(e["fine"]), " ".join(f"{v:.2g}" for v in run_["final_mse"])])
    return rows


def table(summary: dict, ledger) -> str:
    header = ["algorithm", "net", "best setting", "MSE after 1 epoch", "after 10", "final MSE", "test MSE",
              "epochs to coarse", "epochs to fine", "final MSE per initialisation"]
    tasks = []
    for t, entry in summary["tasks"].items():
        th = entry["threshold_mse"]
        claims = [{"statement": BY_ID[k].statement, "verdict": c["verdict"],
                   "cases": "; ".join(f"{x['case']}: {_mark(x['holds'])}" for x in c["checks"])}
                  for k, c in entry["claims"].items()]
        tasks.append({"name": t, "formula": entry["formula"], "stands_for": entry["stands_for"],
                      "variance": f"{entry['target_variance']:.3g}", "coarse": f"{th['coarse']:.3g}",
                      "fine": f"{th['fine']:.3g}",
                      "table": markdown_table(header, _result_rows(summary, entry, ledger)),
                      "claims": claims})
    return render(__file__, "table.md.j2", tasks=tasks, inits=summary["inits"], epochs=summary["epochs"])


def _grid_text(g: dict) -> str:
    parts = []
    for a, options in g.items():
        cells = [f"{k} in {{{', '.join(f'{v:g}' for v in dict.fromkeys(x[k] for x in options))}}}"
                 if len({x[k] for x in options}) > 1 else f"{k} = {options[0][k]:g}" for k in options[0]]
        parts.append(f"{LABEL[a]}: " + ", ".join(cells))
    return "; ".join(parts)


def _sensitivity(summary: dict, ledger) -> str:
    g = settings_grid(ledger)
    header = ["task", "net"] + [setting_label(a, st, g) for a in ALGORITHMS for st in g[a]]
    rows = [[t, n] + [f"{o['median_final_mse']:.2g}" for a in ALGORITHMS
                      for o in entry["runs"][f"{a}/{n}"]["grid"]]
            for t, entry in summary["tasks"].items() for n in summary["nets"]]
    return markdown_table(header, rows)


def _overall(tasks: dict, claim: str, reading: str | None = None) -> str:
    """A claim's verdict over the checks of every task: under the page's reading, or a fixed-settings one."""
    if reading is None:
        return verdict([c["holds"] for t in tasks for c in tasks[t]["claims"][claim]["checks"]])
    return verdict([h for t in tasks for h in tasks[t]["sensitivity"][reading][claim]])


def _readings_verdicts(tasks: dict) -> dict[str, dict[str, str]]:
    """claim -> reading -> verdict over both tasks: the page's reading first, then every fixed pair."""
    labels = list(next(iter(tasks.values()))["sensitivity"])
    return {k: {BEST: _overall(tasks, k), **{r: _overall(tasks, k, r) for r in labels}} for k in BY_ID}


def readme(summary: dict, table_text: str, ledger) -> str:
    tasks = summary["tasks"]
    by_reading = _readings_verdicts(tasks)
    rows = [[claim.statement, verdict_cell(claim, by_reading[k][BEST], by_reading[k], CLOSEST),
             ", ".join(f"{t}: {tasks[t]['claims'][k]['verdict']}" for t in tasks)] for k, claim in BY_ID.items()]
    readings = list(by_reading[next(iter(BY_ID))])
    verdict_rows = [[r] + [by_reading[k][r] for k in BY_ID] for r in readings]
    n3, n4 = summary["nets"]["3-layer"], summary["nets"]["4-layer"]
    return render(__file__, "report.md.j2", ledger=ledger.markdown(), sizes3=tuple(n3["sizes"]),
                  sizes4=tuple(n4["sizes"]), weights3=n3["weights"], weights4=n4["weights"],
                  maps="; ".join(f"`{t['formula']}` for {t['stands_for']}" for t in tasks.values()),
                  samples=summary["samples"], epochs=summary["epochs"], inits=summary["inits"],
                  grid=_grid_text(summary["grid"]),
                  plots=", ".join(f"[mapping_{t}.png](mapping_{t}.png)" for t in tasks),
                  verdicts=markdown_table(["claim", "verdict", "per task"], rows), table=table_text,
                  sensitivity=_sensitivity(summary, ledger), n_readings=len(readings),
                  by_reading=markdown_table(["reading"] + list(BY_ID), verdict_rows))
