"""Run the benchmark modules, print a table, write JSON."""

from __future__ import annotations

import argparse
import importlib
import json
import pathlib
import platform
import sys

HERE = pathlib.Path(__file__).resolve().parent


def _modules() -> list[str]:
    return sorted(p.stem for p in HERE.glob("bench_*.py"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("names", nargs="*", help=f"modules to run (default all): {_modules()}")
    parser.add_argument("--json", default=str(HERE / "results.json"), help="output JSON path")
    args = parser.parse_args(argv)
    names = args.names or _modules()
    rows = []
    for name in names:
        mod = importlib.import_module(f"benchmarks.{name if name.startswith('bench_') else 'bench_' + name}")
        rows.extend(mod.run())
    width = max((len(r.group) + len(r.name) for r in rows), default=10) + 3
    print(f"{'benchmark':<{width}} {'value':>12}  unit")
    for r in rows:
        label = f"{r.group} / {r.name}"
        print(f"{label:<{width}} {r.value:>12.4g}  {r.unit}  {r.note}")
    out = {
        "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                    "processor": platform.processor()},
        "rows": [r.as_dict() for r in rows],
    }
    pathlib.Path(args.json).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
