"""Scenarios as data: a reference trajectory sampled at T plus timed plant events.

A scenario file (YAML, in ``stanford_arm_sim/scenarios/``) names a start pose,
an optional learning-signal preamble, a list of motion segments (see
:mod:`.trajectories`) and events (``grasp``, ``release``, ``power_failure``).
Times in the file are seconds from the start of the run; the preamble, when
present, is part of the run and shifts nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from . import trajectories
from .kinematics import inverse_position
from arm_interfaces.signals import ReferencePoint


class ScenarioError(ValueError):
    """A scenario that cannot be loaded; the message says what to fix."""


@dataclass(frozen=True)
class Event:
    """A plant event at sample ``k``: grasp (mass, side), release, power_failure (samples)."""

    k: int
    kind: str
    mass: float = 0.0
    side: float = 0.0
    samples: int = 0


@dataclass(frozen=True)
class Reference:
    """The sampled reference: row k is sample k; there is one row past the last step."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def point(self, k: int) -> ReferencePoint:
        k = min(k, len(self.position) - 1)
        return ReferencePoint(self.position[k], self.velocity[k], self.acceleration[k])


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration: float
    joints: int
    start: np.ndarray
    initial_position: np.ndarray
    preamble: float
    preamble_amplitude: np.ndarray
    segments: tuple = ()
    events_spec: tuple = ()
    source: str = ""
    excites: str = ""
    extra: dict = field(default_factory=dict)

    def steps(self, period: float) -> int:
        """Number of control steps N: states 0..N are published, commands 0..N-1."""
        return int(round(self.duration / period))

    def reference(self, period: float) -> Reference:
        """y_d, y'_d, y''_d at t_k = k T for k = 0 .. N+1."""
        n_samples = self.steps(period) + 2
        t = np.arange(n_samples) * period
        pos = np.empty((n_samples, self.joints))
        vel = np.empty_like(pos)
        acc = np.empty_like(pos)
        q0 = self.start.copy()
        t0 = 0.0
        pieces = []
        if self.preamble > 0:
            pieces.append(("learning_signal", self.preamble, {"amplitude": self.preamble_amplitude}))
        pieces += [(seg["type"], seg["duration"], seg["args"]) for seg in self.segments]
        filled = np.zeros(n_samples, dtype=bool)
        for kind, duration, args in pieces:
            fn = trajectories.learning_signal if kind == "learning_signal" else trajectories.PRIMITIVES[kind]
            mask = (t >= t0 - 1e-12) & (t < t0 + duration - 1e-12) & ~filled
            p, v, a = fn(q0, t[mask] - t0, duration, **args)
            pos[mask], vel[mask], acc[mask] = p, v, a
            filled |= mask
            end = fn(q0, np.array([duration]), duration, **args)[0][0]
            q0 = end
            t0 += duration
        rest = ~filled
        pos[rest], vel[rest], acc[rest] = q0, 0.0, 0.0
        return Reference(pos, vel, acc)

    def events(self, period: float) -> tuple[Event, ...]:
        out = []
        for ev in self.events_spec:
            k = int(round(ev["time"] / period))
            out.append(Event(k=k, kind=ev["type"], mass=float(ev.get("mass", 0.0)),
                             side=float(ev.get("side", 0.0)), samples=int(ev.get("samples", 0))))
        return tuple(sorted(out, key=lambda e: e.k))


SCENARIO_DIR = "scenarios"


def _scenario_files() -> dict[str, Path]:
    root = resources.files("stanford_arm_sim") / SCENARIO_DIR
    return {Path(str(p)).stem: Path(str(p)) for p in root.iterdir() if str(p).endswith(".yaml")}


def list_scenarios() -> list[tuple[str, str]]:
    """(name, one-line description) of every bundled scenario, sorted by name."""
    return [(name, load_scenario(name).description) for name in sorted(_scenario_files())]


def load_scenario(name_or_path: str) -> Scenario:
    """A bundled scenario by name, or a scenario file by path."""
    files = _scenario_files()
    if name_or_path in files:
        path = files[name_or_path]
    else:
        path = Path(name_or_path)
        if path.suffix not in (".yaml", ".yml") or not path.is_file():
            raise ScenarioError(
                f"unknown scenario {name_or_path!r}; known: {', '.join(sorted(files))} (or a path to a .yaml file)")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None
    return parse_scenario(data, source=str(path))


_EVENT_KEYS = {"grasp": {"mass", "side"}, "release": set(), "power_failure": {"samples"}}


def parse_scenario(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario mapping and build the :class:`Scenario`."""
    def fail(msg):
        raise ScenarioError(f"{source}: {msg}")

    def number(value, what):
        try:
            x = float(value)
        except (TypeError, ValueError):
            x = float("nan")
        if not np.isfinite(x):
            fail(f"{what} must be a finite number, got {value!r}")
        return x

    if not isinstance(data, dict):
        fail("a scenario is a mapping with keys name, duration, start, segments")
    for key in ("name", "duration", "segments"):
        if key not in data:
            fail(f"missing key {key!r}")
    if "start_cartesian" in data:
        try:
            data = dict(data, start=inverse_position(data["start_cartesian"]))
        except ValueError as exc:
            fail(f"start_cartesian: {exc}")
    if "start" not in data:
        fail("missing key 'start' (joint values) or 'start_cartesian' (tool position, m)")
    try:
        start = np.asarray(data["start"], dtype=float)
    except (TypeError, ValueError):
        start = np.full(1, np.nan)
    joints = start.size
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        fail(f"start must be 3 finite joint values, got {data['start']!r}")
    duration = number(data["duration"], "duration")
    if not duration > 0:
        fail(f"duration must be positive, got {data['duration']!r}")
    if not isinstance(data["segments"], list):
        fail(f"segments must be a list of segments, got {data['segments']!r}")
    segments = []
    for i, seg in enumerate(data["segments"]):
        if not isinstance(seg, dict):
            fail(f"segment {i}: a segment is a mapping with type, duration and arguments, got {seg!r}")
        seg = dict(seg)
        kind = seg.pop("type", None)
        if kind not in trajectories.PRIMITIVES:
            fail(f"segment {i}: type must be one of {sorted(trajectories.PRIMITIVES)}, got {kind!r}")
        seg_duration = number(seg.pop("duration", 0.0), f"segment {i} ({kind}): duration")
        if not seg_duration > 0:
            fail(f"segment {i} ({kind}): duration must be positive")
        if "cycles" in seg:
            # Whole cycles return a cosine segment to rest exactly at its end.
            seg["frequency"] = np.asarray(seg.pop("cycles"), dtype=float) / seg_duration
        if "to_cartesian" in seg:
            try:
                seg["to"] = inverse_position(seg.pop("to_cartesian")).tolist()
            except ValueError as exc:
                fail(f"segment {i} ({kind}): {exc}")
        segments.append({"type": kind, "duration": seg_duration, "args": seg})
    pre = data.get("preamble", {}) or {}
    if not isinstance(pre, dict):
        fail(f"preamble must be a mapping with duration and amplitude, got {pre!r}")
    preamble = number(pre.get("duration", 0.0), "preamble duration")
    amplitude = np.asarray(pre.get("amplitude", [0.01, 0.01, 0.005]), dtype=float)
    if amplitude.shape not in ((), (joints,)) or not np.all(np.isfinite(amplitude)):
        fail(f"preamble amplitude must be one number or {joints} finite values, got {pre.get('amplitude')!r}")
    amplitude = np.broadcast_to(amplitude, (joints,))
    if preamble < 0:
        fail("preamble duration must be >= 0")
    initial = data.get("initial_position")
    if initial is None and "initial_cartesian" in data:
        try:
            initial = inverse_position(data["initial_cartesian"])
        except ValueError as exc:
            fail(f"initial_cartesian: {exc}")
    try:
        initial = start.copy() if initial is None else np.asarray(initial, dtype=float)
    except (TypeError, ValueError):
        initial = np.full(1, np.nan)
    if initial.shape != (joints,) or not np.all(np.isfinite(initial)):
        fail(f"initial_position must be {joints} finite values")
    events = []
    if not isinstance(data.get("events", []) or [], list):
        fail(f"events must be a list of events, got {data['events']!r}")
    for i, ev in enumerate(data.get("events", []) or []):
        if not isinstance(ev, dict):
            fail(f"event {i}: an event is a mapping with type and time, got {ev!r}")
        kind = ev.get("type")
        if kind not in _EVENT_KEYS:
            fail(f"event {i}: type must be one of {sorted(_EVENT_KEYS)}, got {kind!r}")
        missing = _EVENT_KEYS[kind] - set(ev)
        if missing or "time" not in ev:
            fail(f"event {i} ({kind}): missing {sorted(missing | ({'time'} - set(ev)))}")
        if not 0 <= number(ev["time"], f"event {i} ({kind}): time") <= duration:
            fail(f"event {i} ({kind}): time {ev['time']} outside the run [0, {duration}]")
        if kind == "grasp" and not (number(ev["mass"], f"event {i} (grasp): mass") > 0
                                    and number(ev["side"], f"event {i} (grasp): side") > 0):
            fail(f"event {i} (grasp): mass and side must be positive, got {ev['mass']!r}, {ev['side']!r}")
        if kind == "power_failure" and not (isinstance(ev["samples"], int) and not isinstance(ev["samples"], bool)
                                            and ev["samples"] >= 1):
            fail(f"event {i} (power_failure): samples must be a whole number >= 1, got {ev['samples']!r}")
        events.append(dict(ev))
    scenario = Scenario(
        name=str(data["name"]), description=str(data.get("description", "")).strip().splitlines()[0]
        if data.get("description") else "", duration=duration, joints=joints, start=start,
        initial_position=initial, preamble=preamble, preamble_amplitude=np.array(amplitude),
        segments=tuple(segments), events_spec=tuple(events), source=source,
        excites=str(data.get("excites", "")))
    try:
        scenario.reference(0.01)
    except (TypeError, ValueError) as exc:
        fail(f"bad segment arguments: {exc}")
    return scenario
