"""What a numba kernel compiled to: its x86 instructions counted in the machine code numba shows, and
where it came from in a fresh process (compiled, or loaded from numba's disk cache)."""
from __future__ import annotations

import os
import re
import subprocess
import sys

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


def fresh_process_cache_counts(probe: str, cache_dir) -> tuple[int, int]:
    """(kernels loaded from numba's disk cache, kernels compiled) in a fresh interpreter running
    ``probe`` (Python that ends with ``k``, a dispatcher, having run) with its cache in ``cache_dir``."""
    code = probe + "print(sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))\n"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return tuple(map(int, out.stdout.split()))
