"""numba's compilation and entry points, for the kernels of the bottom layers (the frozen nets'
solve, :mod:`.frozen_solve`; the plant's RK4 stages, :mod:`stanford_arm_sim.integrator`).

Both hold compiled code to the bits of the Python it compiles: ``fastmath`` off, sums in the
Python's order, the C library's ``math`` functions (docs/decisions.md, 2026-12-21 and 2026-12-22).

numba keys a kernel's disk cache on the contents of the kernel's file and on its bytecode, not on
the options it is compiled with. So :func:`compiled` passes numba none (its defaults, ``fastmath``
off among them), and an option added here would reach no kernel already cached until the
kernel's ``*.nbi`` and ``*.nbc`` files (in ``__pycache__`` beside its file) are removed.
"""
from __future__ import annotations


def compiled(py, cache: bool = True):
    """``py`` compiled by numba (imported here, so only a process that runs a compiled kernel pays for
    it), with ``fastmath`` off: LLVM neither reorders a sum nor fuses a product into an FMA, so the
    machine code rounds as CPython does. With ``cache``, on disk where numba finds a writable place
    (``__pycache__`` beside ``py``'s file, else numba's user-wide cache; in memory only if neither
    is). Without, nothing is cached, so its machine code can be inspected (numba does not keep it for
    code it loaded from the disk)."""
    import numba

    if cache:
        try:
            return numba.njit(cache=True)(py)
        except RuntimeError:          # "cannot cache function ...: no locator available for file ..."
            pass
    return numba.njit(py)


def entry_point(kern, args: tuple):
    """``kern``'s machine code for the types of ``args``, to be called without numba's dispatch,
    which types every argument of every call. It is compiled, or loaded from the cache, by calling
    ``kern`` once on ``args``. The entry point (numba's ``Dispatcher.get_overload``, internal API:
    numba is pinned) only unboxes: an argument of another type raises TypeError or is misread (an
    array of another dtype, rank or length is taken as it lies in memory), so it is for arguments
    its caller made itself."""
    import numba

    kern(*args)
    return kern.get_overload(tuple(numba.typeof(a) for a in args))
