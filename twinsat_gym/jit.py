"""The one place for the compiled kernels' numba settings (as hapsira's ``core/jit.py``).

Every kernel of the package is decorated with :func:`jit`, which is ``numba.njit`` with:

* ``cache=True`` -- compiled code is kept on disk beside the sources (``__pycache__``), so a
  process compiles a kernel once per installation, not once per run;
* ``error_model="numpy"`` -- a float division by zero gives inf/NaN instead of raising. Under
  numba's default ("python") every division carries a zero test that costs up to 8x in small
  kernels. No NaN escapes unnoticed: every integrator and environment step checks the state for
  finiteness and stops with a stated reason;
* no fast-math: the scalar and the vectorized (SIMD) code perform the same IEEE operations, so a
  system integrated alone and inside a batch gives bit-identical results.

The keyword arguments select the few variants the kernels need:

* ``inline=True`` -- numba inlines the function into its callers (``inline="always"``): the small
  scalar pieces of the model (:func:`~twinsat_gym.dynamics.kernel.rhs_point` and its parts), so
  that the loops over many systems that call them vectorize;
* ``nrt=False`` -- compiled without numba's runtime: array arguments are not reference-counted,
  which saves an atomic increment/decrement pair per array and call in the functions called per
  row or per integration stage. Such a function cannot allocate;
* ``parallel=True`` -- ``prange`` loops run on numba's thread pool (the batched forms).

Numba's caches are keyed on each function's own source file, while the kernels inline functions
from other files; :mod:`twinsat_gym._kernel_cache` keeps them consistent (it lists the files).

Factories that compile one definition several times (the integrators generic over the model, the
step kernels per orbit kind) name each product with ``variant=``: numba tells such closures apart
by a per-process counter in their linker symbols, so two variants with the same qualified name and
signature, compiled in different processes and loaded from the disk cache into one, can resolve
to each other's machine code (seen here: the DOP853 of the variational equations running the
8-state right-hand side, then a heap corruption). A ``variant`` makes the qualified name, hence
the symbol and the cache file, unique (``tests/test_jit.py`` checks every kernel).
"""

from __future__ import annotations

from numba import njit

#: the options every kernel is compiled with
JIT_OPTIONS = {"cache": True, "error_model": "numpy"}


def jit(fn=None, *, inline: bool = False, nrt: bool = True, parallel: bool = False, variant: str | None = None):
    """``numba.njit`` with :data:`JIT_OPTIONS`; usable bare (``@jit``) or with options
    (``@jit(inline=True)``, ``@jit(nrt=False)``, ``@jit(parallel=True)``). ``variant``: a suffix
    of the function's qualified name, for each product of a factory (module docstring)."""
    if variant is not None and not (isinstance(variant, str) and variant.isidentifier()):
        raise ValueError(f"variant={variant!r} must be a Python identifier")
    options = dict(JIT_OPTIONS)
    if inline:
        options["inline"] = "always"
    if not nrt:
        options["_nrt"] = False
    if parallel:
        options["parallel"] = True

    def decorate(f):
        if variant is not None:
            f.__qualname__ = f"{f.__qualname__}_{variant}"
            f.__name__ = f"{f.__name__}_{variant}"
        return njit(**options)(f)

    return decorate if fn is None else decorate(fn)


def kernel_name(dispatcher) -> str:
    """The unqualified name of a compiled function (with its variant suffix), to derive the
    variant names of the functions a factory composes from it."""
    return dispatcher.py_func.__qualname__.rsplit(".", 1)[-1]


__all__ = ["JIT_OPTIONS", "jit", "kernel_name"]
