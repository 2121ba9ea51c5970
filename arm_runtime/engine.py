"""The in-process engine: the closed loop of one scenario without ROS.

It runs exactly the step the ROS graph runs - :meth:`ArmSimulation.observe`,
each controller's :meth:`Controller.step`, the efforts assembled by joint, then
:meth:`ArmSimulation.advance` - so a lockstep run of the node graph gives the
same trajectory to the last bit (tested against recorded bags).

Supervision (issue 4). ``run_closed_loop(..., supervisor=S)`` lets a decision
unit (:class:`rule_supervisor.base.Supervisor`) pick each joint's MRAC
variant. On every sample k, after every controller has stepped, ``S.decide``
sees the observation of k and each joint's diagnostics of k; a decision whose
variant differs from the one that joint's controller will use at k+1 becomes a
``ParameterChange(k + 1, joint, {"variant": v})``, applied through the same
:func:`_apply_changes` as the ``changes`` argument, after the ``changes`` of
k+1 - exactly a SetParameters request with ``apply_at_sample = k + 1`` on the
graph. A variant that ``changes`` sets for a joint at k+1 overrides the
supervisor's decision of k for that joint (the decision is logged, not
applied). A supervised run therefore equals, bit for bit, the unsupervised run
given ``changes`` plus the decisions turned into ParameterChanges
(:func:`decision_changes`). Every decision is logged in ``RunLog.decisions``
as ``(k, joint, variant, source, score)`` and the variant in force at every
sample in ``RunLog.variant``. Only decentralized MRAC controllers (a
``variant`` parameter) can be supervised: anything else is refused with a
ValueError before the run starts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, is_dataclass
from itertools import groupby
from pathlib import Path

import numpy as np

from stanford_arm_sim.plant import ArmSimulation, PlantConfig
from stanford_arm_sim.scenario import Scenario

from arm_interfaces.diagnostics import Diagnostics
from arm_interfaces.topics import controller_node_name
from nn_controllers.base import Controller
from nn_controllers.registry import controller_type, default_params_file
from arm_interfaces.param_file import node_parameter_sources
from nn_controllers.params import LAUNCHER_PARAMETERS, ROS_NODE_PARAMETERS, RUN_TIME_PARAMETERS, build_config, schema
from arm_interfaces.yaml_io import load_yaml_text
from rule_supervisor.base import Decision, unit_observation, variant_switches


def controller_config(controller: str, node_name: str, params_file=None, overrides=None):
    """The typed config a controller node of this name gets from the parameter file."""
    cls = controller_type(controller)
    path = default_params_file(cls.params_file_name()) if params_file is None else Path(params_file)
    sources = node_parameter_sources(path, node_name) if path.exists() else {}
    known = {s.name for s in schema(cls.config_type)}
    for name, (value, section) in sources.items():
        # A name the law does not have would be dropped here and ignored by the node:
        # a misspelt gain must not pass for a tuned one.
        where = f"parameter file {path}: section {section!r}: {name!r}"
        if name in ROS_NODE_PARAMETERS and not isinstance(value, bool):
            # rclpy declares these on every node as bools: another type stops the node as it starts.
            raise ValueError(f"{where} must be true or false (every ROS node declares it a bool), got {value!r}")
        if name in LAUNCHER_PARAMETERS:
            raise ValueError(f"{where} is set by the launcher on each node (here {node_name}); "
                             "remove it from the file")
        if name in RUN_TIME_PARAMETERS:
            raise ValueError(f"{where} is set at run time (SetParameters), not in a parameter file")
        if name not in known and name not in ROS_NODE_PARAMETERS:
            raise ValueError(f"{where} is not a parameter of {controller} (node {node_name}); "
                             f"known: {', '.join(sorted(known))}")
    values = {name: value for name, (value, _) in sources.items() if name in known}
    values.update(overrides or {})
    return build_config(cls.config_type, values)


def build_controllers(controller: str, joint_names, period: float, params_file=None,
                      overrides=None) -> list[Controller]:
    """One controller per joint (or one for all, if centralized), configured as the nodes are."""
    cls = controller_type(controller)
    n = len(joint_names)
    if cls.centralized:
        cfg = controller_config(controller, controller_node_name(None), params_file, overrides)
        return [cls(cfg, tuple(range(n)), n, period)]
    out = []
    for i, name in enumerate(joint_names):
        cfg = controller_config(controller, controller_node_name(name), params_file, overrides)
        out.append(cls(cfg, (i,), n, period))
    return out


@dataclass
class RunLog:
    """Time series of one run; row k is sample k (commands: steps rows)."""

    joint_names: tuple
    period: float
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray          # applied over the interval that ended at sample k
    command: np.ndarray         # what the controllers asked for at sample k
    ref_position: np.ndarray
    ref_velocity: np.ndarray
    ref_acceleration: np.ndarray
    power: np.ndarray
    load: np.ndarray
    status: str = ""
    message: str = ""
    saturations: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    limit_hits: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    # The variant in force at sample k per joint (rows x joints; 0 for a controller without
    # variants, and for samples the run never reached). The final row, where no controller
    # steps, holds the variant the controllers would have used there.
    variant: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    # Supervised runs: every decision, (k, joint, variant, source, score); decided on sample k,
    # in force from k+1. Empty without a supervisor.
    decisions: list = field(default_factory=list)


@dataclass(frozen=True)
class ParameterChange:
    """New parameter ``values`` for the controller of ``joint`` (a name, or ``all``), in force
    from sample ``k`` on: what a SetParameters request with ``apply_at_sample = k`` does on the graph."""

    k: int
    joint: str
    values: dict

    @staticmethod
    def parse(text: str) -> "ParameterChange":
        """``K:JOINT:NAME=VALUE[,NAME=VALUE...]``, e.g. ``40:joint_1:variant=1``."""
        try:
            k, joint, assignments = text.split(":", 2)
            values = {}
            for item in assignments.split(","):
                name, value = item.split("=", 1)
                values[name.strip()] = load_yaml_text(value, f"parameter change {text!r}")
            return ParameterChange(int(k), joint.strip(), values)
        except ValueError:
            raise ValueError(f"parameter change {text!r} is not K:JOINT:NAME=VALUE[,NAME=VALUE...] "
                             "(e.g. 40:joint_1:variant=1)") from None


def _apply_changes(changes, k, controllers, joint_names) -> None:
    for change in changes:
        if change.k != k:
            continue
        for c in controllers:
            names = "all" if c.centralized else joint_names[c.joints[0]]
            if names == change.joint:
                c.reconfigure(build_config(type(c.config), change.values, base=c.config))
                break
        else:
            raise ValueError(f"parameter change at sample {k}: no controller for joint {change.joint!r}")


def _has_variant(c: Controller) -> bool:
    """A decentralized controller whose config has a ``variant`` (the MRAC); wrappers that
    only offer ``joints``, ``reset`` and ``step`` have none."""
    config = getattr(c, "config", None)
    return (not getattr(c, "centralized", False) and is_dataclass(config)
            and any(f.name == "variant" for f in fields(config)))


def _no_variant(kind: type) -> bool:
    """Whether every record of this type reports variant 0 to :func:`_reported_variant`: a typed
    record (Diagnostics' own lookup) without a ``variant`` field."""
    return (isinstance(kind, type) and issubclass(kind, Diagnostics)
            and kind.__getitem__ is Diagnostics.__getitem__ and kind.get is Diagnostics.get
            and "variant" not in getattr(kind, "__dataclass_fields__", {}))


def _reported_variant(diagnostics: dict) -> int:
    v = diagnostics.get("variant", 0)
    return int(v) if isinstance(v, (int, np.integer)) and not isinstance(v, bool) else 0


def check_supervisable(controllers, joint_names, supervisor_name: str = "supervisor") -> None:
    """ValueError unless every controller is a decentralized one with a ``variant`` parameter (MRAC)."""
    for c in controllers:
        if not _has_variant(c):
            where = "all joints" if getattr(c, "centralized", False) else joint_names[c.joints[0]]
            raise ValueError(f"supervisor {supervisor_name!r} picks MRAC variants, but the controller of {where} "
                             f"({getattr(c, 'name', type(c).__name__)}) has no variant parameter; "
                             "supervise mrac, mrac1, mrac2 or mrac3")


def decision_changes(log: RunLog, changes=()) -> list[ParameterChange]:
    """The ParameterChanges the supervisor of ``log`` made (``changes``: those the run was given):
    one at k+1 per decision of sample k whose variant differs from the one the joint would
    otherwise have used at k+1 and is not overridden by a variant in ``changes`` at k+1.
    ``changes`` followed by these, without a supervisor, is the same run."""
    names = list(log.joint_names)
    out = []
    for k, group in groupby(log.decisions, key=lambda row: row[0]):
        upcoming = dict(zip(names, _next_variants(list(log.variant[k]), changes, k + 1, names)))
        given = {names[i] for i in _variant_changed(changes, k + 1, names)}
        decisions = [Decision(joint, variant, source, score) for _, joint, variant, source, score in group]
        out += [ParameterChange(k + 1, d.joint, {"variant": d.variant})
                for d in variant_switches(decisions, upcoming, given)]
    return out


def _next_variants(current: list[int], changes, k: int, joint_names) -> list[int]:
    """The variant each joint's controller will use at sample k: ``current`` after the changes of k."""
    out = list(current)
    for i in _variant_changed(changes, k, joint_names):
        out[i] = [c.values["variant"] for c in changes if c.k == k and c.joint == joint_names[i]
                  and "variant" in c.values][-1]
    return out


def _variant_changed(changes, k: int, joint_names) -> set[int]:
    """The joints (indices) whose variant one of ``changes`` sets at sample k."""
    return {i for c in changes if c.k == k and "variant" in c.values
            for i, name in enumerate(joint_names) if name == c.joint}


def run_closed_loop(scenario: Scenario, controllers: list[Controller],
                    plant_config: PlantConfig | None = None, steps: int | None = None,
                    changes: tuple[ParameterChange, ...] = (), supervisor=None) -> RunLog:
    """Run ``scenario`` under ``controllers`` and return the log; ``changes`` reconfigure
    controllers at given samples, just before they compute that sample's command;
    ``supervisor`` (a :class:`rule_supervisor.base.Supervisor`) switches MRAC variants."""
    sim = ArmSimulation(scenario, plant_config)
    n = scenario.joints
    total = sim.steps if steps is None else min(steps, sim.steps)
    rows = total + 1
    log = RunLog(joint_names=sim.joint_names, period=sim.config.control_period,
                 t=np.arange(rows) * sim.config.control_period,
                 position=np.full((rows, n), np.nan), velocity=np.full((rows, n), np.nan),
                 effort=np.full((rows, n), np.nan), command=np.full((rows, n), np.nan),
                 ref_position=sim.reference.position[:rows].copy(),
                 ref_velocity=sim.reference.velocity[:rows].copy(),
                 ref_acceleration=sim.reference.acceleration[:rows].copy(),
                 power=np.ones(rows, dtype=bool), load=np.zeros(rows, dtype=bool),
                 variant=np.zeros((rows, n), dtype=int))
    names = sim.joint_names
    if supervisor is not None:
        check_supervisable(controllers, names, getattr(supervisor, "name", "") or type(supervisor).__name__)
    obs = sim.observe()
    for c in controllers:
        c.reset(obs)
    if supervisor is not None:
        supervisor.reset(unit_observation(supervisor, obs), {names[c.joints[0]]: int(c.config.variant)
                                                             for c in controllers})
    index = [list(c.joints) for c in controllers]
    single = [idx[0] if len(idx) == 1 else None for idx in index]
    no_variant: dict[type, bool] = {}     # per record type: reports no variant (see _no_variant)
    # The variant each joint's controller will use at the coming sample (0: no variants).
    variants = [0] * n
    for c in controllers:
        if _has_variant(c):
            variants[c.joints[0]] = int(c.config.variant)
    decided: list[ParameterChange] = []  # the supervisor's changes of the coming sample
    # Rows are collected in lists and written into the log once at the end: a row
    # assignment into a 2-D array per sample and signal costs more than a PID step.
    position, velocity, effort, power, load, command, variant = [], [], [], [], [], [], []
    observe, advance = sim.observe, sim.advance
    s = sim.state
    k = 0
    while True:
        position.append(s.position)     # the plant replaces these arrays every step, never mutates them
        velocity.append(s.velocity)
        effort.append(s.effort)
        power.append(s.power)
        load.append(s.load)
        if k >= total or sim.done:
            variant.append(_next_variants(variants, changes, k, names))
            break
        obs = observe()
        if changes:
            _apply_changes(changes, k, controllers, names)
        if decided:
            _apply_changes(decided, k, controllers, names)
            decided = []
        diagnostics = {}
        u = np.empty(n)
        for c, idx, one in zip(controllers, index, single):
            out = c.step(obs)
            if one is None:
                u[idx] = out.effort
                continue
            # One joint: a scalar store, what u[[i]] = effort stores for an effort of one entry
            # (anything else is left to numpy, to be refused as before).
            e = out.effort
            if type(e) is np.ndarray and e.shape == (1,):
                u[one] = e[0]
            else:
                u[idx] = e
            d = out.diagnostics
            diagnostics[names[one]] = d
            kind = type(d)
            plain = no_variant.get(kind)
            if plain is None:
                plain = no_variant[kind] = _no_variant(kind)
            variants[one] = 0 if plain else _reported_variant(d)
        command.append(u)
        variant.append(list(variants))
        if supervisor is not None:
            upcoming = dict(zip(names, _next_variants(variants, changes, k + 1, names)))
            given = {names[i] for i in _variant_changed(changes, k + 1, names)}
            decisions = supervisor.decide(unit_observation(supervisor, obs), diagnostics)
            for d in decisions:
                if d.joint not in diagnostics:
                    raise ValueError(f"supervisor decided for joint {d.joint!r} at sample {k}; "
                                     f"the joints are {', '.join(names)}")
                log.decisions.append((k, d.joint, int(d.variant), d.source, float(d.score)))
            decided = [ParameterChange(k + 1, d.joint, {"variant": d.variant})
                       for d in variant_switches(decisions, upcoming, given)]
            variants = [upcoming[n] for n in names]
        if not all(map(math.isfinite, u.tolist())):
            s.status, s.message = "failed", f"controller returned non-finite effort at sample {k}"
            break
        advance(u)
        if s.status == "diverged":
            break
        k += 1
    done = len(position)
    log.position[:done], log.velocity[:done], log.effort[:done] = position, velocity, effort
    log.power[:done], log.load[:done] = power, load
    log.variant[:len(variant)] = variant
    if command:
        log.command[:len(command)] = command
    log.status, log.message = sim.state.status, sim.state.message
    log.saturations, log.limit_hits = sim.state.saturations.copy(), sim.state.limit_hits.copy()
    return log
