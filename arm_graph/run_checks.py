"""What ``arm_launch`` and ``arm_experiment`` check before anything runs: one function, :func:`check_run`.

Both front ends hand their options to :func:`check_run` and print its
ValueError (a :class:`~stanford_arm_sim.scenario.ScenarioError` is one) as one
line with exit code 2, before a node starts or a run begins. It checks, in
order: the plant's sampling (period a whole multiple of the integration
step); every scenario (file, poses within the joint limits, a duration of 1 ..
:data:`~stanford_arm_sim.plant.MAX_STEPS` steps at that period, and one that
reaches every event unless ``drop_late_events``); the
controllers and their parameter file (present, readable by rcl, values within
the schemas); the supervisor (registered, and every controller has MRAC
variants); ``--change`` (a joint the controller has, accepted values, a
sample inside the run); output files (their folder exists and is writable);
the launcher's ``--timeout`` (finite, positive, not with ``--composed``) and
``--bag --overwrite`` (only a bag the recorder wrote is replaced).

What is allowed but worth saying, such as the events ``--drop-late-events``
drops, comes back as notes for the front end to print.
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path

from arm_runtime.engine import ParameterChange, build_controllers, check_supervisable
from arm_interfaces.topics import controller_node_name
from arm_interfaces.param_file import read_params_file, section_pattern
from nn_controllers.params import build_config
from nn_controllers.registry import controller_names, controller_type
from stanford_arm_sim.dh import joint_names
from stanford_arm_sim.plant import PlantConfig, check_steps
from stanford_arm_sim.scenario import (MAX_DURATION, Scenario, ScenarioError, describe_events, list_scenarios,
                                       load_scenario)

ALL = "all"
# The supervisor node's mode that decides nothing (the graph only); not a registered unit.
SUPERVISOR_OFF = "off"


@dataclass(frozen=True)
class RunPlan:
    """What :func:`check_run` accepted: the runs to make, and notes worth printing."""

    scenarios: tuple[Scenario, ...]
    controllers: tuple[str, ...]
    plant: PlantConfig
    changes: tuple[ParameterChange, ...]
    notes: tuple[str, ...] = ()


def with_duration(scenario: Scenario, duration: float | None, period: float) -> Scenario:
    """``scenario`` run for ``duration`` seconds instead of its own (None: unchanged).

    Events after the new end never happen; the reference is cut where the run ends.
    """
    if duration is None:
        return scenario
    if math.isfinite(duration) and duration > MAX_DURATION:   # before duration / period overflows (1e308)
        raise ValueError(f"duration must be at most {MAX_DURATION:g} s, got {duration!r}")
    if not (math.isfinite(duration) and round(duration / period) >= 1):
        raise ValueError(f"duration must be at least one control period ({period} s), got {duration!r}")
    return dataclasses.replace(scenario, duration=float(duration))


def build_supervisor(supervisor, joints, period: float):
    """``supervisor`` as a Supervisor: None stays None, a name is built from the registry with
    its bundled parameter file, an instance is used as is."""
    if supervisor is None or not isinstance(supervisor, str):
        return supervisor
    from rule_supervisor.registry import build_supervisor as build

    return build(supervisor, joints, period)


def resolve_scenarios(names: list[str]) -> list[Scenario]:
    """The scenarios named (``all``: every bundled one), in order, without repeats."""
    expanded = []
    for name in names:
        expanded += [n for n, _ in list_scenarios()] if name == ALL else [name]
    scenarios = [load_scenario(n) for n in dict.fromkeys(expanded)]
    seen = {}
    for s in scenarios:
        if s.name in seen:
            raise ScenarioError(f"{s.source} and {seen[s.name]} are both named {s.name!r}; "
                                f"their runs would share OUT/{s.name}")
        seen[s.name] = s.source
    return scenarios


def resolve_controllers(names: list[str]) -> list[str]:
    """The registered controller types named (``all``: every one), in order, without repeats."""
    expanded = []
    for name in names:
        expanded += controller_names() if name == ALL else [name]
    for name in expanded:
        controller_type(name)  # ValueError naming the known types
    return list(dict.fromkeys(expanded))


def check_params_file(params_file) -> None:
    """ValueError unless ``params_file`` (None: the bundled files) exists and rcl could load it."""
    if params_file is None:
        return
    if not Path(params_file).is_file():
        raise ValueError(f"parameter file {params_file} not found")
    data = read_params_file(params_file)
    nodes = ["/" + controller_node_name(j) for j in joint_names(6)] + ["/" + controller_node_name(None)]
    for key in data:
        # The file goes to the controller nodes only: a section none of them matches would
        # be read by nobody, so what it sets would silently not happen.
        if not any(section_pattern(params_file, key).fullmatch(n) for n in nodes):
            raise ValueError(f"parameter file {params_file}: section {key!r} matches no controller node "
                             f"({', '.join(n[1:] for n in nodes)}); the file is given to the controller "
                             "nodes only")


def check_controllers(controllers: list[str], scenarios: list[Scenario], plant_config: PlantConfig,
                      params_file=None) -> None:
    """Build each controller once so a bad parameter file fails before any run."""
    check_params_file(params_file)
    for joints in sorted({s.joints for s in scenarios}):
        for controller in controllers:
            try:
                build_controllers(controller, joint_names(joints), plant_config.control_period, params_file)
            except ValueError as exc:
                source = params_file or "its bundled parameter file"
                raise ValueError(f"{controller} from {source}: {exc}") from None


def check_supervisor(supervisor: str | None, controllers: list[str], scenarios: list[Scenario],
                     plant_config: PlantConfig, params_file=None) -> None:
    """ValueError unless ``supervisor`` is registered (or ``off``), its parameter file loads
    and every controller can be supervised (decentralized MRAC)."""
    if supervisor is None:
        return
    from rule_supervisor.registry import supervisor_names

    if supervisor != SUPERVISOR_OFF and supervisor not in supervisor_names():
        raise ValueError(f"unknown supervisor {supervisor!r}; known: {', '.join(supervisor_names())}")
    for joints in sorted({s.joints for s in scenarios}):
        names = joint_names(joints)
        if supervisor != SUPERVISOR_OFF:
            build_supervisor(supervisor, names, plant_config.control_period)
        for controller in controllers:
            built = build_controllers(controller, names, plant_config.control_period, params_file)
            check_supervisable(built, names, supervisor)


def check_changes(changes, controllers: list[str], scenarios: list[Scenario], period: float | None = None) -> None:
    """ValueError unless every change names a joint each controller has, values its config
    accepts and (given ``period``) a sample every scenario reaches."""
    for change in changes:
        for name in controllers:
            cls = controller_type(name)
            joints = ("all",) if cls.centralized else joint_names(scenarios[0].joints)
            if change.joint not in joints:
                raise ValueError(f"--change {change.k}:{change.joint}: {name} has controllers for "
                                 f"{', '.join(joints)}")
            build_config(cls.config_type, change.values)
        if period is not None:
            for s in scenarios:
                if not 0 <= change.k < s.steps(period):
                    raise ValueError(f"--change {change.k}:{change.joint}: sample {change.k} is outside the run "
                                     f"of {s.name} (samples 0..{s.steps(period) - 1})")


def check_output_file(option: str, path) -> None:
    """ValueError unless a file can be written at ``path`` (its folder exists, is writable, and
    ``path`` is not a folder), so that a run never ends in a failed write."""
    if path is None:
        return
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a folder; give a file name")
    if not folder.is_dir():
        raise ValueError(f"{option} {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"{option} {path}: not writable")


def check_timeout(timeout: float | None, composed: bool = False) -> None:
    if timeout is None:
        return
    if not (math.isfinite(timeout) and timeout > 0):
        raise ValueError(f"--timeout must be a positive number of seconds, got {timeout!r}")
    if composed:
        raise ValueError("--timeout does not apply to --composed (the graph runs in this process until it ends)")


def check_output_folder(option: str, path) -> None:
    """ValueError unless a folder can be written at ``path``: an existing, writable folder, or
    one that can be created (its nearest existing ancestor is a writable folder). Asked before
    the work, so that no result is computed only to be lost (a read-only file system)."""
    path = Path(path)
    if path.exists():
        if not path.is_dir():
            raise ValueError(f"{option} {path}: exists and is not a folder")
        if not os.access(path, os.W_OK | os.X_OK):
            raise ValueError(f"{option} {path}: not writable")
        return
    parent = next((p for p in path.absolute().parents if p.exists()), Path("/"))
    if not parent.is_dir():
        raise ValueError(f"{option} {path}: cannot create it ({parent} is a file, not a folder)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: cannot create it ({parent} is not writable)")


def check_bag_output(bag, overwrite: bool) -> None:
    """ValueError unless ``bag`` is free, or ``overwrite`` and it is a bag the recorder wrote;
    either way its folder must be one the recorder can create."""
    if bag is None:
        return
    path = Path(bag)
    if not (path.exists() or path.is_symlink()):
        check_output_folder("--bag", path)   # the recorder creates it, with any missing parents
        return
    if not overwrite:
        raise ValueError(f"bag folder {bag} exists; pass --overwrite or choose another")
    from arm_graph.bag import BagError, bag_files

    try:
        bag_files(path)
    except BagError as exc:
        raise ValueError(str(exc)) from None
    parent = path.absolute().parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"--bag {bag}: cannot replace it ({parent} is not writable)")


def check_events_reached(scenario: Scenario, original: Scenario, drop_late_events: bool) -> str:
    """ValueError if ``scenario`` (``original`` with a new duration) ends before some of its
    events, unless ``drop_late_events``: then a note saying which do not happen ("" if none)."""
    lost = original.events_after(scenario.duration)
    if not lost:
        return ""
    what = describe_events(lost)
    if not drop_late_events:
        latest = max(ev["time"] for ev in lost)
        raise ScenarioError(f"--duration {scenario.duration:g} ends {scenario.name} before {what}; give a "
                            f"--duration of at least {latest:g} s, or --drop-late-events to run it without "
                            f"{'that event' if len(lost) == 1 else 'those events'}")
    return (f"--duration {scenario.duration:g} ends {scenario.name} before {what}; "
            f"{'that event does' if len(lost) == 1 else 'those events do'} not happen (--drop-late-events)")


def check_run(scenarios: list, controllers: list[str], *, control_period: float,
              integration_step: float | None = None, duration: float | None = None, params_file=None,
              supervisor: str | None = None, changes=(), outputs=(), timeout: float | None = None,
              composed: bool = False, bag=None, overwrite: bool = False,
              drop_late_events: bool = False) -> RunPlan:
    """Every check both front ends make before a run (see the module docstring).

    ``scenarios`` are names, paths (``all``: every bundled one) or Scenario
    objects; ``changes`` are ParameterChange objects or their ``K:JOINT:NAME=VALUE``
    text; ``outputs`` are ``(option, path)`` pairs of files the run will write.
    Raises ValueError with a one-line message.
    """
    plant = PlantConfig(control_period=control_period,
                        **({} if integration_step is None else {"integration_step": integration_step})).validate()
    check_timeout(timeout, composed)
    originals = [s for s in scenarios if isinstance(s, Scenario)] + \
        resolve_scenarios([s for s in scenarios if not isinstance(s, Scenario)])
    resolved, notes = [], []
    for original in originals:
        s = with_duration(original, duration, plant.control_period)
        try:
            check_steps(s, plant.control_period)
        except ValueError as exc:
            raise ScenarioError(f"{s.source or s.name}: {exc}") from None
        note = check_events_reached(s, original, drop_late_events)
        if note:
            notes.append(note)
        resolved.append(s)
    names = resolve_controllers(controllers)
    check_controllers(names, resolved, plant, params_file)
    parsed = tuple(c if isinstance(c, ParameterChange) else ParameterChange.parse(c) for c in changes)
    check_changes(parsed, names, resolved, plant.control_period)
    check_supervisor(supervisor, names, resolved, plant, params_file)
    for option, path in outputs:
        check_output_file(option, path)
    check_bag_output(bag, overwrite)
    return RunPlan(tuple(resolved), tuple(names), plant, parsed, tuple(notes))
