"""Keep numba's on-disk caches of the compiled kernels consistent with their sources.

numba's ``cache=True`` keys a compiled function on the modification time and size of *its own*
source file, while a kernel's cache entry holds the machine code of every function it calls, from
other modules too (the environment's step holds the right-hand side of ``dynamics/kernel.py``, the
tether geometry of ``tether.py`` and the sin/cos of ``dynamics/vecmath.py``), so after an edit or a
``git pull`` that changes only ``kernel.py``, the cached step of ``envs/step_kernels.py`` would keep
running the old right-hand side (numba issue 6845; seen here while developing). :func:`refresh_stale_caches`
hashes the kernel sources together; when the hash differs from the one stored beside the cache,
every kernel source file's modification time is refreshed, which makes numba recompile all of
them once. It is not run at import (importing a library must not touch files): the entry points
call it before any kernel runs -- the ``twinsat`` command (:func:`twinsat_gym.cli.configure_process`,
also used by ``scripts/``) and the test suite (``tests/conftest.py``). A developer who edits a
kernel source and runs it from their own program calls it first, or clears numba's cache
(``__pycache__/*.nbi``/``*.nbc`` beside the sources).
Nothing happens when the sources are unchanged (a hash of ~100 KB, well under a millisecond), and
nothing fails when the installation is read-only (numba then caches elsewhere, under the same
file-stamp rule; delete that cache after editing a kernel).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_PKG = Path(__file__).resolve().parent
#: every module that holds compiled kernels (``@jit``, :mod:`twinsat_gym.jit`), functions they inline
#: (the tether geometry) or constants they compile in (the parameter layout)
KERNEL_SOURCES = ("jit.py", "params.py", "tether.py", "dynamics/vecmath.py", "dynamics/kernel.py",
                  "dynamics/inputs.py", "dynamics/integrators.py", "dynamics/stiff.py", "dynamics/events.py",
                  "dynamics/shooting.py", "envs/step_kernels.py",
                  "spatial/_generated.py", "spatial/model.py", "spatial/integrate.py",
                  "spatial/rk4.py", "envs/step3d.py")


def sources_digest(files) -> str:
    """SHA-256 over the contents of files, in order.

    Parameters
    ----------
    files : iterable of str or pathlib.Path
        The files.

    Returns
    -------
    str
        The hex digest.
    """
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def refresh_stale_caches(files=None, stamp=None) -> bool:
    """Invalidate numba's caches of ``files`` when their joint content changed since the last call.

    Parameters
    ----------
    files : iterable of path, optional
        The kernel sources (default :data:`KERNEL_SOURCES` of the package).
    stamp : str or pathlib.Path, optional
        The file that keeps the last digest (default ``__pycache__/kernel_sources.sha256`` in the
        package folder).

    Returns
    -------
    bool
        True when it refreshed the caches.
    """
    files = [_PKG / f for f in KERNEL_SOURCES] if files is None else [Path(f) for f in files]
    stamp = _PKG / "__pycache__" / "kernel_sources.sha256" if stamp is None else Path(stamp)
    try:
        digest = sources_digest(files)
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return False
        for f in files:
            # numba unpickles a cache index before it compares the file stamp, so an index that
            # names a type the new source no longer defines raises instead of recompiling: remove
            # the kernel files' cache entries, and give the sources a new mtime as well
            for entry in (f.parent / "__pycache__").glob(f"{f.stem}.*.nb[ic]"):
                entry.unlink(missing_ok=True)
            os.utime(f)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(digest + "\n")
        return True
    except OSError:  # read-only installation: leave numba's own rule in charge
        return False
