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
    """The Python class of ``pkg/msg/Type`` (or ``pkg/Type``), needed to publish or subscribe to it;
    ImportError, saying why, when it is not installed here."""
    parts = type_name.split("/")
    package, kind, name = parts if len(parts) == 3 else (parts[0], "msg", parts[-1])
    try:
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ImportError, AttributeError, ValueError) as e:
        raise ImportError(f"no Python module for {type_name} here ({type(e).__name__}: {e})") from None
