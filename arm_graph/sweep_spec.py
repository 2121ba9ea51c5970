"""Sweep specs: a YAML file that names a base run and the axes to vary (pure: no run starts here).

A spec (``sweep: 1`` is its format version) looks like::

    sweep: 1
    name: forgetting_noise
    base:                       # one closed-loop run; every key optional but scenario, controller
      scenario: unknown_load    # bundled name or path to a scenario .yaml
      controller: mrac2         # registered controller type
      supervisor: null          # rules, classifier, ... (MRAC only)
      params_file: null         # ROS 2 parameter file of the controller nodes (null: the bundled one)
      duration: null            # s; null: the scenario's own
      band: 0.005               # m: learning-time band of the metrics
      params: {mrac.forgetting: 0.98}       # controller parameters, TYPE.NAME: value
      plant: {friction: [0, 0, 0]}          # plant settings, the keys below without "plant."
    axes:                       # crossed (full grid), in this order
      plant.payload_mass: {grid: {start: 1.0, stop: 10.0, num: 10}}
      plant.noise_seed: {random: {count: 10, low: 0, high: 1000000, seed: 1, integer: true}}
      mrac.forgetting: [0.9, 0.95, 0.99]
    repeats: 1                  # runs per grid point, each with its own derived noise seed
    drop_late_events: false     # true: a duration may end a scenario before some of its events
    imports: []                 # modules imported first, in the client and on every worker
                                # (controller types registered by a plugin)

Axis keys:

* ``scenario``, ``controller``, ``supervisor``, ``duration``, ``params_file``;
* ``TYPE.NAME``: parameter NAME of controller type TYPE (``mrac.forgetting``,
  ``computed_torque.inertia_error`` - the model error), checked against the
  type's schema (:func:`nn_controllers.params.schema`: name, type, range). It
  applies to the runs whose controller is TYPE or derives from it (``mrac.*``
  reaches mrac1-3), on every joint's controller;
* ``plant.friction``, ``plant.effort_limits`` (one number for every joint, or
  one per joint), ``plant.payload_mass`` and ``plant.payload_side`` (replace the
  mass and side of the scenario's grasped cube), ``plant.position_noise`` and
  ``plant.velocity_noise`` (sensor noise std, one number or one per joint),
  ``plant.sensor_noise`` (a noise level sigma: position std sigma, velocity std
  sqrt(2) sigma / T, a backward difference of the noisy position, on every
  joint), ``plant.noise_seed``, ``plant.control_period``,
  ``plant.integration_step``.

Axis values: a list, ``{values: [...]}``, ``{grid: {start, stop, num, log}}``
(evenly spaced, or geometric with ``log: true``), or ``{random: {count, low,
high, seed, log, integer}}`` (uniform draws from ``seed``). Random axes are
drawn once when the spec is read, so a spec always means the same runs.

``repeats: N`` runs every grid point N times; repeat r gets the noise seed
:func:`derived_seed` of the point's configuration and r (SHA-256, never
Python's ``hash()``), so it is the same on every machine and worker count.

Every run is checked before any starts (:func:`load_spec` raises
:class:`SpecError`, one line naming the key): unknown keys and names, values
outside a parameter's declared range, unknown scenarios, controllers or
supervisors, empty axes, a payload on a scenario that grasps nothing (within
the run's duration), a duration that ends a scenario before some of its events
(unless ``drop_late_events: true``).
"""
from __future__ import annotations

import dataclasses
import hashlib
import importlib
import itertools
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from arm_interfaces.yaml_io import InputError, load_yaml
from stanford_arm_sim.dh import joint_names
from stanford_arm_sim.plant import PlantConfig
from stanford_arm_sim.scenario import Scenario, describe_events, load_scenario

from arm_runtime.engine import build_controllers
from nn_controllers.registry import default_params_file
from nn_controllers.params import schema
from nn_controllers.registry import controller_names, controller_type

SPEC_VERSION = 1
DEFAULT_BAND = 0.005  # m, as arm_experiment
RUN_KEYS = ("scenario", "controller", "supervisor", "duration", "params_file")
BASE_KEYS = RUN_KEYS + ("band", "params", "plant")
TOP_KEYS = ("sweep", "name", "description", "base", "axes", "repeats", "imports", "drop_late_events")
PLANT_KEYS = ("friction", "effort_limits", "payload_mass", "payload_side", "position_noise", "velocity_noise",
              "sensor_noise", "noise_seed", "control_period", "integration_step")
PER_JOINT = ("friction", "effort_limits", "position_noise", "velocity_noise")
SEED_BITS = 32
# The most runs one spec may make: counted from the spec (axis lengths times repeats) before
# any axis or run is expanded, so a typo of 10^9 costs nothing. 100 times the 1,000-run demo.
MAX_RUNS = 100_000
SEED_AXES = ("plant.noise_seed",)  # labels of draws, not magnitudes: spread, not an x axis


class SpecError(ValueError):
    """A spec that cannot run; the message names the key."""


# -- one run ------------------------------------------------------------------------
@dataclass(frozen=True)
class RunSpec:
    """Everything one run's result depends on: the run is a pure function of this.

    ``params``: controller parameters given to every controller node of the run
    (already restricted to those of its type); ``plant``: settings of
    :data:`PLANT_KEYS` (see the module docstring). ``labels``: the axis values
    of the row (axis key -> value as written in the spec), not part of the
    configuration.
    """

    scenario: str
    controller: str
    supervisor: str | None = None
    params_file: str | None = None
    duration: float | None = None
    band: float = DEFAULT_BAND
    params: tuple = ()          # ((name, value), ...), sorted
    plant: tuple = ()           # ((key, value), ...), sorted
    labels: tuple = field(default=(), compare=False)  # ((axis key, value), ...), in axis order

    def configuration(self) -> dict:
        """The canonical configuration: what :meth:`key` hashes. The scenario and the parameter
        file enter by their content too (bundled ones included), so an edited file is a new run;
        the code does not (after changing a law, sweep into a new folder)."""
        params_file = self.params_file
        if params_file is None:
            params_file = str(default_params_file(controller_type(self.controller).params_file_name()))
        return {"scenario": self.scenario, "scenario_file": _file_digest(_scenario(self.scenario).source),
                "controller": self.controller, "supervisor": self.supervisor,
                "params_file": self.params_file, "params_file_digest": _file_digest(params_file),
                "duration": self.duration, "band": self.band,
                "params": dict(self.params), "plant": dict(self.plant)}

    def key(self) -> str:
        """The run's identity: 16 hex digits of the SHA-256 of :meth:`configuration`."""
        return _digest(self.configuration())[:16]

    def plant_config(self) -> PlantConfig:
        """The :class:`PlantConfig` of this run (payload settings live in the scenario)."""
        return plant_config(dict(self.plant), self.n_joints())

    def n_joints(self) -> int:
        return _scenario(self.scenario).joints

    def load_scenario(self) -> Scenario:
        """The scenario of this run: duration and grasped payload applied."""
        return scenario_for(_scenario(self.scenario), dict(self.plant), self.duration)


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, default=_json_default)


def _json_default(obj):
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not serializable: {obj!r}")


def _digest(obj) -> str:
    return hashlib.sha256(_canonical(obj).encode()).hexdigest()


@lru_cache(maxsize=256)
def _file_digest(path: str | None) -> str | None:
    """SHA-256 of a file named by path (None for a bundled name or no file)."""
    if path is None or not (path.endswith((".yaml", ".yml")) and Path(path).is_file()):
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@lru_cache(maxsize=64)
def _scenario(name: str) -> Scenario:
    return load_scenario(name)


def derived_seed(configuration: dict, repeat: int) -> int:
    """The noise seed of repeat ``repeat`` of a grid point: the first 32 bits of the
    SHA-256 of its configuration (without a seed) and the repeat index."""
    return int(_digest({"configuration": configuration, "repeat": repeat})[:SEED_BITS // 4], 16)


def _per_joint(value, n: int, key: str):
    values = [value] * n if isinstance(value, (int, float)) and not isinstance(value, bool) else value
    if not isinstance(values, (list, tuple)) or len(values) != n or \
            any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
        raise SpecError(f"{key}: one number or {n} numbers (one per joint), got {value!r}")
    return tuple(float(v) for v in values)


def plant_config(plant: dict, n: int) -> PlantConfig:
    """A validated PlantConfig from plant settings (keys of :data:`PLANT_KEYS`)."""
    kwargs = {}
    defaults = PlantConfig()
    for key in ("control_period", "integration_step"):
        if plant.get(key) is not None:
            kwargs[key] = _number(plant[key], f"plant.{key}")
    for key in PER_JOINT:
        if plant.get(key) is not None:
            kwargs[key] = _per_joint(plant[key], n, f"plant.{key}")
    if plant.get("noise_seed") is not None:
        seed = plant["noise_seed"]
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise SpecError(f"plant.noise_seed: a whole number >= 0, got {seed!r}")
        kwargs["noise_seed"] = seed
    sigma = plant.get("sensor_noise")
    if sigma is not None:
        sigma = _number(sigma, "plant.sensor_noise")
        if not sigma >= 0:
            raise SpecError(f"plant.sensor_noise: a standard deviation >= 0, got {sigma!r}")
        for key in ("position_noise", "velocity_noise"):
            if key in kwargs:
                raise SpecError(f"plant.sensor_noise: sets plant.{key} too; give one or the other")
        period = kwargs.get("control_period", defaults.control_period)
        kwargs["position_noise"] = (sigma,) * n
        kwargs["velocity_noise"] = (math.sqrt(2.0) * sigma / period,) * n
    config = PlantConfig(**kwargs)
    try:
        return config.validate()
    except ValueError as exc:
        raise SpecError(f"plant: {exc}") from None


def scenario_for(scenario: Scenario, plant: dict, duration: float | None) -> Scenario:
    """``scenario`` with the duration and the grasped payload (mass, side) of the settings."""
    if duration is not None:
        scenario = dataclasses.replace(scenario, duration=float(duration))
    mass, side = plant.get("payload_mass"), plant.get("payload_side")
    if mass is None and side is None:
        return scenario
    if not any(ev["type"] == "grasp" and ev["time"] <= scenario.duration for ev in scenario.events_spec):
        key = "plant.payload_mass" if mass is not None else "plant.payload_side"
        raise SpecError(f"{key}: scenario {scenario.name!r} grasps no payload"
                        + (f" in {scenario.duration:g} s" if duration is not None else ""))
    events = []
    for ev in scenario.events_spec:
        if ev["type"] == "grasp":
            ev = dict(ev, **({"mass": float(mass)} if mass is not None else {}),
                      **({"side": float(side)} if side is not None else {}))
        events.append(ev)
    return dataclasses.replace(scenario, events_spec=tuple(events))


def _number(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                hint = f" (YAML reads {value} as text: write it with a dot, e.g. 1.0e-4)"
            except ValueError:
                pass
        raise SpecError(f"{key}: a finite number, got {value!r}{hint}")
    return float(value)


# -- the spec ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Sweep:
    """A loaded, validated spec: its runs in table order."""

    name: str
    axes: tuple             # axis keys, in order
    repeats: int
    runs: tuple             # RunSpec, grid points in row-major axis order, repeats innermost
    imports: tuple = ()
    source: str = ""

    @property
    def numeric_axes(self) -> list[str]:
        """Axes whose every value is a number, seeds left out (for plots)."""
        out = []
        for axis in self.axes:
            if axis in SEED_AXES:
                continue
            values = [dict(r.labels)[axis] for r in self.runs]
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
                out.append(axis)
        return out


def _axis_length(value) -> int | None:
    """How many values an axis has, read from the spec without making them (None: a form that
    :func:`_axis_values` refuses, or a bad count it names)."""
    if isinstance(value, list):
        return len(value)
    if isinstance(value, dict) and len(value) == 1:
        kind, args = next(iter(value.items()))
        if kind == "values" and isinstance(args, list):
            return len(args)
        if kind in ("grid", "random") and isinstance(args, dict):
            n = args.get("num" if kind == "grid" else "count")
            if isinstance(n, int) and not isinstance(n, bool) and n >= 0:
                return n
    return None


def count_runs(axes: dict, repeats) -> int:
    """The runs a spec's ``axes`` and ``repeats`` make (the product), without making them."""
    total = repeats if isinstance(repeats, int) and not isinstance(repeats, bool) and repeats > 0 else 1
    for value in axes.values():
        n = _axis_length(value)
        total *= 1 if n is None else n
    return total


def _axis_values(key: str, value) -> list:
    where = f"axes.{key}"
    if isinstance(value, list):
        values = value
    elif isinstance(value, dict) and len(value) == 1 and next(iter(value)) in ("values", "grid", "random"):
        kind, args = next(iter(value.items()))
        if kind == "values":
            values = args
            if not isinstance(values, list):
                raise SpecError(f"{where}.values: a list, got {values!r}")
        elif not isinstance(args, dict):
            raise SpecError(f"{where}.{kind}: a mapping, got {args!r}")
        elif kind == "grid":
            values = _grid(args, f"{where}.grid")
        else:
            values = _random(args, f"{where}.random")
    else:
        raise SpecError(f"{where}: a list of values, or one of {{values: [...]}}, {{grid: {{start, stop, num}}}}, "
                        f"{{random: {{count, low, high, seed}}}}; got {value!r}")
    if not values:
        raise SpecError(f"{where}: empty axis (no values)")
    return values


def _allowed(args: dict, names: set, where: str) -> None:
    unknown = sorted(set(args) - names)
    if unknown:
        raise SpecError(f"{where}.{unknown[0]}: unknown key; known: {', '.join(sorted(names))}")


def _grid(args: dict, where: str) -> list:
    _allowed(args, {"start", "stop", "num", "log"}, where)
    for k in ("start", "stop", "num"):
        if k not in args:
            raise SpecError(f"{where}.{k}: missing")
    start, stop = _number(args["start"], f"{where}.start"), _number(args["stop"], f"{where}.stop")
    num = args["num"]
    if isinstance(num, bool) or not isinstance(num, int) or num < 0:
        raise SpecError(f"{where}.num: a whole number >= 0, got {num!r}")
    if args.get("log", False):
        if not (start > 0 and stop > 0):
            raise SpecError(f"{where}: a log grid needs start and stop > 0")
        return [float(x) for x in np.geomspace(start, stop, num)]
    return [float(x) for x in np.linspace(start, stop, num)]


def _random(args: dict, where: str) -> list:
    _allowed(args, {"count", "low", "high", "seed", "log", "integer"}, where)
    for k in ("count", "low", "high", "seed"):
        if k not in args:
            raise SpecError(f"{where}.{k}: missing")
    count, seed = args["count"], args["seed"]
    for name, v in (("count", count), ("seed", seed)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise SpecError(f"{where}.{name}: a whole number >= 0, got {v!r}")
    low, high = _number(args["low"], f"{where}.low"), _number(args["high"], f"{where}.high")
    if not low <= high:
        raise SpecError(f"{where}: low ({low}) must not exceed high ({high})")
    rng = np.random.default_rng(seed)
    if args.get("integer", False):
        return [int(x) for x in rng.integers(int(low), int(high), size=count, endpoint=True)]
    if args.get("log", False):
        if not low > 0:
            raise SpecError(f"{where}: a log draw needs low > 0")
        return [float(x) for x in np.exp(rng.uniform(math.log(low), math.log(high), size=count))]
    return [float(x) for x in rng.uniform(low, high, size=count)]


def _check_key(key: str, where: str) -> None:
    """SpecError unless ``key`` is a run key, ``plant.X`` or a known ``TYPE.NAME``."""
    if key in RUN_KEYS:
        return
    head, _, name = key.partition(".")
    if head == "plant":
        if name not in PLANT_KEYS:
            raise SpecError(f"{where}: unknown plant setting {name!r}; known: {', '.join(PLANT_KEYS)}")
        return
    if not name:
        raise SpecError(f"{where}: unknown key; an axis is one of {', '.join(RUN_KEYS)}, plant.SETTING "
                        f"or TYPE.PARAMETER (e.g. mrac.forgetting)")
    if head not in controller_names():
        raise SpecError(f"{where}: unknown controller type {head!r}; known: {', '.join(controller_names())}")
    names = [s.name for s in schema(controller_type(head).config_type)]
    if name not in names:
        raise SpecError(f"{where}: {head} has no parameter {name!r}; known: {', '.join(names)}")


def _applies(key: str, controller: str) -> bool:
    """Whether controller parameter ``TYPE.NAME`` reaches a run of ``controller``."""
    return issubclass(controller_type(controller), controller_type(key.partition(".")[0]))


def _check_param(key: str, value, where: str):
    head, _, name = key.partition(".")
    spec = {s.name: s for s in schema(controller_type(head).config_type)}[name]
    if isinstance(spec.default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    reason = spec.check(value)
    if reason:
        raise SpecError(f"{where}: {reason}")
    if spec.read_only:
        raise SpecError(f"{where}: {name} is read-only")
    return value


def load_spec(path) -> Sweep:
    """Read and validate the spec at ``path``; :class:`SpecError` (one line, naming the key) if it cannot run."""
    path = Path(path)
    try:
        data = load_yaml(path, "sweep spec")
    except InputError as exc:
        raise SpecError(str(exc)) from None
    try:
        return parse_spec(data, source=str(path))
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None


def parse_spec(data, source: str = "<spec>") -> Sweep:
    """Validate a spec mapping and expand it into its runs (see the module docstring)."""
    if not isinstance(data, dict):
        raise SpecError("a sweep spec is a mapping with keys sweep, base, axes")
    for key in data:
        if key not in TOP_KEYS:
            raise SpecError(f"{key}: unknown key; known: {', '.join(TOP_KEYS)}")
    if data.get("sweep") != SPEC_VERSION:
        raise SpecError(f"sweep: the format version, must be {SPEC_VERSION}; got {data.get('sweep')!r}")
    imports = data.get("imports") or []
    if not isinstance(imports, list) or not all(isinstance(m, str) for m in imports):
        raise SpecError(f"imports: a list of module names, got {imports!r}")
    for module in imports:
        try:
            importlib.import_module(module)
        except Exception as exc:  # noqa: BLE001 - whatever a plugin raises, one line naming it
            raise SpecError(f"imports: cannot import {module!r}: {type(exc).__name__}: {exc}") from None
    base = data.get("base")
    if not isinstance(base, dict):
        raise SpecError(f"base: a mapping with at least scenario and controller, got {base!r}")
    for key in base:
        if key not in BASE_KEYS:
            raise SpecError(f"base.{key}: unknown key; known: {', '.join(BASE_KEYS)}")
    params = base.get("params") or {}
    plant = base.get("plant") or {}
    if not isinstance(params, dict):
        raise SpecError(f"base.params: a mapping TYPE.NAME: value, got {params!r}")
    if not isinstance(plant, dict):
        raise SpecError(f"base.plant: a mapping of plant settings, got {plant!r}")
    fixed = {k: base.get(k) for k in RUN_KEYS}
    for key, value in params.items():
        _check_key(str(key), f"base.params.{key}")
        if "." not in str(key) or str(key).startswith("plant."):
            raise SpecError(f"base.params.{key}: not a controller parameter (TYPE.NAME)")
        fixed[str(key)] = _check_param(str(key), value, f"base.params.{key}")
    for key, value in plant.items():
        _check_key(f"plant.{key}", f"base.plant.{key}")
        fixed[f"plant.{key}"] = value
    band = base.get("band", DEFAULT_BAND)
    band = _number(band, "base.band")
    if not band > 0:
        raise SpecError(f"base.band: must be positive, got {band!r}")

    axes = data.get("axes") or {}
    if not isinstance(axes, dict):
        raise SpecError(f"axes: a mapping of axis key to values, got {axes!r}")
    repeats = data.get("repeats", 1)
    if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
        raise SpecError(f"repeats: a whole number >= 1, got {repeats!r}")
    total = count_runs(axes, repeats)
    # An axis with no values makes the product 0, so each axis is bounded too: otherwise a 10^9
    # grid beside an empty list was made in memory before the sweep was found empty.
    for key, value in axes.items():
        n = _axis_length(value)
        if n is not None and n > MAX_RUNS:
            raise SpecError(f"axes.{key}: {n} values, more than the {MAX_RUNS} runs one sweep may have; "
                            f"split it into several specs")
    if total > MAX_RUNS:
        sizes = [f"{_axis_length(v)} {k}" for k, v in axes.items() if _axis_length(v) is not None]
        raise SpecError(f"the spec makes {total} runs ({' x '.join(sizes + [f'{repeats} repeats'])}), more "
                        f"than the {MAX_RUNS} one sweep may have; split it into several specs")
    axis_values = {}
    for key, value in axes.items():
        key = str(key)
        _check_key(key, f"axes.{key}")
        values = _axis_values(key, value)
        if "." in key and not key.startswith("plant."):
            values = [_check_param(key, v, f"axes.{key}") for v in values]
        axis_values[key] = values
    if repeats > 1 and ("plant.noise_seed" in axis_values or plant.get("noise_seed") is not None):
        raise SpecError("repeats: each repeat derives its own plant.noise_seed; do not also set plant.noise_seed")
    drop_late_events = data.get("drop_late_events", False)
    if not isinstance(drop_late_events, bool):
        raise SpecError(f"drop_late_events: true or false, got {drop_late_events!r}")
    for key in ("scenario", "controller"):
        if fixed[key] is None and key not in axis_values:
            raise SpecError(f"base.{key}: missing (give it in base or as an axis)")

    runs = []
    keys = list(axis_values)
    for point in itertools.product(*(axis_values[k] for k in keys)):
        values = dict(fixed, **dict(zip(keys, point)))
        labels = tuple(zip(keys, point))
        base_run = _resolve(values, band, keys, drop_late_events)
        for r in range(repeats):
            run = base_run
            if repeats > 1:
                seed = derived_seed(base_run.configuration(), r)
                run = dataclasses.replace(base_run, plant=tuple(sorted(dict(base_run.plant, noise_seed=seed).items())))
                labels_r = labels + (("repeat", r), ("seed", seed))
            else:
                labels_r = labels
            runs.append(dataclasses.replace(run, labels=labels_r))
    _check_runs(runs, axis_values)
    return Sweep(name=str(data.get("name") or Path(source).stem), axes=tuple(keys), repeats=repeats,
                 runs=tuple(runs), imports=tuple(imports), source=source)


def _where(key: str, axes) -> str:
    if key in axes:
        return f"axes.{key}"
    if key.startswith("plant."):
        return f"base.plant.{key[len('plant.'):]}"
    if "." in key:
        return f"base.params.{key}"
    return f"base.{key}"


def _resolve(values: dict, band: float, axes, drop_late_events: bool = False) -> RunSpec:
    """One run from the merged base and axis values (the checks that need the whole run)."""
    scenario, controller = values["scenario"], values["controller"]
    for key in ("scenario", "controller", "supervisor", "params_file"):
        v = values.get(key)
        if v is not None and not isinstance(v, str):
            raise SpecError(f"{_where(key, axes)}: a name, got {v!r}")
    try:
        sc = _scenario(scenario)
    except ValueError as exc:
        raise SpecError(f"{_where('scenario', axes)}: {' '.join(str(exc).split())}") from None
    try:
        controller_type(controller)
    except ValueError as exc:
        raise SpecError(f"{_where('controller', axes)}: {exc}") from None
    duration = values.get("duration")
    if duration is not None:
        duration = _number(duration, _where("duration", axes))
        if not duration > 0:
            raise SpecError(f"{_where('duration', axes)}: must be positive, got {duration!r}")
        lost = sc.events_after(duration)
        if lost and not drop_late_events:
            # As arm_launch and arm_experiment: a shortened run is not silently another scenario.
            raise SpecError(f"{_where('duration', axes)}: {duration:g} s ends {sc.name} before "
                            f"{describe_events(lost)}; give a longer duration, or drop_late_events: true")
    params, given = {}, {}
    for key, v in values.items():
        if "." in key and not key.startswith("plant.") and _applies(key, controller):
            name = key.partition(".")[2]
            if name in given:
                # mrac.forgetting and mrac2.forgetting: the row would be labelled by both, and
                # run with whichever came last.
                raise SpecError(f"{_where(given[name], axes)} and {_where(key, axes)} both set {name} of "
                                f"{controller}; a parameter may be set by one key only")
            given[name] = key
            params[name] = v
    plant = {key[len("plant."):]: v for key, v in values.items() if key.startswith("plant.") and v is not None}
    run = RunSpec(scenario=scenario, controller=controller, supervisor=values.get("supervisor"),
                  params_file=values.get("params_file"), duration=duration, band=band,
                  params=tuple(sorted(params.items())), plant=tuple(sorted(plant.items())))
    for key in plant:  # each setting alone first, so that the refusal names its key
        where = _where(f"plant.{key}", axes)
        alone = {key: plant[key]}
        if key == "sensor_noise" and "control_period" in plant:
            alone["control_period"] = plant["control_period"]
        try:
            if key in ("payload_mass", "payload_side"):
                if not _number(plant[key], where) > 0:
                    raise SpecError(f"{where}: must be positive, got {plant[key]!r}")
            else:
                plant_config(alone, sc.joints)
        except SpecError as exc:
            reason = str(exc).partition(": ")[2]
            raise SpecError(str(exc) if str(exc).startswith(where) else f"{where}: {reason}") from None
    plant_config(plant, sc.joints)
    try:
        scenario_for(sc, plant, duration)
    except SpecError as exc:
        key, _, reason = str(exc).partition(": ")
        raise SpecError(f"{_where(key, axes)}: {reason}") from None
    return run


def _check_runs(runs, axes) -> None:
    """Build each distinct controller set (and supervisor) once: cross-field and file errors before any run."""
    from .experiment import check_supervisor  # same layer; experiment imports no sweep module
    from .run_checks import check_params_file

    for key in axes:
        if "." in key and not key.startswith("plant.") and not any(_applies(key, r.controller) for r in runs):
            raise SpecError(f"axes.{key}: no run's controller is a {key.partition('.')[0]}")
    seen = set()
    for run in runs:
        probe = (run.controller, run.params, run.params_file, run.n_joints(), run.supervisor,
                 dict(run.plant).get("control_period"))
        if probe in seen:
            continue
        seen.add(probe)
        if run.params_file is not None and not Path(run.params_file).is_file():
            raise SpecError(f"params_file: {run.params_file} not found")
        try:
            check_params_file(run.params_file)   # as arm_launch and arm_experiment check it
        except ValueError as exc:
            raise SpecError(f"params_file: {' '.join(str(exc).split())}") from None
        period = run.plant_config().control_period
        try:
            build_controllers(run.controller, joint_names(run.n_joints()), period, run.params_file, dict(run.params))
        except ValueError as exc:
            raise SpecError(f"{run.controller}: {' '.join(str(exc).split())}") from None
        try:
            check_supervisor(run.supervisor, [run.controller], [run.load_scenario()], run.plant_config(),
                             run.params_file)
        except ValueError as exc:
            raise SpecError(f"supervisor: {' '.join(str(exc).split())}") from None
