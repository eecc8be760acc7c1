"""Run the benchmarks: each ``bench_<name>.py`` defines ``run() -> dict | list``.

Each benchmark's figures are printed as a table and written to
``_build/bench/<name>.json``. ``python -m benchmarks sim`` runs one by name.
"""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "_build" / "bench"


def _table(figures) -> str:
    rows = figures if isinstance(figures, list) else [figures]
    keys = list(dict.fromkeys(k for row in rows for k in row))
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, list):  # e.g. each case's row: in the JSON, not the table
            return f"[{len(v)} rows]"
        return str(v)
    cells = [[fmt(row.get(k, "")) for k in keys] for row in rows]
    widths = [max(len(k), *(len(c[i]) for c in cells)) for i, k in enumerate(keys)]
    line = lambda vals: "  ".join(v.rjust(w) for v, w in zip(vals, widths))  # noqa: E731
    return "\n".join([line(keys), line(["-" * w for w in widths]), *map(line, cells)])


def main(argv: list[str]) -> int:
    names = argv or sorted(p.stem[len("bench_"):] for p in Path(__file__).parent.glob("bench_*.py"))
    if not names:
        print("no benchmarks found (benchmarks/bench_*.py)")
        return 1
    OUT.mkdir(parents=True, exist_ok=True)
    for name in names:
        module = importlib.import_module(f"benchmarks.bench_{name}")
        print(f"== {name}: {module.__doc__.strip().splitlines()[0] if module.__doc__ else ''}", flush=True)
        figures = module.run()
        print(_table(figures), flush=True)
        path = OUT / f"{name}.json"
        path.write_text(json.dumps(figures, indent=2))
        print(f"-> {path.relative_to(OUT.parents[1])}\n", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
