"""Draw the plots of a results directory written by ``leosim run``.

Writes ``attitude_rate.png``, ``estimation_error.png``, ``wheel_speed.png``, ``dipole.png``,
``environment.png`` and ``torque_budget.png`` (needs matplotlib: the ``plot`` extra).
"""

from __future__ import annotations

import sys

HELP = "draw the plots of a results directory (from leosim run)"


def add_arguments(parser) -> None:
    parser.add_argument("directory", metavar="DIR", help="results directory of leosim run")
    parser.add_argument("--out", metavar="DIR", help="where to write the PNG files (default: DIR)")


def run(args) -> int:
    from simulation.plots import plot_results
    from simulation.results import Results

    results = Results.load(args.directory)
    try:
        paths = plot_results(results, args.out or args.directory)
    except ImportError as exc:
        print(f"leosim plot: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0
