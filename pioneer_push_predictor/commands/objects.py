"""``pioneer-push objects``: list the object library (names, types, files)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.sim.errors import ObjectFileError
    from pioneer_push_predictor.sim.objects import library, load_object

    rows: list[dict[str, Any]] = []
    for name, path in library().items():
        try:
            spec = load_object(path)
        except ObjectFileError as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        rows.append({"name": name, "type": spec.type.value, "mass": spec.mass, "file": str(path)})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        print(f"{r['name']:<{width}}  {r['type']:<8}  {r['mass']:.2f} kg  {r['file']}")
    return 0
