"""Pinned numeric kernels: the same bits from the same inputs on every x86-64 machine of AVX2 level or above.

numpy picks its SIMD loops at import from the CPU it finds (``np.exp``, ``np.log1p`` and
``np.power`` have AVX-512 loops that round differently from the AVX2 ones), and OpenBLAS picks
its kernels the same way. A run, a trained network or a report page then differs in the last
bits from one machine to the next, and every committed file a ``--check`` compares would be
tied to one CPU. So the project caps numpy's dispatch at AVX2 (x86-64-v3) and OpenBLAS at its
Haswell kernels: :data:`PINNED`. Both libraries read these variables once, when numpy is
imported, so they must be in the environment of the process before that: the Makefile exports
them for every target, ``test/conftest.py`` sets them before it imports numpy, and child
processes (the nodes) inherit them. A machine below AVX2, or not x86-64, gives other bits.
"""
from __future__ import annotations

import os

PINNED = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR",
    "OPENBLAS_CORETYPE": "Haswell",
}

HINT = ("generated files are reproduced with the numeric kernels pinned "
        "(run it through `make`, or export " + " ".join(f"{k}='{v}'" for k, v in PINNED.items()) + ")")


def pin(environ=os.environ) -> None:
    """Put :data:`PINNED` into ``environ`` (the process's own by default); call before numpy is imported."""
    environ.update(PINNED)


def pinned() -> bool:
    """True when the numpy of this process runs without its AVX-512 loops (the pinned level, or a CPU without them)."""
    from numpy._core._multiarray_umath import __cpu_features__ as found
    return not any(found.get(f) for f in ("X86_V4", "AVX512_SKX", "AVX512_ICL", "AVX512_SPR"))
