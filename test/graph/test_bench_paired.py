"""bench_paired: two sides timed by turns, and the ratio of each pair."""
import pytest

from arm_graph import bench_paired


class _Host:
    """A host that slows down pass after pass: each pass costs its side's work times the slowdown so far."""

    def __init__(self, drift: float):
        self.drift, self.passes, self.order = drift, 0, []

    def side(self, name: str, work: float):
        def run():
            self.passes += 1
            self.order.append(name)
            t = work * (1.0 + self.drift) ** self.passes
            return t, t / 2
        return run


def test_the_sides_take_turns_in_abba_order_after_a_warm_up_each():
    host = _Host(0.0)
    p = bench_paired.alternate(host.side("a", 1.0), host.side("b", 1.0), 1, 1, seconds=0.0, min_pairs=4)
    assert p.pairs == 4
    assert "".join(host.order) == "ab" + "ab" + "ba" + "ab" + "ba"


def test_a_host_that_slows_down_does_not_move_the_pairs_ratio():
    """Timed apart (all of a, then all of b) a drifting host puts its drift into the ratio; by turns
    each pair shares its moment, so the median pair ratio stays near the true one."""
    true = 2.5
    host = _Host(0.01)
    p = bench_paired.alternate(host.side("a", true * 3.0), host.side("b", 3.0), 3, 1, seconds=0.0, min_pairs=40)
    assert p.ratio() == pytest.approx(true / 3.0, rel=0.02)   # per item: a's pass covers 3 items
    assert p.ratio_cpu() == pytest.approx(true / 3.0, rel=0.02)
    apart = _Host(0.01)
    a = [apart.side("a", true)()[0] for _ in range(40)]
    b = [apart.side("b", 1.0)()[0] for _ in range(40)]
    assert sorted(a)[20] / sorted(b)[20] < true / 1.3    # the same drift, timed apart: off by a third


def test_it_runs_until_both_sides_have_had_their_seconds():
    host = _Host(0.0)
    p = bench_paired.alternate(host.side("a", 0.1), host.side("b", 0.1), 1, 1, seconds=1.95, min_pairs=1)
    assert p.pairs == 10 and p.ratio_best() == pytest.approx(1.0)


def test_timed_measures_one_pass():
    calls = []
    wall, cpu = bench_paired.timed(lambda: calls.append(sum(range(10000))))()
    assert calls and wall > 0.0 and cpu >= 0.0
