"""Controller types by name: the bundled laws, and any a user registers.

The one module that knows every bundled law; nothing below it imports it (the
laws import only :mod:`.base`), so the registry and the laws form no circle.
A new law is one class: add it to :data:`BUNDLED`, or call :func:`register`
on it before the run (e.g. from a plugin's import).
"""
from __future__ import annotations

from functools import lru_cache
from importlib import resources
from pathlib import Path

from .base import Controller
from .computed_torque import ComputedTorque
from .dnn import Dnn
from .mrac import Mrac, Mrac1, Mrac2, Mrac3
from .pid import Pid
from .vsc import Vsc

BUNDLED: tuple[type[Controller], ...] = (Pid, ComputedTorque, Mrac, Mrac1, Mrac2, Mrac3, Dnn, Vsc)

REGISTRY: dict[str, type[Controller]] = {cls.name: cls for cls in BUNDLED}


def register(cls: type[Controller]) -> type[Controller]:
    """Make a controller findable by ``cls.name`` (usable as a class decorator)."""
    if cls.name in REGISTRY:
        raise ValueError(f"controller type {cls.name!r} registered twice")
    REGISTRY[cls.name] = cls
    return cls


def controller_type(name: str) -> type[Controller]:
    """The controller class registered as ``name``; ValueError lists the known ones."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown controller type {name!r}; known: {', '.join(sorted(REGISTRY))}") from None


def controller_names() -> list[str]:
    return sorted(REGISTRY)


@lru_cache(maxsize=64)     # package data: where it is does not change within a process
def default_params_file(controller: str) -> Path:
    """The bundled parameter file of a controller type (``nn_controllers/config/<type>.yaml``)."""
    return Path(str(resources.files("nn_controllers") / "config" / f"{controller}.yaml"))
