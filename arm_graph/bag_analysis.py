"""A recorded run read back as the engine's :class:`RunLog`, for metrics, plots and comparison.

Row k holds sample k: the state from ``/joint_states``, the reference from
point 0 of ``/reference``, power and load from ``/arm_status/values`` (sample
k's numbers; in bags recorded before 2026-12-20, from ``/arm_status``) and, per
joint, the command each controller sent on ``/joint_commands`` for k. Duplicates
of a sample (re-sent by the simulator) collapse to one row. ``/arm_status`` goes
out on change: each of its values holds from its message to the next; the
saturation and end-stop counts are the last one's; the variant in force per joint
comes from each controller's ``/<node>/status/values`` (read by the layout the
controller latched on ``/<node>/status/layout``; in bags recorded before 2026-12-21,
from the per-sample ``/<node>/status`` text) and the decisions, one per joint per
sample as the engine logs them (:class:`RunLog`), from ``/supervisor/settled`` (which
joints were decided on at k, and their scores) and ``/supervisor/decisions`` (each
joint's decision as it changes: the last entry up to k). Messages that cannot be the
simulator's are skipped and counted (:func:`read_run_from_bag`).

:func:`run_identity` reads what the run was (scenario, controller, supervisor)
from the nodes' parameters recorded on ``/parameter_events``.
"""
from __future__ import annotations

import bisect
from collections import Counter

import numpy as np

from arm_runtime.engine import RunLog

from arm_interfaces import topics
from arm_interfaces.messages import StatusLayout, check_values, read_status_layout, sample_of, status_values

from .bag import read_bag


def _parameter(value):
    """The Python value of a recorded rcl_interfaces/ParameterValue."""
    field = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
             5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
             8: "double_array_value", 9: "string_array_value"}.get(value.type)
    return None if field is None else getattr(value, field)


def node_parameters(bag: dict) -> dict[str, dict]:
    """node name -> {parameter: value} as first declared (``new_parameters`` of /parameter_events)."""
    out: dict[str, dict] = {}
    for _, event in bag.get(topics.PARAMETER_EVENTS, []):
        params = out.setdefault(event.node.lstrip("/"), {})
        for p in event.new_parameters:
            params.setdefault(p.name, _parameter(p.value))
    return out


def run_identity(bag: dict, custom_data: dict | None = None) -> dict:
    """``scenario``, ``controller``, ``supervisor`` (None when there is none), ``mode`` of a
    recorded run: from the bag's ``custom_data`` (``arm_launch`` stores them there), else
    from its nodes' parameters as declared on /parameter_events (which a recorder may
    have missed: a node declares them before discovery has matched it); None for what
    the bag does not say."""
    custom = custom_data or {}
    if custom.get("scenario") and custom.get("controller"):
        return {"scenario": custom["scenario"], "mode": custom.get("mode") or None,
                "controller": custom["controller"], "supervisor": custom.get("supervisor") or None,
                "control_period": float(custom["control_period"]) if custom.get("control_period") else None}
    params = node_parameters(bag)
    sim = params.get(topics.SIM_NODE, {})
    controllers = sorted({p["controller"] for p in params.values() if "controller" in p and "joint" in p})
    supervisor = params.get(topics.SUPERVISOR_NODE, {}).get("mode")
    if supervisor is None and bag.get(topics.SUPERVISOR_DECISIONS):
        supervisor = bag[topics.SUPERVISOR_DECISIONS][0][1].status[0].hardware_id or "supervisor"
    return {"scenario": sim.get("scenario"), "mode": sim.get("mode"),
            "controller": "+".join(controllers) if controllers else None, "supervisor": supervisor,
            "control_period": sim.get("control_period")}


def _on_grid(m, period_ns: int):
    try:
        return sample_of(m.header.stamp, period_ns)
    except (ValueError, AttributeError, TypeError):
        return None


def _state_shape_ok(m, n: int) -> bool:
    return (len(m.name) == n and len(m.position) == n and len(m.velocity) == n and len(m.effort) == n)


def read_run_from_bag(path, period: float = 0.01, bag: dict | None = None) -> tuple[RunLog, int]:
    """The run in bag ``path`` and how many ``/joint_states`` messages were skipped as not the
    simulator's (see :func:`run_log_from_bag`); ``bag``: its messages already read with
    :func:`read_bag`."""
    period_ns = int(round(period * 1e9))
    bag = read_bag(path) if bag is None else bag
    # The simulator's /joint_states: on the sampling grid, one name and three values per joint,
    # under the joint names most such messages carry. Anything else (another node publishing on
    # the topic, a second simulator on the domain) is skipped and counted; a second message for a
    # sample is kept only if it repeats the first (the simulator re-sends a sample unchanged).
    candidates = [(k, m) for k, m in ((_on_grid(m, period_ns), m) for _, m in bag.get(topics.JOINT_STATES, []))
                  if k is not None and len(m.name) > 0 and _state_shape_ok(m, len(m.name))]
    if not candidates:
        raise ValueError(f"{path}: no {topics.JOINT_STATES} messages of the simulator")
    names = Counter(tuple(m.name) for _, m in candidates).most_common(1)[0][0]
    states: dict[int, object] = {}
    foreign = len(bag.get(topics.JOINT_STATES, [])) - len(candidates)
    for k, m in candidates:
        if tuple(m.name) != names:
            foreign += 1
        elif k not in states:
            states[k] = m
        elif (list(states[k].position), list(states[k].velocity), list(states[k].effort)) != \
                (list(m.position), list(m.velocity), list(m.effort)):
            foreign += 1
    rows = max(states) + 1
    n = len(names)
    log = RunLog(joint_names=names, period=period, t=np.arange(rows) * period,
                 position=np.full((rows, n), np.nan), velocity=np.full((rows, n), np.nan),
                 effort=np.full((rows, n), np.nan), command=np.full((rows, n), np.nan),
                 ref_position=np.full((rows, n), np.nan), ref_velocity=np.full((rows, n), np.nan),
                 ref_acceleration=np.full((rows, n), np.nan), power=np.ones(rows, dtype=bool),
                 load=np.zeros(rows, dtype=bool))
    for k, m in states.items():
        log.position[k], log.velocity[k], log.effort[k] = m.position, m.velocity, m.effort
    for _, m in bag.get(topics.REFERENCE, []):
        k = _on_grid(m, period_ns)
        if k is not None and k < rows and m.points:
            p = m.points[0]
            if len(p.positions) == len(p.velocities) == len(p.accelerations) == n:
                log.ref_position[k], log.ref_velocity[k], log.ref_acceleration[k] = \
                    p.positions, p.velocities, p.accelerations
    index = {name: i for i, name in enumerate(names)}
    for _, m in bag.get(topics.JOINT_COMMANDS, []):
        k = _on_grid(m, period_ns)
        if k is None or k >= rows or len(m.name) != len(m.effort):
            continue
        for name, effort in zip(m.name, m.effort):
            if name in index:
                log.command[k, index[name]] = effort
    status, last = "", {}
    for _, m in bag.get(topics.ARM_STATUS, []):
        k = _on_grid(m, period_ns)
        if k is None or not m.status or m.status[0].name != topics.SIM_NODE:
            continue
        values = status_values(m)
        if k < rows and "power" in values:   # a bag recorded before /arm_status/values
            log.power[k], log.load[k] = values["power"] == "1", values["load"] == "1"
        status, last = m.status[0].message, values
        if values.get("error"):
            log.message = values["error"]
    log.status = status
    taken = set()
    for _, m in bag.get(topics.ARM_VALUES, []):
        try:
            k = check_values(m.data)
        except (ValueError, AttributeError, TypeError):
            continue    # not the simulator's
        if k < rows and k not in taken:   # the first of a sample, as for the states; a re-send repeats it
            taken.add(k)
            log.power[k], log.load[k] = m.data[1] == 1.0, m.data[2] == 1.0
    log.saturations = np.array([int(last.get(f"saturations.{j}", 0)) for j in names], dtype=int)
    log.limit_hits = np.array([int(last.get(f"limit_hits.{j}", 0)) for j in names], dtype=int)
    _variants_and_decisions(bag, log, index, period_ns)
    return log, foreign


def run_log_from_bag(path, period: float = 0.01, bag: dict | None = None) -> RunLog:
    """The run in bag ``path`` (a lockstep or realtime run of ``arm_sim``); ``bag``: its
    messages already read with :func:`read_bag`.

    Messages that cannot be the simulator's - off the sampling grid, short
    arrays, other joint names, a different second message for a sample - are
    skipped (:func:`read_run_from_bag` counts them).
    """
    return read_run_from_bag(path, period, bag)[0]


def supervisor_decisions(bag: dict, period_ns: int) -> list[tuple]:
    """Every decision of a supervised run, (k, joint, variant, source, score) in the engine's order:
    for each sample the supervisor settled (``/supervisor/settled``), each joint it names with
    the score it carries and the variant and rule of that joint's last ``/supervisor/decisions``
    entry up to k (the supervisor publishes an entry when a joint's decision changes). A
    re-published sample counts once; a signal or an entry that is not the supervisor's
    (off the grid, sizes that do not match) is skipped."""
    changes: dict[str, list] = {}   # joint -> [(sample, variant, source)] in sample order
    every = []                      # a bag recorded before 2026-12-20: an entry per joint per sample
    for _, m in bag.get(topics.SUPERVISOR_DECISIONS, []):
        for st in m.status:
            v = {kv.key: kv.value for kv in st.values}
            try:
                k, variant = int(v["sample"]), int(v["variant"])
                every.append((k, st.name, variant, st.message, float(v["score"])))
            except (KeyError, ValueError):
                continue
            changes.setdefault(st.name, []).append((k, variant, st.message))
    if topics.SUPERVISOR_SETTLED not in bag:
        return list({(d[0], d[1]): d for d in sorted(every, key=lambda d: d[0])}.values())
    for rows in changes.values():
        rows.sort(key=lambda row: row[0])
    starts = {j: [row[0] for row in rows] for j, rows in changes.items()}
    settled = {}
    for _, m in bag.get(topics.SUPERVISOR_SETTLED, []):
        k = _on_grid(m, period_ns)
        if k is not None and k not in settled and len(m.name) == len(m.position):
            settled[k] = m
    out = []
    for k in sorted(settled):
        m = settled[k]
        for joint, score in zip(m.name, m.position):
            i = bisect.bisect_right(starts.get(joint, []), k) - 1
            if i >= 0:
                _, variant, source = changes[joint][i]
                out.append((k, joint, variant, source, float(score)))
    return out


def controller_layouts(bag: dict) -> dict[str, StatusLayout]:
    """node -> the layout its controller latched on ``/<node>/status/layout``: the first one in the
    bag that reads and is that node's (none in a bag recorded before 2026-12-21)."""
    out = {}
    for topic in bag:
        node = topic[1:-len("/status/layout")] if topic.endswith("/status/layout") and topic.count("/") == 3 else None
        if node is None or topic != topics.controller_layout_topic(node):
            continue
        for _, m in bag[topic]:
            try:
                layout = read_status_layout(m)
            except (ValueError, AttributeError, TypeError):
                continue
            if layout.node == node:
                out[node] = layout
                break
    return out


def old_status_nodes(bag: dict) -> list[str]:
    """The controllers whose per-sample record is the ``/<node>/status`` text: those of a bag recorded
    before 2026-12-21, which has neither their values nor their layout (a newer bag's text is sent on
    change only: it is no sample's report)."""
    nodes = {t[1:-len("/status")] for t in bag if t.endswith("/status") and t.count("/") == 2}
    return sorted(n for n in nodes if topics.controller_values_topic(n) not in bag
                  and topics.controller_layout_topic(n) not in bag)


def controller_values(bag: dict, node: str, layout: StatusLayout) -> dict[int, list]:
    """sample k -> the numbers of ``node``'s ``/<node>/status/values`` for k (the first message of
    each sample that checks against ``layout``, as its kinds' Python values; a re-send repeats it)."""
    out = {}
    for _, m in bag.get(topics.controller_values_topic(node), []):
        try:
            k, _ = layout.check(m, typed=False)
        except (ValueError, AttributeError, TypeError):
            continue   # not the controller's
        if k not in out:
            out[k] = list(m.data)
    return out


def _variants_and_decisions(bag: dict, log: RunLog, index: dict, period_ns: int) -> None:
    """``log.variant`` from the controllers' status topics, ``log.decisions`` from the supervisor's."""
    rows = len(log.t)
    params = node_parameters(bag)
    variant = np.zeros((rows, len(index)), dtype=int)
    reported = np.zeros((rows, len(index)), dtype=bool)
    for node, layout in controller_layouts(bag).items():
        joint = params.get(node, {}).get("joint") or node.removesuffix("_controller")
        if joint not in index or "variant" not in layout.names:
            continue
        i, at = index[joint], layout.names.index("variant")
        for k, data in controller_values(bag, node, layout).items():
            if k < rows:
                variant[k, i], reported[k, i] = int(data[at]), True
    # A bag recorded before 2026-12-21: the variant in each sample's /<node>/status text.
    for node in old_status_nodes(bag):
        # The node's joint parameter, else its name (<joint>_controller, engine.controller_node_name).
        joint = params.get(node, {}).get("joint") or node.removesuffix("_controller")
        msgs = bag.get(topics.controller_status_topic(node), [])
        if joint not in index or not msgs:
            continue
        i = index[joint]
        for _, m in msgs:
            k = sample_of(m.header.stamp, period_ns)
            v = status_values(m).get("variant")
            if v is not None and k < rows:
                variant[k, i], reported[k, i] = int(v), True
    log.decisions = supervisor_decisions(bag, period_ns)
    # Samples no controller reported (the final one): the variant in force carries on,
    # changed by the decisions of the sample before, as the engine logs it.
    for k in range(1, rows):
        for i in range(len(index)):
            if not reported[k, i]:
                variant[k, i] = variant[k - 1, i]
    if rows >= 2:
        for k, joint, v, _, _ in log.decisions:
            if k == rows - 2 and joint in index and not reported[rows - 1, index[joint]]:
                variant[rows - 1, index[joint]] = v
    log.variant = variant
