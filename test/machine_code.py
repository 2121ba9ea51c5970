"""What a numba kernel compiled to: its x86 instructions counted in the machine code numba shows."""
from __future__ import annotations

import re

FMA = r"\bvfn?m(?:add|sub)(?:sub|add)?\d{3}[sp][sd]\b"       # x86 FMA3: vfmadd231sd, vfnmsub132pd, ...
MULTIPLY = r"\bv?mul[sp]d\b"


def count(dispatcher, pattern: str) -> int:
    """How often ``pattern`` occurs in the machine code of every signature ``dispatcher`` compiled
    (in memory only: numba shows no code it loaded from its disk cache)."""
    return sum(len(re.findall(pattern, asm)) for asm in dispatcher.inspect_asm().values())


def fma_control() -> int | None:
    """The counter's control: FMA instructions in ``a * b + c`` compiled with fastmath, on a CPU that
    has FMA (None on one without, where nothing can be fused)."""
    import llvmlite.binding as llvm
    import numba

    if not llvm.get_host_cpu_features().get("fma", False):
        return None
    contracted = numba.njit(fastmath=True)(lambda a, b, c: a * b + c)
    contracted(1.0, 2.0, 3.0)
    return count(contracted, FMA)
