"""A test's domain locks are given back when it ends (test/conftest.py), so a suite of more than
200 DDS tests in one process never runs out of domains."""
from arm_graph import launcher
from ros_harness import fresh_domain


def test_a_process_can_claim_more_domains_than_exist_if_it_gives_them_back():
    mark = launcher.claimed_domains()
    for _ in range(250):
        d = fresh_domain()
        launcher.release_domains(mark)
    assert launcher.claimed_domains() == mark
    assert str(d) not in launcher.os.environ.get(launcher.HELD_DOMAINS_ENV, "").split(",")


def test_a_released_domain_can_be_locked_again_and_a_held_one_cannot():
    mark = launcher.claimed_domains()
    d = fresh_domain()
    assert not launcher._try_lock(d)          # held by this process: a second lock is refused
    launcher.release_domains(mark)
    assert launcher._try_lock(d)              # given back: free again
    launcher.release_domains(mark)
