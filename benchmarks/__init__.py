"""leosim's performance suite: ``python -m benchmarks [NAME ...] [--json PATH]``.

Each ``bench_*.py`` module here has ``run() -> list[Row]``. The runner prints a table and
writes the rows as JSON (default ``benchmarks/results.json``). Speed is measured here,
never asserted in tests.
"""
