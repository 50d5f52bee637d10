"""Compile a ``casadi.Function`` to a cached shared library (for the MPC's QP data).

The function's C code (``casadi.CodeGenerator``) is compiled with the system compiler at
``-O1`` into the leosim cache directory (:func:`symbolic.codegen.default_cache_dir`) under
a SHA-256 hash of the source, the compiler and the CasADi version, and loaded with
``casadi.external``; a second build of the same function loads the cached library. Without
a compiler, or if compilation fails, the uncompiled function is returned with a
``RuntimeWarning``.
"""

from __future__ import annotations

import casadi as ca

from symbolic.codegen import compile_function

FLAGS = ("-O1", "-fPIC", "-shared")


def compiled_function(fn: ca.Function, cache_dir=None) -> tuple[ca.Function, bool]:
    """``(function, compiled)``: the compiled ``fn`` (same name and signature), or ``fn``
    itself and ``False`` when no library could be built (built at ``-O1``)."""
    return compile_function(fn, cache_dir, FLAGS, what="the MPC QP data")
