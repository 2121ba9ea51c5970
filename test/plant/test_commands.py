"""The simulator's command handling (issue 15): a command message with any invalid
entry is refused whole, counted once, and nothing of it reaches the plant.

Pure tests of :func:`stanford_arm_sim.commands.validate_command`, and one test of
``ArmSimNode._on_command`` called directly in this process (no spinning, no
discovery, no second process: nothing here depends on timing)."""
from __future__ import annotations

import math

import pytest

from stanford_arm_sim.commands import Accepted, Refused, Stale, validate_command

T_NS = 10_000_000
NAMES = ("joint_1", "joint_2", "joint_3")
INDEX = {n: i for i, n in enumerate(NAMES)}


def judge(names, efforts, k=4, current=4, t_ns=None):
    return validate_command(names, efforts, k * T_NS if t_ns is None else t_ns, T_NS, current, INDEX)


def test_a_valid_message_is_accepted_with_every_entry():
    v = judge(["joint_3", "joint_1"], [50.0, -1.5])
    assert v == Accepted(4, ((2, 50.0), (0, -1.5)))


def test_a_message_for_some_joints_only_is_accepted():
    """One controller per joint: each message carries its own joint."""
    assert judge(["joint_2"], [0.25]) == Accepted(4, ((1, 0.25),))


@pytest.mark.parametrize("names, efforts, t_ns, needle", [
    (["joint_7"], [1.0], None, "unknown joint 'joint_7'"),
    (["joint_1", "joint_7", "joint_3"], [0.0, 1.0, 0.0], None, "unknown joint 'joint_7'"),
    (["joint_1", "joint_2", "joint_3"], [math.nan, 0.0, 0.0], None, "non-finite effort nan for joint_1"),
    (["joint_1", "joint_2", "joint_3"], [0.0, math.inf, 0.0], None, "non-finite effort inf for joint_2"),
    (["joint_1", "joint_2", "joint_3"], [0.0, 0.0, -math.inf], None, "non-finite effort -inf for joint_3"),
    (["joint_1", "joint_2", "joint_1"], [0.0, 0.0, 1.0], None, "joint 'joint_1' named more than once"),
    (["joint_1", "joint_2", "joint_3"], [0.0, 0.0], None, "3 names and 2 efforts"),
    (["joint_1"], [0.0, 1.0], None, "1 names and 2 efforts"),
    (["joint_1", "joint_2", "joint_3"], [0.0, 0.0, 0.0], 4 * T_NS + 1, "not a multiple of the control period"),
    (["joint_1", "joint_2", "joint_3"], [0.0, 0.0, 0.0], 5 * T_NS, "ahead of the current sample 4"),
])
def test_every_invalid_message_is_refused_whole_with_its_reason(names, efforts, t_ns, needle):
    v = judge(names, efforts, t_ns=t_ns)
    assert isinstance(v, Refused), v
    assert needle in v.reason
    assert v.reason.startswith("command for ")


def test_a_stale_message_with_a_bad_entry_is_refused_not_stale():
    """Validity first: a broken message is a refusal whatever sample it answers."""
    v = judge(["joint_1", "joint_2"], [0.0, math.nan], k=2, current=4)
    assert isinstance(v, Refused) and "non-finite" in v.reason


@pytest.mark.parametrize("k", [0, 3])
def test_a_late_or_repeated_answer_to_an_earlier_sample_is_stale(k):
    assert judge(list(NAMES), [0.0, 0.0, 50.0], k=k, current=4) == Stale(k)


def test_the_current_sample_zero_is_not_stale():
    assert judge(list(NAMES), [0.0, 0.0, 0.0], k=0, current=0) == Accepted(0, ((0, 0.0), (1, 0.0), (2, 0.0)))


# -- ArmSimNode._on_command, called directly -----------------------------------------------
@pytest.fixture
def sim_node():
    """An arm_sim node in this process, marked as started; nothing spins it."""
    import rclpy

    from ros_harness import fresh_domain
    from stanford_arm_sim.sim_node import ArmSimNode

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=fresh_domain())
    node = ArmSimNode(context=ctx)
    node._timer.cancel()       # the graph wait: this test drives the node by hand
    node._start()              # publishes sample 0, as when the graph is ready
    node._timer.cancel()       # its watchdog: nothing spins this node
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def command(names, efforts, k):
    """A command as the simulator takes it from the wire: serialized (it reads /joint_commands raw)."""
    from rclpy.serialization import serialize_message

    from arm_interfaces.messages import joint_state

    return serialize_message(joint_state(names, k * T_NS, [], [], efforts))


def test_the_node_never_steps_on_efforts_merged_from_refused_commands(sim_node):
    """The race of issue 15: [nan, 0, 0] then [0, inf, 0] for sample 0 used to leave a
    "valid" effort for every joint, and the plant integrated sample 0."""
    sim_node._on_command(command(["joint_7"], [1.0], 0))
    sim_node._on_command(command(list(NAMES), [math.nan, 0.0, 0.0], 0))
    sim_node._on_command(command(list(NAMES), [0.0, math.inf, 0.0], 0))
    assert sim_node.sim.state.k == 0, "a sample with refused commands must not advance"
    assert sim_node.rejected == 3 and sim_node.stale == 0
    assert all(math.isnan(u) for u in sim_node.pending)
    # Valid messages from one controller per joint complete the sample.
    sim_node._on_command(command(["joint_1"], [0.0], 0))
    sim_node._on_command(command(["joint_2", "joint_3"], [0.0, 50.0], 0))
    assert sim_node.sim.state.k == 1
    # A repeated answer to sample 0 is stale: counted, not applied, not a refusal.
    sim_node._on_command(command(list(NAMES), [1.0, 1.0, 1.0], 0))
    assert sim_node.stale == 1 and sim_node.rejected == 3
    assert all(math.isnan(u) for u in sim_node.pending)
    # A good joint_1 entry in a message refused for joint_2 does not count towards sample 1.
    sim_node._on_command(command(["joint_1", "joint_2"], [0.0, math.nan], 1))
    sim_node._on_command(command(["joint_2", "joint_3"], [0.0, 50.0], 1))
    assert sim_node.sim.state.k == 1 and sim_node.rejected == 4
    sim_node._on_command(command(["joint_1"], [0.0], 1))
    assert sim_node.sim.state.k == 2
    assert sim_node._counters()["rejected_commands"] == 4


def test_a_flood_of_refused_commands_is_counted_whole_and_logged_only_at_first(sim_node, monkeypatch):
    from arm_interfaces.assembly import SampleAssembler

    logged = []

    class Log:
        def error(self, text):
            logged.append(text)
    monkeypatch.setattr(sim_node, "get_logger", Log)
    for _ in range(3 * SampleAssembler.LOGGED):
        sim_node._on_command(command(["joint_9"], [1.0], 0))
    assert sim_node.rejected == 3 * SampleAssembler.LOGGED
    assert sim_node._counters()["rejected_commands"] == 3 * SampleAssembler.LOGGED
    assert len(logged) == SampleAssembler.LOGGED and all("unknown joint 'joint_9'" in line for line in logged)
    assert logged[-1].endswith("; further ones are only counted") and not logged[0].endswith("counted")
    # The refused commands never stood for a joint: the sample waits for good ones.
    assert sim_node.sim.state.k == 0
    sim_node._on_command(command(list(NAMES), [0.0, 0.0, 50.0], 0))
    assert sim_node.sim.state.k == 1


def test_a_joint_answered_more_often_than_its_sample_was_published_is_a_conflict(sim_node):
    """Identical efforts from two publishers are told apart by their number: a controller
    answers each publication of a sample once, a re-sent sample twice."""
    sim_node._on_command(command(["joint_1"], [0.5], 0))
    assert sim_node.conflicts == 0
    sim_node._on_command(command(["joint_1"], [0.5], 0))        # nobody re-sent sample 0
    assert sim_node.conflicts == 1
    sim_node._on_command(command(["joint_1"], [0.5], 0))        # the same pair counts once
    assert sim_node.conflicts == 1
    sim_node._publish_sample()                                 # the watchdog re-sends sample 0
    sim_node._on_command(command(["joint_2"], [0.0], 0))
    sim_node._on_command(command(["joint_2"], [0.0], 0))        # the answer to the re-send
    assert sim_node.conflicts == 1
    sim_node._on_command(command(["joint_2"], [0.0], 0))        # a third answer to two publications
    assert sim_node.conflicts == 2
    assert sim_node._counters()["command_conflicts"] == 2


def test_an_answer_far_behind_the_run_is_stale_not_a_conflict(sim_node):
    """A realtime controller stalled for more than the 16 samples kept: its late answer is
    stale, and no second publisher is inferred from publications already forgotten."""
    import numpy as np

    sim_node.realtime = True
    for k in range(20):
        sim_node._on_command(command(list(NAMES), [0.0, 0.0, 0.0], k))
        sim_node._advance(np.zeros(3))     # the realtime tick
    assert sim_node.sim.state.k == 20 and sim_node.conflicts == 0
    sim_node._on_command(command(["joint_1"], [0.0], 1))
    assert sim_node.stale == 1 and sim_node.conflicts == 0


class _Counted(list):
    """A list that counts how often its items are read (the work a check does on it)."""

    reads = 0

    def __iter__(self):
        for x in super().__iter__():
            type(self).reads += 1
            yield x

    def count(self, x):
        type(self).reads += len(self)
        return super().count(x)


def test_a_message_of_a_million_names_is_refused_by_its_size_before_any_entry_is_read():
    """Issue 19: 10^6 names froze arm_sim (a quadratic duplicate check)."""
    names, efforts = _Counted(["joint_1"] * 10**6), _Counted([0.0] * 10**6)
    _Counted.reads = 0
    v = validate_command(names, efforts, 4 * T_NS, T_NS, 4, INDEX)
    assert isinstance(v, Refused) and "command for 1000000 joints refused: the plant has 3" in v.reason
    assert _Counted.reads == 0


def test_the_duplicate_check_reads_each_name_once():
    names = _Counted(["joint_1", "joint_2", "joint_2"])
    _Counted.reads = 0
    v = validate_command(names, [0.0, 0.0, 0.0], 4 * T_NS, T_NS, 4, INDEX)
    assert isinstance(v, Refused) and "joint 'joint_2' named more than once" in v.reason
    assert _Counted.reads <= 3 * len(names)   # list(), the unknown-name pass, the duplicate pass
