"""rclpy QoS profiles built from :mod:`arm_interfaces.topics`, and message classes by type name."""
from __future__ import annotations

import importlib

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .topics import Qos


def qos_profile(q: Qos) -> QoSProfile:
    """The profile of ``q`` (anything with ``reliability``, ``durability`` and ``depth``: a bag's recorded offer too)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=q.depth,
        reliability=ReliabilityPolicy.RELIABLE if q.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if q.durability == "transient_local"
        else DurabilityPolicy.VOLATILE)


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type``, needed to publish or subscribe to it."""
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)
