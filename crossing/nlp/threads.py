"""One thread for the OpenBLAS that CasADi bundles (IPOPT's MUMPS factorisations).

Called where the fixed-path and the free-path IPOPT solvers are built.

By default that OpenBLAS starts a thread per core, and on these NLPs (KKT systems of a
few thousand rows) the extra threads only spin: measured on a 2-core machine, the
five-bar free-path min time took 0.48 s wall either way but 0.75-0.93 s CPU with the
threads against 0.48 s without; the PAMINSA min effort (8 intervals) 4.09 s wall and
6.77 s CPU with them, 3.59 s and 3.59 s without. :func:`single_threaded_blas` sets it
to one thread once per process, unless the user chose (``OPENBLAS_NUM_THREADS`` or
``OMP_NUM_THREADS`` set: left alone). numpy's own OpenBLAS is not touched.
"""

from __future__ import annotations

import ctypes
import glob
import os

__all__ = ["single_threaded_blas"]

_DONE: list[bool] = []


def single_threaded_blas() -> bool:
    """Set CasADi's bundled OpenBLAS to one thread (once); whether it was set now."""
    if _DONE:
        return False
    _DONE.append(True)
    if os.environ.get("OPENBLAS_NUM_THREADS") or os.environ.get("OMP_NUM_THREADS"):
        return False
    try:
        import casadi

        pattern = os.path.join(os.path.dirname(casadi.__file__), "libcasadi-tp-openblas.so*")
        found = glob.glob(pattern)
        if not found:
            return False
        lib = ctypes.CDLL(sorted(found)[0])
        lib.openblas_set_num_threads(1)
    except (OSError, AttributeError):  # another build of CasADi: leave it as it is
        return False
    return True
