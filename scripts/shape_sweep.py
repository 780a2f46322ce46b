"""Every predictor on thirty object shapes nobody tuned anything on, in both worlds.

Writes ``--shapes-seed``-seeded object files (random boxes with aspect ratios up to 4:1,
cylinders, convex prisms with 3–8 vertices, L, U, T and cross prisms, a rounded L) and
edge cases (a 5 cm cube, a 2.5 cm cylinder, boxes 3 and 4 cm low, a 0.5 m cube, a 2 cm
standing slab, a 0.5 m thin cylinder) to ``--out``/objects, then runs one
``pioneer-push evaluate`` per object and world (so that a refused object does not stop
the others; 1 query pose per link, 1 repeat: 5 pushes) and writes ``table.md`` and
``summary.json``: per object the mean d_norm of the best prediction and over the kept
ones, toppled pushes, refusals with their reason, and per world the mean over the objects
every predictor answered and none toppled on.

    PYTHONPATH=$PWD python scripts/shape_sweep.py
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull

ROOT = Path(__file__).resolve().parent.parent
PREDICTORS = ("baseline", "ro", "ro3oe", "physics", "hybrid")
EDGE_CASES = {
    "e_small5cm": "type: box\nsize: [0.05, 0.05, 0.05]\nmass: 0.2\n",
    "e_small_cyl": "type: cylinder\nradius: 0.025\nheight: 0.06\nmass: 0.2\n",
    "e_low3cm": "type: box\nsize: [0.2, 0.2, 0.03]\nmass: 0.5\n",
    "e_low4cm": "type: box\nsize: [0.2, 0.2, 0.04]\nmass: 0.5\n",
    "e_large50cm": "type: box\nsize: [0.5, 0.5, 0.5]\nmass: 2.0\n",
    "e_slab": "type: box\nsize: [0.02, 0.3, 0.3]\nmass: 0.5\n",
    "e_tall_thin": "type: cylinder\nradius: 0.03\nheight: 0.5\nmass: 0.3\n",
}


def _num(v: float) -> str:
    return f"{v:.4f}".rstrip("0").rstrip(".")


def _poly(points) -> str:
    return "[" + ", ".join(f"[{_num(x)}, {_num(y)}]" for x, y in points) + "]"


def _notched(kind: str, s: float, t: float) -> np.ndarray:
    h, a, b = s / 2, s / 2, t / 2
    shapes = {
        "L": [[0, 0], [s, 0], [s, t], [t, t], [t, s], [0, s]],
        "U": [[0, 0], [s, 0], [s, s], [s - t, s], [s - t, t], [t, t], [t, s], [0, s]],
        "T": [[-b, 0], [b, 0], [b, s - t], [h, s - t], [h, s], [-h, s], [-h, s - t], [-b, s - t]],
        "cross": [[b, -a], [b, -b], [a, -b], [a, b], [b, b], [b, a], [-b, a], [-b, b], [-a, b],
                  [-a, -b], [-b, -b], [-b, -a]],
    }  # fmt: skip
    p = np.array(shapes[kind], dtype=float)
    return p - p.mean(axis=0)


def write_objects(folder: Path, seed: int) -> list[Path]:
    """The sweep's object files (see the module docstring), written into ``folder``."""
    rng = np.random.default_rng(seed)
    mass = lambda: _num(rng.uniform(0.2, 2.0))  # noqa: E731
    height = lambda: _num(rng.uniform(0.03, 0.5))  # noqa: E731
    files: dict[str, str] = {}
    for i in range(6):
        a = rng.uniform(0.06, 0.45)
        b = max(a / rng.uniform(1.0, 4.0), 0.03)
        files[f"r_box{i}"] = f"type: box\nsize: [{_num(a)}, {_num(b)}, {height()}]\n"
        files[f"r_box{i}"] += f"mass: {mass()}\n"
    for i in range(4):
        files[f"r_cyl{i}"] = (f"type: cylinder\nradius: {_num(rng.uniform(0.03, 0.25))}\n"
                              f"height: {height()}\nmass: {mass()}\n")  # fmt: skip
    for i in range(6):
        n, r = int(rng.integers(3, 9)), rng.uniform(0.06, 0.45) / 2
        while True:
            ang = np.sort(rng.uniform(0, 2 * np.pi, n))
            gaps = np.diff(np.r_[ang, ang[0] + 2 * np.pi])
            if gaps.max() < np.pi * 0.95 and gaps.min() > 0.3:
                break
        rad = r * rng.uniform(0.75, 1.0, n)
        pts = np.c_[rad * np.cos(ang), rad * np.sin(ang)]
        pts = pts[ConvexHull(pts).vertices]
        rounded = f"round_radius: {_num(min(0.01, 0.1 * r))}\n" if i % 2 else ""
        files[f"r_poly{i}"] = (f"type: prism\npolygon: {_poly(pts)}\nheight: {height()}\n"
                               f"{rounded}mass: {mass()}\n")  # fmt: skip
    for kind in ("L", "U", "T", "cross"):
        s = float(rng.uniform(0.15, 0.4))
        p = _notched(kind, s, s * float(rng.uniform(0.25, 0.4)))
        files[f"r_{kind}"] = f"type: prism\npolygon: {_poly(p)}\nheight: {height()}\n"
        files[f"r_{kind}"] += f"mass: {mass()}\n"
    files["r_L_round"] = (f"type: prism\npolygon: {_poly(_notched('L', 0.3, 0.1))}\n"
                          "height: 0.15\nround_radius: 0.02\nround_vertices: [0, 1, 2, 4, 5]\n"
                          "mass: 0.7\n")  # fmt: skip
    files |= EDGE_CASES
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in sorted(files.items()):
        path = folder / f"{name}.yaml"
        path.write_text(f"# shape_sweep.py, seed {seed}\n{text}", encoding="utf-8")
        paths.append(path)
    return paths


def run_one(obj: Path, world: str, out: Path) -> dict:
    """One ``evaluate`` of ``obj`` in ``world``: its rows, toppled pushes, or its refusal."""
    out.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "pioneer_push_predictor.cli", "evaluate", "--objects", str(obj),
           "--predictors", ",".join(PREDICTORS), "--world", world, "--query-poses", "1",
           "--repeats", "1", "--workers", "1", "--out", str(out)]  # fmt: skip
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800, check=False)
    entry: dict = {"object": obj.stem, "world": world, "rc": proc.returncode,
                   "seconds": round(time.monotonic() - t0, 1)}  # fmt: skip
    summary = out / "summary.json"
    if proc.returncode != 0 or not summary.exists():
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and "%|" not in ln]
        entry["refused"] = lines[-1] if lines else f"exit {proc.returncode}"
        return entry
    s = json.loads(summary.read_text(encoding="utf-8"))
    entry["toppled"] = sum((s["protocol"].get("toppled_per_object") or {}).values())
    entry["rows"] = {
        r["predictor"]: {"best": r.get("best_d_norm_mean"), "kept": r.get("d_norm_mean"),
                         "n": r.get("n"), "failed": r.get("failed", 0)}
        for r in s["rows"] if r["object"] != "total"
    }  # fmt: skip
    return entry


def table(entries: list[dict]) -> tuple[list[str], dict]:
    lines: list[str] = []
    totals: dict[str, dict] = {}
    for world in ("nominal", "perturbed"):
        mine = [e for e in entries if e["world"] == world]
        lines += [f"\n### {world} world\n", "best prediction's mean d_norm (mean over the kept "
                  "ones)\n", "| object | pushes | " + " | ".join(PREDICTORS) + " |",
                  "|---" * (len(PREDICTORS) + 2) + "|"]  # fmt: skip
        scored = []
        for e in mine:
            if "refused" in e:
                lines.append(f"| {e['object']} | refused: {e['refused'][:160]} |")
                continue
            rows = e["rows"]
            cells = []
            for p in PREDICTORS:
                r = rows.get(p)
                ok = r is not None and r["best"] is not None
                cells.append(f"{r['best']:.3f} ({r['kept']:.3f})" if ok else "–")
            n = max((r["n"] or 0) for r in rows.values())
            lines.append(f"| {e['object']} | {n} ({e['toppled']} toppled) | " + " | ".join(cells)
                         + " |")  # fmt: skip
            if e["toppled"] == 0 and all(
                rows.get(p) and rows[p]["best"] is not None for p in PREDICTORS
            ):
                scored.append(rows)
        totals[world] = {
            "objects": len(scored),
            **{p: {"best": float(np.mean([r[p]["best"] for r in scored])),
                   "kept": float(np.mean([r[p]["kept"] for r in scored]))}
               for p in PREDICTORS if scored},
        }  # fmt: skip
        if scored:
            lines.append(f"| **mean over {len(scored)} objects** | | " + " | ".join(
                f"**{totals[world][p]['best']:.3f} ({totals[world][p]['kept']:.3f})**"
                for p in PREDICTORS) + " |")  # fmt: skip
    return lines, totals


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes-seed", type=int, default=20261217)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "shape_sweep")
    parser.add_argument(
        "--runs", type=Path, default=ROOT / "build" / "shape_sweep", help="evaluate runs' folder"
    )
    args = parser.parse_args()
    t0 = time.monotonic()
    objects = write_objects(args.out / "objects", args.shapes_seed)
    entries = []
    for world in ("nominal", "perturbed"):
        for k, obj in enumerate(objects, 1):
            entry = run_one(obj, world, args.runs / world / obj.stem)
            print(f"[{world} {k}/{len(objects)}] {obj.stem}: "
                  + (f"refused: {entry['refused']}" if "refused" in entry
                     else f"{entry['seconds']:.0f} s"), flush=True)  # fmt: skip
            entries.append(entry)
    lines, totals = table(entries)
    command = f"PYTHONPATH=$PWD python scripts/shape_sweep.py --shapes-seed {args.shapes_seed}"
    head = [f"`{command}` ({(time.monotonic() - t0) / 60:.0f} min; seed 0 of `evaluate`, "
            "the shipped model, predictor budget `default`)"]  # fmt: skip
    (args.out / "table.md").write_text("\n".join(head + lines) + "\n", encoding="utf-8")
    (args.out / "summary.json").write_text(
        json.dumps({"command": command, "totals": totals, "runs": entries}, indent=2) + "\n",
        encoding="utf-8",
    )
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
