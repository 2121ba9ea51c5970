"""The supervisor interface: a decision unit that picks each joint's MRAC variant (Sec. 3.4.2-3.5).

At every sample k, after the joint controllers have computed their commands
for k, the supervisor sees the observation of k and each controller's
diagnostics of k (variant in force, a^_1, b^_0, command u, s, ...) and decides
the variant of every joint. A decision taken on sample k is in force from
sample k+1: in the in-process engine as a :class:`ParameterChange` at k+1, on
the graph as a SetParametersAtomically request ``apply_at_sample = k+1`` that
is answered before the controller steps k+1 (it waits for the supervisor's
``/supervisor/settled`` of k). The two paths therefore give the same run, bit
for bit.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

from arm_interfaces.signals import Observation, without_state


@dataclass(frozen=True)
class Decision:
    """The variant joint ``joint`` should use from sample k+1 on, and why.

    ``source`` names what decided: ``"rule 1"`` .. ``"rule 5"`` (or a named rule
    of Table 3.1, e.g. ``"load"``) for the rule base, ``"classifier"`` for the
    network; ``score`` is the network's raw output (NaN for rules).
    """

    joint: str
    variant: int
    source: str
    score: float = float("nan")


class Supervisor(ABC):
    """Base class of the decision units; ``name`` is its registry key (``rules``, ``classifier``)."""

    name = ""
    # Whether reset and decide read the plant's state (the observation's position, velocity and
    # effort). A unit that does not is handed the observation without it
    # (arm_interfaces.signals.without_state), in process and on the graph alike, and on the graph
    # the supervisor then takes no /joint_states: one message fewer every sample.
    reads_state = True

    @abstractmethod
    def reset(self, obs: Observation, variants: dict[str, int]) -> None:
        """Start a run: ``obs`` is sample 0, ``variants`` the variant each joint starts on."""

    @abstractmethod
    def decide(self, obs: Observation, diagnostics: dict[str, dict]) -> list[Decision]:
        """One decision per joint for sample k; ``diagnostics`` maps joint name -> that joint
        controller's diagnostics of sample k (see ``nn_controllers.mrac.Mrac.step``)."""


def unit_observation(unit, obs: Observation) -> Observation:
    """What ``unit`` is handed of sample k: ``obs``, or ``obs`` without the plant's state where the
    unit does not read it (:attr:`Supervisor.reads_state`; a unit without the attribute reads it)."""
    return obs if getattr(unit, "reads_state", True) else without_state(obs)


def variant_switches(decisions, upcoming: dict[str, int], given=frozenset()) -> list[Decision]:
    """The switching rule, the one definition the engine and the supervisor node share:
    a decision taken on sample k is in force from k+1, and it is a switch only if its variant
    differs from ``upcoming[joint]``, the variant that joint's controller would otherwise
    use at k+1 (updated in place, so a second decision for a joint is judged against the
    first). A joint in ``given`` gets its variant at k+1 from an explicit parameter change,
    which wins: its decision is kept in the log, not applied. Returns the switches in order."""
    out = []
    for d in decisions:
        if d.joint not in given and d.variant != upcoming.get(d.joint):
            out.append(d)
            upcoming[d.joint] = d.variant
    return out
