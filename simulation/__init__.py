"""The truth simulator: spacecraft description, sensors, actuators, scenarios, results,
plots, Monte Carlo campaigns and the ``leosim`` command line.

``from simulation import Scenario, run, Results`` (loaded on first use)::

    results = run(Scenario.default())
    results.save("leosim-out")
"""

_LAZY = {
    "Scenario": "simulation.scenario",
    "ScenarioError": "simulation._config",
    "run": "simulation.simulator",
    "Results": "simulation.results",
}

__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'simulation' has no attribute {name!r}")
