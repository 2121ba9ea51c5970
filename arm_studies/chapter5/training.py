"""The trainer's settings in the Chapter 5 study: the train_vsc readings checked against the bundled NN files'
``meta`` (one source: the ledger reads the trainer's constants, the files record what made them), and NN_p
trained again under an alternative reading as a study run of the sweep runner (:mod:`arm_graph.sweep_study`)."""
from __future__ import annotations

import json

from .readings import LEDGER
from .runs import bundled_weights


def _normal(value):
    return json.loads(json.dumps(value))


def trainer_settings(ledger=LEDGER) -> dict:
    """The trainer readings, checked against the ``meta`` of every bundled NN file they made: ValueError naming
    the file and the setting where one disagrees (a ledger that says one thing and weights made by another)."""
    from arm_interfaces.yaml_io import load_json
    from arm_runtime.train_vsc import STAGES, stage_path
    from nn_controllers.p_network import bundled_path
    from nn_controllers.vsc_identifiers import bundled_path as ab_path

    v = ledger.value
    mlp = {"seed": v("nn_seed"), "sizes": list(v("nn_p_sizes")), "p_max": v("p_max"),
           "general_epochs": v("general_epochs"), "general_lr": v("general_lr"),
           "general_surfaces": v("general_surfaces"), "specialized_passes": v("specialized_passes"),
           "specialized_lr": v("specialized_lr"), "tasks": v("specialized_tasks")}
    dyn = {**mlp, "sizes": [mlp["sizes"][0] + 1, v("dyn_hidden"), 1], "general_lr": v("dyn_mu"),
           "specialized_lr": v("dyn_specialized_mu")}
    expect = {bundled_path(): mlp, bundled_weights("vsc_nn_p_ab.json"): mlp, bundled_weights("vsc_nn_p_ab_own.json"): mlp,
              bundled_weights("vsc_nn_p_dyn.json"): dyn,
              bundled_weights("vsc_nn_p_dyn_random.json"): {**dyn, "general_starts": list(v("initial_spread"))},
              **{ab_path(i): {"seed": v("nn_seed"), "passes": v("id_passes"), "mu": v("id_mu"),
                              "hidden": list(v("id_hidden")), "inputs": i}
                 for i in (v("id_inputs"),) + ledger["id_inputs"].alternatives}}
    stages = v("nn_stages")
    if tuple(sorted(stages.values())) != tuple(sorted(STAGES)):
        raise ValueError(f"nn_stages {sorted(stages.values())} are not the stages train_vsc writes {list(STAGES)}")
    expect.update({stage_path(bundled_path(), k): {**mlp, "specialized_passes": k} for k in stages.values()})
    for path, want in expect.items():
        meta = load_json(path, "NN weights file")["meta"]
        bad = [k for k, x in want.items() if _normal(meta.get(k)) != _normal(x)]
        if bad:
            raise ValueError(f"{path.name}: meta {', '.join(f'{k} = {meta.get(k)!r}' for k in bad)} differs from the "
                             f"ledger's {', '.join(f'{k} = {want[k]!r}' for k in bad)}")
    v("general_p")    # used by train_vsc alone (no meta records it): declared, read from the trainer
    return {"mlp": _normal(mlp), "dynamical": _normal(dyn)}


def train_nn_p(config: dict) -> dict:
    """A study run (:class:`arm_graph.sweep_study.StudyRun`): the static MLP NN_p trained by train_vsc with the
    settings of ``config`` (``seed``, ``general_epochs``, ``passes``, ``specialized_lr``, ``stages``), with the
    model's a^p, b^p and again with the bundled NN_a/NN_b in the loop; ``{"weights": {label: file text}}``,
    labels ``pass<k>`` for each stage, ``bundled`` (after ``passes``) and ``ab``."""
    import tempfile
    from pathlib import Path

    from arm_runtime import train_vsc
    from nn_controllers.p_network import save_networks
    from nn_controllers.vsc_identifiers import bundled_path as ab_path

    common = {"seed": config["seed"], "general_epochs": config["general_epochs"], "passes": config["passes"],
              "specialized_lr": config["specialized_lr"]}
    nets, meta, _, kept = train_vsc.train(**common, stages=tuple(config["stages"]))
    ab_nets, ab_meta, _, _ = train_vsc.train(**common, stages=(),
                                             model={"source": "nn", "nn_identifiers": str(ab_path())})
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "w.json"
        out = {f"pass{k}": save_networks(f, n, train_vsc.stage_meta(meta, k)) for k, n in kept.items()}
        out["bundled"] = save_networks(f, nets, meta)
        out["ab"] = save_networks(f, ab_nets, ab_meta)
    return {"weights": out}


def specialized_lr_runs(ledger=LEDGER) -> list:
    """One study run per alternative of ``specialized_lr`` (the stages after general learning only are the bundled
    ones: specialized learning has not started)."""
    from arm_graph.sweep_study import StudyRun

    stages = sorted(k for k in ledger.value("nn_stages").values() if k > 0)
    return [StudyRun("arm_studies.chapter5.training:train_nn_p",
                     {"seed": ledger.value("nn_seed"), "general_epochs": ledger.value("general_epochs"),
                      "passes": ledger.value("specialized_passes"), "specialized_lr": lr, "stages": stages})
            for lr in ledger["specialized_lr"].alternatives]
