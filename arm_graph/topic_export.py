"""Every topic of a bag as a table pandas, PlotJuggler or a spreadsheet loads: CSV and Parquet.

One row per message, in log-time order. The first columns are ``t``, the
simulated time of the message in seconds (its header stamp t_k = k T; for
``/clock`` its value; for a message without a header the last ``/clock``
recorded before it, which in a bag on simulated time is its log time) and
``log_time_ns``, the bag's log time. Then one column per field: nested
fields joined with ``.``, arrays by index, ``diagnostic_msgs/KeyValue`` lists
by key (``status.0.values.power``), and the arrays that run parallel to a
message's joint names (``sensor_msgs/JointState``'s ``name``,
``trajectory_msgs/JointTrajectory``'s ``joint_names``) by joint:
``joint_2.effort``, ``points.0.joint_2.positions``. So a column means one
joint in every row, also on ``/joint_commands``, where each controller sends
its own joint (and on ``/supervisor/settled``, where ``joint_2.position`` is the
supervisor's score for joint 2, without a unit). ``/arm_status/values`` (header-less numbers) is exported by the
field names of the layout the bag's run description (``/arm_run``) records:
``sample``, ``power``, ``load``, with ``t`` = sample x T; a controller's
``/<node>/status/values`` by the names of the layout it latched on
``/<node>/status/layout``: ``sample``, ``command.<joint>``, then its diagnostics
record's fields (``variant``, ``a1``, ...), each with its unit (``q``, ``v`` and
``u`` resolved to the joint's units; the others as
:mod:`arm_interfaces.diagnostics` writes them). ``/arm_status`` and a controller's
``/<node>/status`` have one row per message: they are sent on change (and once
a second of simulated time), so each row's values hold until the next row.
The latched ``/reference/trajectory`` (a whole run's reference) has one row per
point: ``t`` its time from the start, ``point`` its index, ``joint_2.positions``,
``joint_2.velocities``, ``joint_2.accelerations``.

The CSV writes floats as the shortest text that parses back to the same
double. The Parquet file beside it holds the same columns, typed, with each
column's unit in its field metadata (``unit``: ``s``, ``rad``, ``m/s``,
``N m``, ``V`` for the efforts of a run on the DC-motor actuator, ...) and all
of them in the schema metadata, under ``units`` and under ``PANDAS_ATTRS``,
which pandas reads back as ``DataFrame.attrs["units"]``.
"""
from __future__ import annotations

import bisect
import csv
import json
import math
import os
from pathlib import Path

from arm_interfaces import topics
from stanford_arm_sim.dh import STANFORD_DH

from .bag_analysis import controller_layouts, node_parameters

# The fields that carry joint values, and their unit per joint kind; the effort's depends on the actuator.
_UNITS = {
    "revolute": {"position": "rad", "positions": "rad", "velocity": "rad/s", "velocities": "rad/s",
                 "accelerations": "rad/s^2", "effort": "N m"},
    "prismatic": {"position": "m", "positions": "m", "velocity": "m/s", "velocities": "m/s",
                  "accelerations": "m/s^2", "effort": "N"},
}
_FIXED_UNITS = {"t": "s", "log_time_ns": "ns"}
JOINT_KINDS = {link.name: link.kind for link in STANFORD_DH}


def _is_key_value(v) -> bool:
    return getattr(v, "__slots__", None) is not None and list(v.__slots__) == ["key", "value"]


def _is_message(v) -> bool:
    return hasattr(v, "__slots__") and not isinstance(v, (str, int, float, bool))


def _names(message) -> list[str] | None:
    """The joint names the arrays of ``message`` run parallel to (None: it has none)."""
    for field in ("name", "joint_names"):
        names = getattr(message, field, None)
        if isinstance(names, (list, tuple)) and names and all(isinstance(n, str) for n in names):
            return list(names)
    return None


def _flatten(value, prefix: str, row: dict, names: list[str] | None) -> None:
    if isinstance(value, (bytes, bytearray)):
        row[prefix] = value.hex()
    elif isinstance(value, (list, tuple)):
        if value and all(_is_key_value(v) for v in value):
            for kv in value:
                row[f"{prefix}.{kv.key}"] = kv.value
        elif names and len(value) == len(names) and all(isinstance(v, (int, float)) for v in value):
            head, _, field = prefix.rpartition(".")
            for joint, v in zip(names, value):
                row[f"{head}.{joint}.{field}" if head else f"{joint}.{field}"] = v
        else:
            for i, v in enumerate(value):
                _flatten(v, f"{prefix}.{i}", row, names)
    elif _is_message(value):
        mine = _names(value)
        for name in value.__slots__:
            if mine is not None and name in ("name", "joint_names"):
                continue   # the joint names are in the column names
            _flatten(getattr(value, name), f"{prefix}.{name}" if prefix else name, row, mine or names)
    else:
        row[prefix] = value


def flat_row(message) -> dict:
    """One decoded message as ``{field.path: value}``, joint arrays by joint name (``joint_2.effort``)."""
    row: dict = {}
    _flatten(message, "", row, None)
    return row


def _stamp_ns(message) -> int | None:
    stamp = getattr(getattr(message, "header", None), "stamp", None)
    if stamp is None:
        stamp = getattr(message, "clock", None)
    if stamp is None or not hasattr(stamp, "nanosec"):
        return None
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def unit_of(column: str, effort_unit: dict[str, str]) -> str:
    """The unit of an exported column ('' when it has none)."""
    if column in _FIXED_UNITS:
        return _FIXED_UNITS[column]
    parts = column.split(".")
    if len(parts) >= 2 and parts[-2] in JOINT_KINDS:
        joint, field = parts[-2], parts[-1]
        if field == "effort":
            return effort_unit.get(joint, "")
        return _UNITS[JOINT_KINDS[joint]].get(field, "")
    if parts[-2:] == ["stamp", "sec"]:
        return "s"
    if parts[-2:] == ["stamp", "nanosec"]:
        return "ns"
    return ""


def effort_units(bag: dict) -> dict[str, str]:
    """joint -> unit of its effort: the joint torque (N m, N on the prismatic joint), or the armature
    voltage (V) when the simulator ran its DC-motor actuator (``actuator`` parameter)."""
    actuator = node_parameters(bag).get(topics.SIM_NODE, {}).get("actuator")
    return {j: "V" if actuator == "dc_motor" else _UNITS[kind]["effort"] for j, kind in JOINT_KINDS.items()}


def _layout_units(layout, effort_unit: dict[str, str]) -> dict[str, str]:
    """column -> unit of a controller's values: the layout's, with the joint units ``q``, ``v``
    and ``u`` (a command's, or a one-joint law's field) written out for its joint."""
    out = {}
    for name, unit, _ in layout.fields:
        joint = name.split(".", 1)[1] if name.startswith("command.") else (
            layout.joints[0] if len(layout.joints) == 1 else None)
        kind = JOINT_KINDS.get(joint)
        if kind is not None and unit in ("q", "v", "u"):
            unit = {"q": _UNITS[kind]["position"], "v": _UNITS[kind]["velocity"], "u": effort_unit.get(joint, "")}[unit]
        out[name] = "" if unit == "bool" else unit
    return out


def topic_file_name(topic: str, suffix: str = ".csv") -> str:
    return topic.strip("/").replace("/", "__") + suffix


def _text(v) -> str:
    if v is None:
        return ""
    return repr(v) if isinstance(v, float) else str(v)


def _values_layout(bag: dict) -> tuple[list[str], int] | None:
    """(field names, control period in ns) of ``/arm_status/values`` from the bag's last run
    description, None if it has none that reads."""
    import json

    for _, m in reversed(bag.get(topics.ARM_RUN, [])):
        try:
            d = json.loads(m.data)
            return [f["name"] for f in d["values"]["fields"]], int(d["control_period_ns"])
        except (ValueError, KeyError, TypeError, AttributeError):
            continue
    return None


def _value_rows(bag: dict, names: list[str], period_ns: int, topic: str = topics.ARM_VALUES,
                kinds: list[str] | None = None) -> list[dict]:
    """One row per message by the layout's ``names``; with ``kinds`` (a controller's layout) each
    number as its kind's value (an int, a flag as a bool), a float as it came."""
    cast = [{"int": int, "count": int, "bool": bool}.get(k) for k in kinds] if kinds else None
    rows = []
    for log_time, m in bag[topic]:
        data = list(m.data)
        if cast and len(data) == len(cast) and all(
                c is None or (v == int(v) if math.isfinite(v) else False) for c, v in zip(cast, data)):
            data = [v if c is None else c(int(v)) for c, v in zip(cast, data)]
        if len(data) == len(names) and names[0] == "sample":
            t = data[0] * period_ns / 1e9
            rows.append({"t": t, "log_time_ns": log_time, **dict(zip(names, data))})
        else:   # not the layout's (not the simulator's): exported as it came
            rows.append({"t": None, "log_time_ns": log_time, **flat_row(m)})
    return rows


def _trajectory_rows(bag: dict, topic: str) -> list[dict]:
    """A whole trajectory a row per point (the latched ``/reference/trajectory`` holds a run: a
    column per point and joint would make one row millions of columns wide): ``t`` its
    ``time_from_start``, ``point`` its index, then each joint's positions, velocities and
    accelerations."""
    rows = []
    for log_time, m in bag[topic]:
        for i, pt in enumerate(m.points):
            row = {"t": pt.time_from_start.sec + pt.time_from_start.nanosec / 1e9, "log_time_ns": log_time, "point": i}
            for what in ("positions", "velocities", "accelerations"):
                row.update((f"{j}.{what}", v) for j, v in zip(m.joint_names, getattr(pt, what)))
            rows.append(row)
    return rows


def _rows(bag: dict, topic: str, clock: list[tuple[int, int]]) -> list[dict]:
    if topic == topics.REFERENCE_TRAJECTORY:
        return _trajectory_rows(bag, topic)
    if topic == topics.ARM_VALUES:
        layout = _values_layout(bag)
        if layout is not None:
            return _value_rows(bag, *layout)
    if topic.endswith("/status/values"):
        layout, run = controller_layouts(bag).get(topic[1:-len("/status/values")]), _values_layout(bag)
        if layout is not None and run is not None:
            return _value_rows(bag, list(layout.names), run[1], topic, [f[2] for f in layout.fields])
    clock_times = [c[0] for c in clock]
    rows = []
    for log_time, m in bag[topic]:
        t_ns = _stamp_ns(m)
        if t_ns is None:
            i = bisect.bisect_right(clock_times, log_time) - 1
            t_ns = clock[i][1] if i >= 0 else 0
        rows.append({"t": t_ns / 1e9, "log_time_ns": log_time, **flat_row(m)})
    return rows


def _parquet(rows: list[dict], columns: list[str], units: dict[str, str], path: Path, topic: str) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    fields, arrays = [], []
    for c in columns:
        values = [row.get(c) for row in rows]
        kinds = {type(v) for v in values if v is not None}
        if kinds == {bool}:
            kind = pa.bool_()
        elif kinds == {int}:
            kind = pa.int64()
        elif kinds and kinds <= {int, float}:
            kind, values = pa.float64(), [None if v is None else float(v) for v in values]
        else:
            kind, values = pa.string(), [None if v is None else str(v) for v in values]
        fields.append(pa.field(c, kind, metadata={"unit": units[c]} if units[c] else None))
        arrays.append(pa.array(values, type=kind))
    shown = {c: u for c, u in units.items() if u}
    schema = pa.schema(fields, metadata={"units": json.dumps(shown), "topic": topic,
                                         "PANDAS_ATTRS": json.dumps({"units": shown, "topic": topic})})
    tmp = path.with_name(path.name + ".part")
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), tmp)
    os.replace(tmp, path)


def export_topics(bag: dict, folder: Path) -> list[Path]:
    """``folder/<topic>.csv`` and ``folder/<topic>.parquet`` for every topic of a read bag; the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    clock = sorted((log_time, _stamp_ns(m)) for log_time, m in bag.get(topics.CLOCK, []))
    efforts = effort_units(bag)
    written = []
    for topic in sorted(bag):
        rows = _rows(bag, topic, clock)
        columns = list(dict.fromkeys(key for row in [{"t": 0, "log_time_ns": 0}, *rows] for key in row))
        units = {c: unit_of(c, efforts) for c in columns}
        if topic == topics.SUPERVISOR_SETTLED:
            # Its JointState carries the supervisor's scores (no unit) as positions.
            units = {c: "" if c.endswith(".position") else u for c, u in units.items()}
        layout = controller_layouts(bag).get(topic[1:-len("/status/values")]) if topic.endswith("/status/values") \
            else None
        if layout is not None:
            units.update(_layout_units(layout, efforts))
        path = folder / topic_file_name(topic)
        with path.open("w", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(columns)
            writer.writerows([_text(row.get(c)) for c in columns] for row in rows)
        parquet = folder / topic_file_name(topic, ".parquet")
        _parquet(rows, columns, units, parquet, topic)
        written += [path, parquet]
    return written
