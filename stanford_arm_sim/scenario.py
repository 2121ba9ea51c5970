"""Scenarios as data: a reference trajectory sampled at T plus timed plant events.

A scenario file (YAML, in ``stanford_arm_sim/scenarios/``) names a start pose,
an optional learning-signal preamble, a list of motion segments (see
:mod:`.trajectories`) and events (``grasp``, ``release``, ``power_failure``).
Times in the file are seconds from the start of the run; the preamble, when
present, is part of the run and shifts nothing else.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from . import trajectories
from .dh import STANFORD_DH
from .kinematics import inverse_position
from arm_interfaces.signals import ReferencePoint
from arm_interfaces.yaml_io import InputError, load_yaml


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

    def __getstate__(self) -> dict:
        # Without the checked reference parse_scenario hands on (up to 26 MB for an hour's run): a
        # pickled or copied scenario computes its own.
        state = dict(self.__dict__)
        state.pop("_checked_reference", None)
        return state

    def steps(self, period: float) -> int:
        """Number of control steps N: states 0..N are published, commands 0..N-1."""
        return int(round(self.duration / period))

    def reference(self, period: float) -> Reference:
        """y_d, y'_d, y''_d at t_k = k T for k = 0 .. N+1."""
        # parse_scenario computed this one to check it: handed to the first caller at that period
        # (and then forgotten, so no two callers ever share its arrays).
        handoff = self.__dict__.pop("_checked_reference", None)
        if handoff is not None and handoff[0] == period:
            return handoff[1]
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

    def events_after(self, duration: float) -> tuple[dict, ...]:
        """The events a run cut to ``duration`` seconds never reaches (their specs)."""
        return tuple(ev for ev in self.events_spec if ev["time"] > duration)


def describe_events(events) -> str:
    """``grasp at 2.4 s, power_failure at 3 s``: events by type and time, for messages."""
    return ", ".join(f"{ev['type']} at {ev['time']:g} s" for ev in events)


SCENARIO_DIR = "scenarios"


def _scenario_files() -> dict[str, Path]:
    return dict(_bundled_files())


@lru_cache(maxsize=1)
def _bundled_files() -> tuple[tuple[str, Path], ...]:
    # Package data: listed once per process (the listing was about a tenth of a scenario's load).
    root = resources.files("stanford_arm_sim") / SCENARIO_DIR
    return tuple((Path(str(p)).stem, Path(str(p))) for p in root.iterdir() if str(p).endswith(".yaml"))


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
        data = load_yaml(path, "scenario")
    except InputError as exc:
        raise ScenarioError(str(exc)) from None
    return parse_scenario(data, source=str(path))


# The longest run a scenario may ask for: one hour (the arm_sim ``duration`` range).
MAX_DURATION = 3600.0
_EVENT_KEYS = {"grasp": {"mass", "side"}, "release": set(), "power_failure": {"samples"}}
_TOP_KEYS = ("name", "description", "excites", "duration", "start", "start_cartesian", "initial_position",
             "initial_cartesian", "preamble", "segments", "events")
# Per segment type: its vector arguments (one number or one per joint) and scalar ones.
_SEGMENT_ARGS = {
    "hold": ((), ()),
    "quintic": (("to",), ()),
    "quartic": (("to",), ()),
    "parabolic": (("to",), ()),
    "cosine": (("amplitude", "frequency"), ()),
    "step": (("to",), ("at", "natural_frequency")),
    # sines: m angular frequencies, and m amplitudes (every joint) or one row of m per joint.
    "sines": ((), ()),
    # cartesian_parabola: the tool's end point in the base frame (m) and the vertex height (m).
    "cartesian_parabola": ((), ("height",)),
}
_SINES_KEYS = ("angular_frequency", "amplitude")
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")


def _is_number(value) -> bool:
    # YAML's true/false and quoted text are not numbers, whatever float() makes of them.
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _text_hint(value) -> str:
    try:
        float(value)
    except (TypeError, ValueError):
        return ""
    if isinstance(value, str):
        # PyYAML (YAML 1.1) reads 1e9 as text: a float needs a dot and a signed exponent.
        return " (text, not a number; YAML numbers are written like 1.5 or 1.0e+3)"
    return ""


def parse_scenario(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario mapping and build the :class:`Scenario`.

    Every refusal is a :class:`ScenarioError` naming ``source`` and the key at
    fault. Numbers must be YAML numbers (not text, not booleans) and finite;
    the duration is at most :data:`MAX_DURATION`; unknown keys are refused
    (a misspelt optional key would otherwise be ignored); every pose the
    scenario names and the whole reference stay inside the joint limits.
    """
    def fail(msg):
        raise ScenarioError(f"{source}: {msg}")

    def number(value, what):
        if not _is_number(value) or not math.isfinite(float(value)):
            fail(f"{what} must be a finite number, got {value!r}{_text_hint(value)}")
        return float(value)

    def vector(value, what, n, scalar_ok=True):
        items = value.tolist() if isinstance(value, np.ndarray) else value
        if isinstance(items, (list, tuple)):
            if len(items) != n or not all(_is_number(x) and math.isfinite(float(x)) for x in items):
                fail(f"{what} must be {'one number or ' if scalar_ok else ''}{n} finite numbers "
                     f"(one per joint), got {value!r}")
            return np.array([float(x) for x in items])
        if scalar_ok and _is_number(items) and math.isfinite(float(items)):
            return np.full(n, float(items))
        fail(f"{what} must be {'one number or ' if scalar_ok else ''}{n} finite numbers (one per joint), "
             f"got {value!r}")

    def numbers(value, what):
        """A list of finite numbers, or a list of such lists (as plain floats)."""
        items = value.tolist() if isinstance(value, np.ndarray) else value
        if isinstance(items, (list, tuple)) and items and all(isinstance(x, (list, tuple)) for x in items):
            return [numbers(x, what) for x in items]
        if not isinstance(items, (list, tuple)) or not items or \
                not all(_is_number(x) and math.isfinite(float(x)) for x in items):
            fail(f"{what} must be a non-empty list of finite numbers (or of such lists), got {value!r}")
        return [float(x) for x in items]

    def text(key, required=False):
        value = data.get(key)
        if value is None and not required:
            return ""
        if not isinstance(value, str) or not value.strip():
            fail(f"{key} must be a non-blank line of text, got {value!r}")
        return value.strip().splitlines()[0].strip()

    def duration_of(value, what, allow_zero=False):
        x = number(value, what)
        if not (x >= 0 if allow_zero else x > 0):
            fail(f"{what} must be {'>= 0' if allow_zero else 'positive'}, got {value!r}")
        if x > MAX_DURATION:
            fail(f"{what} must be at most {MAX_DURATION:g} s, got {value!r}")
        return x

    def keys_of(mapping, allowed, what):
        unknown = [k for k in mapping if k not in allowed]
        if unknown:
            fail(f"{what}unknown key {unknown[0]!r}; allowed: {', '.join(allowed) or 'none'}")

    if not isinstance(data, dict):
        fail("a scenario is a mapping with keys name, duration, start, segments")
    keys_of(data, _TOP_KEYS, "")
    for key in ("name", "duration", "segments"):
        if key not in data:
            fail(f"missing key {key!r}")
    name = text("name", required=True)
    if not _NAME.match(name):
        fail(f"name must be letters, digits, '_', '-' and '.' (it names the output folder), got {name!r}")
    description = text("description")
    excites = text("excites")
    if "start_cartesian" in data:
        if "start" in data:
            fail("give start (joint values) or start_cartesian (tool position, m), not both")
        cart = vector(data["start_cartesian"], "start_cartesian", 3, scalar_ok=False)
        try:
            data = dict(data, start=inverse_position(cart))
        except ValueError as exc:
            fail(f"start_cartesian: {exc}")
    if "start" not in data:
        fail("missing key 'start' (joint values) or 'start_cartesian' (tool position, m)")
    start = vector(data["start"], "start", 3, scalar_ok=False)
    joints = start.size
    names = [link.name for link in STANFORD_DH[:joints]]
    lower = np.array([link.lower for link in STANFORD_DH[:joints]])
    upper = np.array([link.upper for link in STANFORD_DH[:joints]])

    def within_limits(q, what):
        for i, (value, low, high) in enumerate(zip(q, lower, upper)):
            if not low <= value <= high:
                side = f"below its lower limit {low:.6g}" if value < low else f"above its upper limit {high:.6g}"
                unit = "m" if STANFORD_DH[i].kind == "prismatic" else "rad"
                fail(f"{what}: {names[i]} = {value:.6g} {unit} is {side} {unit}")

    within_limits(start, "start")
    duration = duration_of(data["duration"], "duration")
    if not isinstance(data["segments"], list):
        fail(f"segments must be a list of segments, got {data['segments']!r}")
    segments = []
    for i, seg in enumerate(data["segments"]):
        if not isinstance(seg, dict):
            fail(f"segment {i}: a segment is a mapping with type, duration and arguments, got {seg!r}")
        seg = dict(seg)
        kind = seg.pop("type", None)
        if not isinstance(kind, str) or kind not in trajectories.PRIMITIVES:
            fail(f"segment {i}: type must be one of {sorted(trajectories.PRIMITIVES)}, got {kind!r}")
        what = f"segment {i} ({kind})"
        if "duration" not in seg:
            fail(f"{what}: duration missing")
        seg_duration = duration_of(seg.pop("duration"), f"{what}: duration")
        if kind == "sines":
            keys_of(seg, _SINES_KEYS, f"{what}: ")
            args = {}
            for key in _SINES_KEYS:
                if key not in seg:
                    fail(f"{what}: missing key {key!r}")
                args[key] = numbers(seg[key], f"{what}: sines {key!r}")
            try:   # the shapes, and positive frequencies, as the primitive checks them
                trajectories.sines(np.zeros(joints), np.zeros(1), seg_duration, **args)
            except ValueError as exc:
                fail(f"{what}: {exc}")
            segments.append({"type": kind, "duration": seg_duration, "args": args})
            continue
        vectors, scalars = _SEGMENT_ARGS[kind]
        allowed = list(vectors + scalars)
        if kind == "cartesian_parabola":
            allowed.append("end_cartesian")
        if "to" in vectors:
            allowed.append("to_cartesian")
        if "frequency" in vectors:
            allowed.append("cycles")
        keys_of(seg, allowed, f"{what}: ")
        if "to_cartesian" in seg:
            if "to" in seg:
                fail(f"{what}: give to or to_cartesian, not both")
            cart = vector(seg.pop("to_cartesian"), f"{what}: to_cartesian", 3, scalar_ok=False)
            try:
                seg["to"] = inverse_position(cart)
            except ValueError as exc:
                fail(f"{what}: {exc}")
        if "cycles" in seg:
            if "frequency" in seg:
                fail(f"{what}: give frequency or cycles, not both")
            # Whole cycles return a cosine segment to rest exactly at its end.
            seg["frequency"] = vector(seg.pop("cycles"), f"{what}: cycles", joints) / seg_duration
        args = {}
        for key in vectors:
            if key not in seg:
                fail(f"{what}: missing key {key!r}" + (" (or 'cycles')" if key == "frequency" else ""))
            args[key] = vector(seg[key], f"{kind} {key!r}", joints)
        for key in scalars:
            if key not in seg:
                fail(f"{what}: missing key {key!r}")
            args[key] = number(seg[key], f"{what}: {key}")
        if kind == "cartesian_parabola":
            if "end_cartesian" not in seg:
                fail(f"{what}: missing key 'end_cartesian'")
            args["end_cartesian"] = vector(seg["end_cartesian"], f"{what}: end_cartesian", 3, scalar_ok=False)
        if kind == "step" and not args["natural_frequency"] > 0:
            fail(f"{what}: step 'natural_frequency' must be positive, got {seg['natural_frequency']!r}")
        if kind == "step" and not 0 <= args["at"] <= seg_duration:
            fail(f"{what}: at must be within the segment [0, {seg_duration:g}], got {seg['at']!r}")
        if "to" in args:
            within_limits(args["to"], f"{what}: to")
        segments.append({"type": kind, "duration": seg_duration,
                         "args": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in args.items()}})
    pre = data.get("preamble", {}) or {}
    if not isinstance(pre, dict):
        fail(f"preamble must be a mapping with duration and amplitude, got {pre!r}")
    keys_of(pre, ("duration", "amplitude"), "preamble: ")
    preamble = duration_of(pre.get("duration", 0.0), "preamble duration", allow_zero=True)
    amplitude = vector(pre.get("amplitude", [0.01, 0.01, 0.005]), "preamble amplitude", joints)
    initial = data.get("initial_position")
    if initial is not None and "initial_cartesian" in data:
        fail("give initial_position or initial_cartesian, not both")
    if initial is None and "initial_cartesian" in data:
        cart = vector(data["initial_cartesian"], "initial_cartesian", 3, scalar_ok=False)
        try:
            initial = inverse_position(cart)
        except ValueError as exc:
            fail(f"initial_cartesian: {exc}")
    initial = start.copy() if initial is None else vector(initial, "initial_position", joints, scalar_ok=False)
    within_limits(initial, "initial_position")
    events = []
    if not isinstance(data.get("events", []) or [], list):
        fail(f"events must be a list of events, got {data['events']!r}")
    for i, ev in enumerate(data.get("events", []) or []):
        if not isinstance(ev, dict):
            fail(f"event {i}: an event is a mapping with type and time, got {ev!r}")
        kind = ev.get("type")
        if not isinstance(kind, str) or kind not in _EVENT_KEYS:
            fail(f"event {i}: type must be one of {sorted(_EVENT_KEYS)}, got {kind!r}")
        keys_of(ev, ["type", "time", *sorted(_EVENT_KEYS[kind])], f"event {i} ({kind}): ")
        missing = _EVENT_KEYS[kind] - set(ev)
        if missing or "time" not in ev:
            fail(f"event {i} ({kind}): missing {sorted(missing | ({'time'} - set(ev)))}")
        time = number(ev["time"], f"event {i} ({kind}): time")
        if not 0 <= time <= duration:
            fail(f"event {i} ({kind}): time {ev['time']} outside the run [0, {duration}]")
        event = {"type": kind, "time": time}
        if kind == "grasp":
            event["mass"] = number(ev["mass"], f"event {i} (grasp): mass")
            event["side"] = number(ev["side"], f"event {i} (grasp): side")
            if not (event["mass"] > 0 and event["side"] > 0):
                fail(f"event {i} (grasp): mass and side must be positive, got {ev['mass']!r}, {ev['side']!r}")
        if kind == "power_failure":
            samples = ev["samples"]
            if not (isinstance(samples, int) and not isinstance(samples, bool) and 1 <= samples <= 10**6):
                fail(f"event {i} (power_failure): samples must be a whole number in 1..1000000, got {samples!r}")
            event["samples"] = samples
        events.append(event)
    scenario = Scenario(
        name=name, description=description, duration=duration, joints=joints, start=start,
        initial_position=initial, preamble=preamble, preamble_amplitude=np.array(amplitude),
        segments=tuple(segments), events_spec=tuple(events), source=source, excites=excites)
    # The whole reference, as sampled at the default period, must be finite and reachable.
    with np.errstate(all="ignore"):
        try:
            checked = scenario.reference(0.01)
        except (TypeError, ValueError) as exc:
            fail(f"bad segment arguments: {exc}")
    ref = checked.position
    bad = ~(np.isfinite(ref) & (ref >= lower - 1e-9) & (ref <= upper + 1e-9))
    if bad.any():
        k, j = (int(x) for x in np.argwhere(bad)[0])
        fail(f"the reference leaves the joint limits at t = {k * 0.01:.2f} s ({_piece_at(scenario, k * 0.01)}): "
             f"{names[j]} = {ref[k, j]:.6g}, limits [{lower[j]:.6g}, {upper[j]:.6g}]")
    # The reference checked is what a run at the default period computes first (the plant's).
    object.__setattr__(scenario, "_checked_reference", (0.01, checked))
    return scenario


def _piece_at(scenario: Scenario, t: float) -> str:
    """Which part of the scenario's timeline ``t`` falls in, for messages."""
    t0 = 0.0
    if scenario.preamble > 0:
        if t < scenario.preamble:
            return "preamble"
        t0 = scenario.preamble
    for i, seg in enumerate(scenario.segments):
        if t < t0 + seg["duration"]:
            return f"segment {i} ({seg['type']})"
        t0 += seg["duration"]
    return "after the last segment"
