"""arm_graph.bench_floor: the ways to supervise whose floors the supervised row is shown beside."""
from __future__ import annotations

from dataclasses import replace

import pytest

from arm_graph import bench_floor
from arm_graph.bench_floor import SUPERVISED_TRAFFIC, pattern
from arm_interfaces import topics


def _roles(traffic: str, recorded: bool = False) -> dict:
    return {r.name: r for r in pattern(3, supervised=True, recorded=recorded, traffic=traffic)}


def _waits_are_sent(roles: dict) -> None:
    """Each topic a role waits for is published by as many roles as the messages it waits for."""
    sent: dict = {}
    for r in roles.values():
        for t in r.publishes:
            sent[t] = sent.get(t, 0) + 1
    for r in roles.values():
        for topic, count in r.waits + r.lagged:
            assert sent.get(topic) == count, (r.name, topic, count, sent.get(topic))


@pytest.mark.parametrize("traffic", list(SUPERVISED_TRAFFIC))
def test_each_way_to_supervise_waits_only_for_what_is_sent(traffic):
    roles = _roles(traffic)
    _waits_are_sent(roles)
    sup = roles[topics.SUPERVISOR_NODE]
    # The same inputs in every way: power and load of k and each controller's values of k.
    values = {topics.controller_values_topic(n) for n in roles if n.endswith("_controller")}
    assert dict(sup.waits) == {topics.ARM_VALUES: 1} | {v: 1 for v in values}
    assert sup.publishes == (topics.SUPERVISOR_SETTLED,)


def test_the_graphs_way_is_the_graphs_pattern_and_so_is_the_supervisor_beside_the_simulator():
    graph = pattern(3, supervised=True)
    assert graph == pattern(3, supervised=True, traffic="graph") == pattern(3, supervised=True, traffic="with_simulator")
    # Only where the roles run differs: these in the simulator's process.
    assert set(bench_floor.WITH_SIMULATOR) <= set(SUPERVISED_TRAFFIC)
    assert bench_floor.WITH_SIMULATOR["with_simulator"] == (topics.SUPERVISOR_NODE,)


def test_one_message_a_controller_sends_no_command_topic():
    roles = _roles("one_message")
    sim = roles[topics.SIM_NODE]
    controllers = [r for n, r in roles.items() if n.endswith("_controller")]
    assert all(r.publishes == (topics.controller_values_topic(r.name),) for r in controllers)
    assert dict(sim.waits) == {topics.controller_values_topic(r.name): 1 for r in controllers}
    assert all(r.lagged == ((topics.SUPERVISOR_SETTLED, 1),) for r in controllers)
    assert not any(topics.JOINT_COMMANDS in r.publishes for r in roles.values())


def test_serially_the_simulator_waits_for_the_signal_and_the_controllers_do_not():
    roles = _roles("serial")
    sim = roles[topics.SIM_NODE]
    assert dict(sim.waits) == {topics.JOINT_COMMANDS: 3, topics.SUPERVISOR_SETTLED: 1} and sim.raw == ()
    assert all(r.lagged == () for n, r in roles.items() if n.endswith("_controller"))


def test_the_least_traffic_is_both_ways_at_once_and_the_fewest_messages():
    """By count, the least a supervisor adds to the MRAC graph's 4 publishes and 6 deliveries a sample:
    its signal and power and load (2 publishes), and 5 deliveries (the values and power and load to it,
    its signal to the simulator)."""
    least, one, serial = _roles("least"), _roles("one_message"), _roles("serial")
    assert least[topics.SIM_NODE] == replace(serial[topics.SIM_NODE],
                                             waits=one[topics.SIM_NODE].waits + ((topics.SUPERVISOR_SETTLED, 1),))
    assert all(least[n] == replace(one[n], lagged=()) for n in least if n.endswith("_controller"))

    def count(roles):
        """(publishes, deliveries) a sample, as the floor's nodes send them (bench_floor.sent)."""
        readers = bench_floor._readers(roles.values())
        return (sum(len(bench_floor.sent(r, readers)) for r in roles.values()),
                sum(c for r in roles.values() for _, c in r.waits + r.lagged) + sum(len(r.raw) for r in roles.values()))

    mrac = {r.name: r for r in pattern(3)}
    assert count(mrac) == (4, 6)
    assert count(least) == (6, 11)
    assert count(_roles("graph")) == (9, 14)
    assert min(count(_roles(t)) for t in SUPERVISED_TRAFFIC) == count(least)


def test_a_recorder_takes_every_topic_of_each_way():
    for traffic in SUPERVISED_TRAFFIC:
        roles = _roles(traffic, recorded=True)
        sent = {t for r in roles.values() for t in r.publishes}
        assert set(roles[topics.RECORDER_NODE].raw) == sent


def test_a_way_to_supervise_needs_the_supervisor_and_a_known_name():
    with pytest.raises(ValueError, match="needs supervised=True"):
        pattern(3, supervised=False, traffic="serial")
    with pytest.raises(ValueError, match="traffic must be one of graph, one_message, serial, least, with_simulator"):
        pattern(3, supervised=True, traffic="batched")


@pytest.mark.parametrize("traffic", ["one_message", "serial", "least", "with_simulator"])
def test_each_other_way_runs_between_bare_nodes(traffic):
    """The skeleton of each other way runs to its end, one process per role but those it runs beside the
    simulator (with_simulator: the supervisor), like the graph's."""
    from ros_harness import fresh_domain

    res = bench_floor.floor_run(fresh_domain(), steps=20, controller="mrac2", supervised=True, traffic=traffic,
                                timeout=60.0)
    assert res["steps"] == 20 and res["steps_per_second"] > 0 and res["traffic"] == traffic
    names = [r.name for r in pattern(3, supervised=True, traffic=traffic)]
    assert res["roles"] == names
    beside = [topics.SUPERVISOR_NODE] if traffic == "with_simulator" else []
    assert res["processes"] == [[topics.SIM_NODE, *beside]] + [[n] for n in names[1:] if n not in beside]
