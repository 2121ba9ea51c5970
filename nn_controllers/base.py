"""The controller interface every control law implements, and the registry.

A controller commands a subset of the joints (one joint for the decentralized
laws of Ch. 3, all of them for computed torque). It is built from an immutable
config (see :mod:`.params`), keeps its changing state in itself, and is driven
one sample at a time by :meth:`Controller.step`, which is the one definition
of a control step shared by the in-process engine and the ``joint_controller``
node.

The registry of controller types by name is :mod:`.registry`, above the laws.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from arm_interfaces.diagnostics import Diagnostics, NoDiagnostics
from arm_interfaces.records import positional
from arm_interfaces.signals import Observation


@dataclass(frozen=True)
class ControlOutput:
    """Efforts for the controller's joints (N m or N) and the law's typed diagnostics record
    (:mod:`arm_interfaces.diagnostics`)."""

    effort: np.ndarray
    diagnostics: Diagnostics = field(default_factory=NoDiagnostics)


# ControlOutput(effort, diagnostics), built without the frozen __init__'s per-field setattr (every
# law, every sample; arm_interfaces.records).
control_output = positional(ControlOutput)


class Controller(ABC):
    """Base class: a control law for ``joints`` (indices into the arm's joints).

    Subclasses set ``name`` (the registry key), ``config_type`` (a frozen
    dataclass declared with :func:`.params.param`), ``centralized`` (True if
    it needs all joints at once) and ``diagnostics_type`` (the record its step
    returns), and implement :meth:`reset` and :meth:`step`.
    """

    name: ClassVar[str]
    config_type: ClassVar[type]
    centralized: ClassVar[bool] = False
    # The type of ``step(...).diagnostics``: its layout is what the controller node latches before
    # its first sample (``/<node>/status/layout``), and every sample's record must be one.
    diagnostics_type: ClassVar[type[Diagnostics]] = NoDiagnostics
    # Bundled parameter file ``nn_controllers/config/<params_file>.yaml``; empty: ``<name>.yaml``.
    params_file: ClassVar[str] = ""

    @classmethod
    def params_file_name(cls) -> str:
        return cls.params_file or cls.name

    def __init__(self, config, joints: tuple[int, ...], n_joints: int, period: float):
        if not joints or any(not 0 <= j < n_joints for j in joints):
            raise ValueError(f"joints {joints!r} are not indices of a {n_joints}-joint arm")
        if self.centralized and tuple(joints) != tuple(range(n_joints)):
            raise ValueError(f"{self.name} is centralized: it must command all {n_joints} joints")
        if not self.centralized and len(joints) != 1:
            raise ValueError(f"{self.name} is decentralized: one controller per joint")
        self.config = config
        self.joints = tuple(joints)
        self.n_joints = n_joints
        self.period = period

    def reconfigure(self, config) -> None:
        """Take new parameter values while running (gains take effect at the next step)."""
        self.config = config

    @abstractmethod
    def reset(self, obs: Observation) -> None:
        """Clear the state; ``obs`` is the first sample of the run."""

    @abstractmethod
    def step(self, obs: Observation) -> ControlOutput:
        """The command for sample k, held until sample k+1."""
