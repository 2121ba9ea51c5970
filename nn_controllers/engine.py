"""The in-process engine: the closed loop of one scenario without ROS.

It runs exactly the step the ROS graph runs - :meth:`ArmSimulation.observe`,
each controller's :meth:`Controller.step`, the efforts assembled by joint, then
:meth:`ArmSimulation.advance` - so a lockstep run of the node graph gives the
same trajectory to the last bit (tested against recorded bags).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stanford_arm_sim.plant import ArmSimulation, PlantConfig
from stanford_arm_sim.scenario import Scenario

from .base import Controller, controller_type
from .param_file import default_params_file, node_parameters
from .params import build_config

CENTRAL_NODE = "arm_controller"


def controller_node_name(controller: str, joint_name: str | None) -> str:
    """``<joint>_controller`` for a decentralized law, ``arm_controller`` for a centralized one."""
    return CENTRAL_NODE if joint_name is None else f"{joint_name}_controller"


def controller_config(controller: str, node_name: str, params_file=None, overrides=None):
    """The typed config a controller node of this name gets from the parameter file."""
    cls = controller_type(controller)
    path = default_params_file(cls.params_file_name()) if params_file is None else Path(params_file)
    values = node_parameters(path, node_name) if path.exists() else {}
    known = {f.name for f in __import__("dataclasses").fields(cls.config_type)}
    values = {k: v for k, v in values.items() if k in known}
    values.update(overrides or {})
    return build_config(cls.config_type, values)


def build_controllers(controller: str, joint_names, period: float, params_file=None,
                      overrides=None) -> list[Controller]:
    """One controller per joint (or one for all, if centralized), configured as the nodes are."""
    cls = controller_type(controller)
    n = len(joint_names)
    if cls.centralized:
        cfg = controller_config(controller, CENTRAL_NODE, params_file, overrides)
        return [cls(cfg, tuple(range(n)), n, period)]
    out = []
    for i, name in enumerate(joint_names):
        cfg = controller_config(controller, controller_node_name(controller, name), params_file, overrides)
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
        import yaml

        try:
            k, joint, assignments = text.split(":", 2)
            values = {}
            for item in assignments.split(","):
                name, value = item.split("=", 1)
                values[name.strip()] = yaml.safe_load(value)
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


def run_closed_loop(scenario: Scenario, controllers: list[Controller],
                    plant_config: PlantConfig | None = None, steps: int | None = None,
                    changes: tuple[ParameterChange, ...] = ()) -> RunLog:
    """Run ``scenario`` under ``controllers`` and return the log; ``changes`` reconfigure
    controllers at given samples, just before they compute that sample's command."""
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
                 power=np.ones(rows, dtype=bool), load=np.zeros(rows, dtype=bool))
    obs = sim.observe()
    for c in controllers:
        c.reset(obs)
    index = [list(c.joints) for c in controllers]
    u = np.empty(n)
    k = 0
    while True:
        s = sim.state
        log.position[k], log.velocity[k], log.effort[k] = s.position, s.velocity, s.effort
        log.power[k], log.load[k] = s.power, s.load
        if k >= total or sim.done:
            break
        obs = sim.observe()
        if changes:
            _apply_changes(changes, k, controllers, sim.joint_names)
        for c, idx in zip(controllers, index):
            u[idx] = c.step(obs).effort
        log.command[k] = u
        if not np.all(np.isfinite(u)):
            sim.state.status, sim.state.message = "failed", f"controller returned non-finite effort at sample {k}"
            break
        sim.advance(u)
        if sim.state.status == "diverged":
            break
        k += 1
    log.status, log.message = sim.state.status, sim.state.message
    log.saturations, log.limit_hits = sim.state.saturations.copy(), sim.state.limit_hits.copy()
    return log
