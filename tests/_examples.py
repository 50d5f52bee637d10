"""The scripts in ``examples/`` imported as modules, so tests can call their ``main`` and
patch their constants (each runs headless with the Agg backend it selects)."""

from __future__ import annotations

import importlib.util
import pathlib
import types

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def load_example(name: str) -> types.ModuleType:
    """Import ``examples/<name>.py`` as a fresh module called ``name``."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
