"""Compile a ``casadi.Function`` to a cached shared library (for the MPC's QP data).

The function's C code (``casadi.CodeGenerator``) is compiled with the system compiler at
``-O1`` into the leosim cache directory (:func:`symbolic.codegen.default_cache_dir`) under
a SHA-256 hash of the source, the compiler and the CasADi version, and loaded with
``casadi.external``; a second build of the same function loads the cached library. Without
a compiler, or if compilation fails, the uncompiled function is returned with a
``RuntimeWarning``.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import subprocess
import tempfile
import warnings

import casadi as ca

from symbolic.codegen import default_cache_dir, find_compiler

FLAGS = ("-O1", "-fPIC", "-shared")


def compiled_function(fn: ca.Function, cache_dir=None) -> tuple[ca.Function, bool]:
    """``(function, compiled)``: the compiled ``fn`` (same name and signature), or ``fn``
    itself and ``False`` when no library could be built."""
    cc = find_compiler()
    if cc is None:
        warnings.warn("no C compiler found; the MPC QP data stay in the CasADi VM", RuntimeWarning,
                      stacklevel=2)
        return fn, False
    gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    gen.add(fn)
    source = gen.dump()
    key = hashlib.sha256("\n".join([source, cc, *FLAGS, ca.__version__]).encode()).hexdigest()[:20]
    cache = pathlib.Path(cache_dir) if cache_dir is not None else default_cache_dir()
    lib = cache / f"{fn.name()}_{key}.so"
    if not lib.exists():
        cache.mkdir(parents=True, exist_ok=True)
        try:
            with tempfile.TemporaryDirectory(dir=cache) as tmp:
                src = pathlib.Path(tmp) / f"{fn.name()}.c"
                src.write_text(source)
                out = pathlib.Path(tmp) / lib.name
                subprocess.run([cc, *FLAGS, str(src), "-o", str(out), "-lm"], check=True,
                               capture_output=True, text=True)
                os.replace(out, lib)
        except (OSError, subprocess.CalledProcessError) as err:
            detail = getattr(err, "stderr", "") or str(err)
            warnings.warn(f"compiling {fn.name()} failed ({detail.strip()[:300]}); using the CasADi VM",
                          RuntimeWarning, stacklevel=2)
            return fn, False
    return ca.external(fn.name(), str(lib)), True
