"""A faster constructor for the frozen dataclass records built every sample.

A frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``
(the class's own ``__setattr__`` refuses); for a record of many fields that is most
of building it, and the loop builds several per sample (each law's diagnostics, the
observation). :func:`positional` gives a constructor that fills the instance's
``__dict__`` at once: the same record (equal, same hash and repr, still frozen).
"""
from __future__ import annotations

from dataclasses import fields, is_dataclass
from functools import lru_cache


@lru_cache(maxsize=None)
def positional(cls):
    """``make(*values)``: ``cls(*values)`` for every field's value, positionally in field order (no
    defaults). Only for frozen dataclasses without ``__post_init__`` and without slots (nothing to skip)."""
    if (not (isinstance(cls, type) and is_dataclass(cls)) or not cls.__dataclass_params__.frozen
            or any("__post_init__" in vars(k) for k in cls.__mro__) or "__slots__" in vars(cls)):
        raise TypeError(f"{getattr(cls, '__name__', cls)}: positional() is for frozen dataclasses "
                        "without __post_init__ or slots")
    names = [f.name for f in fields(cls)]
    args = [f"v{i}" for i in range(len(names))]
    src = (f"def make({', '.join(args)}):\n    o = new(C)\n"
           f"    o.__dict__.update({{{', '.join(f'{n!r}: {a}' for n, a in zip(names, args))}}})\n    return o\n")
    scope = {"new": object.__new__, "C": cls}
    exec(compile(src, f"<{cls.__name__} positional>", "exec"), scope)
    return scope["make"]
