"""Objects are data (docs/interfaces.md): object files, the shipped library, and prism geometry.

An object file is YAML describing one rigid object::

    type: box            # size: [x, y, z]
    type: cylinder       # radius, height
    type: prism          # polygon: [[x, y], ...] counter-clockwise, height,
                         # optional round_radius (+ round_vertices: [i, ...])
    mass: 0.5            # kg
    friction: 0.25       # optional: fixes the contact friction for this object

**Object frame**: origin at the middle of the object's height, z up; for boxes and
cylinders at the geometric centre, for prisms at the polygon's coordinate origin. An
upright object rests on the ground with its frame at ``z = height / 2``
(:attr:`ObjectSpec.rest_height`).

Prisms may be non-convex: :func:`convex_pieces` splits the (rounded) outline into convex
polygons (ear clipping into triangles, then Hertel–Mehlhorn merging), because MuJoCo
collides the convex hulls of meshes. Rounded vertices are arcs approximated by
:data:`ARC_SEGMENTS` segments.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.sim.errors import ObjectFileError

#: Segments of the polygonal arc that approximates a rounded vertex.
ARC_SEGMENTS = 8
#: Polygons with |signed area| below this (m²), or edges shorter than this (m), are degenerate.
MIN_AREA = 1e-6
MIN_EDGE = 1e-4
#: Cross products below this count as collinear in convexity tests (m²).
COLLINEAR_TOL = 1e-12

#: Where the shipped object files live (package data).
LIBRARY_DIR = Path(__file__).resolve().parent.parent / "data" / "objects"


class ObjectType(Enum):
    BOX = "box"
    CYLINDER = "cylinder"
    PRISM = "prism"


@dataclass(frozen=True)
class ObjectSpec:
    """One rigid object, as read from an object file (metres, kilograms).

    ``size``: ``(3,)`` box extents; ``radius``: cylinder radius; ``polygon``: ``(N, 2)``
    counter-clockwise prism outline *before* rounding; ``height``: extent along z for
    every type. ``friction``: ``None`` means "sample per rollout". ``text`` is the YAML the
    spec came from (stored with datasets so they are self-describing), ``source`` the file.
    """

    name: str
    type: ObjectType
    mass: float
    height: float
    size: tuple[float, float, float] | None = None
    radius: float | None = None
    polygon: tuple[tuple[float, float], ...] | None = None
    round_radius: float = 0.0
    round_vertices: tuple[int, ...] | None = None
    friction: float | None = None
    source: str = ""
    text: str = field(default="", repr=False, compare=False)

    @property
    def rest_height(self) -> float:
        """z of the object frame when the object stands upright on the ground (m)."""
        return 0.5 * self.height

    def outline(self) -> FloatArray:
        """``(M, 2)`` counter-clockwise footprint polygon (rounded; a 32-gon for cylinders)."""
        if self.type is ObjectType.BOX:
            assert self.size is not None  # every box has one (load_object)
            hx, hy = 0.5 * self.size[0], 0.5 * self.size[1]
            return np.array([[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
        if self.type is ObjectType.CYLINDER:
            angles = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False)
            return self.radius * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        return rounded_polygon(np.asarray(self.polygon), self.round_radius, self.round_vertices)


# ------------------------------------------------------------------------------ loading


def library() -> dict[str, Path]:
    """The shipped object library: name → file, sorted by name."""
    return {p.stem: p for p in sorted(LIBRARY_DIR.glob("*.yaml"))}


def load_object(name_or_path: str | Path) -> ObjectSpec:
    """An object by library name (``"training_cube"``) or by path to an object file.

    Raises :class:`ObjectFileError` naming the file (or the unknown name) and the problem.
    """
    text_name = str(name_or_path)
    lib = library()
    if text_name in lib:
        path = lib[text_name]
    else:
        path = Path(text_name)
        if not (path.suffix in (".yaml", ".yml") or path.exists()):
            names = ", ".join(lib)
            msg = f"unknown object {text_name!r}: not a library name ({names}) nor a file"
            raise ObjectFileError(msg)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        msg = f"object file {path}: cannot read it ({err.strerror or err})"
        raise ObjectFileError(msg) from err
    return parse_object(text, name=path.stem, source=str(path))


def parse_object(text: str, name: str = "object", source: str = "<string>") -> ObjectSpec:
    """Parse and check the YAML text of an object file (see the module docstring)."""
    where = f"object file {source}"
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        msg = f"{where}: not valid YAML ({err})"
        raise ObjectFileError(msg) from err
    if not isinstance(data, dict):
        msg = f"{where}: expected a mapping with a 'type' key, got {type(data).__name__}"
        raise ObjectFileError(msg)
    try:
        spec = _spec_from_mapping(data, name, source, text)
    except (TypeError, ValueError) as err:
        msg = f"{where}: {err}"
        raise ObjectFileError(msg) from err
    return spec


_KEYS = {
    ObjectType.BOX: {"size"},
    ObjectType.CYLINDER: {"radius", "height"},
    ObjectType.PRISM: {"polygon", "height", "round_radius", "round_vertices"},
}
_COMMON = {"type", "mass", "friction", "name"}


def _positive(data: dict, key: str) -> float:
    if key not in data:
        msg = f"missing key {key!r}"
        raise ValueError(msg)
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        msg = f"{key!r} must be a number, got {value!r}"
        raise ValueError(msg)
    if not np.isfinite(value) or value <= 0.0:
        msg = f"{key!r} must be a positive finite number, got {value!r}"
        raise ValueError(msg)
    return float(value)


def _spec_from_mapping(data: dict, name: str, source: str, text: str) -> ObjectSpec:
    kind = data.get("type")
    try:
        otype = ObjectType(kind)
    except ValueError:
        choices = ", ".join(t.value for t in ObjectType)
        msg = f"'type' must be one of {choices}, got {kind!r}"
        raise ValueError(msg) from None
    unknown = set(data) - _COMMON - _KEYS[otype]
    if unknown:
        msg = f"unknown keys for type {otype.value}: {', '.join(sorted(map(str, unknown)))}"
        raise ValueError(msg)
    mass = _positive(data, "mass")
    friction = _positive(data, "friction") if "friction" in data else None
    name = str(data.get("name", name))
    common: dict[str, Any] = {"name": name, "type": otype, "mass": mass, "friction": friction}
    common |= {"source": source, "text": text}
    if otype is ObjectType.BOX:
        size = data.get("size")
        if not isinstance(size, list) or len(size) != 3:
            msg = f"'size' must be a list [x, y, z], got {size!r}"
            raise ValueError(msg)
        sx, sy, sz = (_positive({"size": s}, "size") for s in size)
        return ObjectSpec(height=sz, size=(sx, sy, sz), **common)
    if otype is ObjectType.CYLINDER:
        return ObjectSpec(
            height=_positive(data, "height"), radius=_positive(data, "radius"), **common
        )
    return _prism(data, common)


def _prism(data: dict, common: dict) -> ObjectSpec:
    raw = data.get("polygon")
    try:
        polygon = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError):
        polygon = np.zeros((0,))
    if polygon.ndim != 2 or polygon.shape[1] != 2 or len(polygon) < 3:
        msg = f"'polygon' must be a list of at least 3 [x, y] points, got {raw!r}"
        raise ValueError(msg)
    if not np.all(np.isfinite(polygon)):
        msg = "'polygon' holds non-finite coordinates"
        raise ValueError(msg)
    check_polygon(polygon)
    height = _positive(data, "height")
    round_radius = _positive(data, "round_radius") if "round_radius" in data else 0.0
    vertices = data.get("round_vertices")
    if vertices is not None:
        if "round_radius" not in data:
            msg = "'round_vertices' needs 'round_radius'"
            raise ValueError(msg)
        ok = isinstance(vertices, list) and all(
            isinstance(i, int) and not isinstance(i, bool) and 0 <= i < len(polygon)
            for i in vertices
        )
        if not ok:
            n = len(polygon)
            msg = f"'round_vertices' must list vertex indices in [0, {n}), got {vertices!r}"
            raise ValueError(msg)
        vertices = tuple(sorted(set(vertices)))
    rounded = rounded_polygon(polygon, round_radius, vertices)  # raises if impossible
    check_polygon(rounded)
    return ObjectSpec(
        height=height,
        polygon=tuple((float(x), float(y)) for x, y in polygon),
        round_radius=round_radius,
        round_vertices=vertices,
        **common,
    )


# ----------------------------------------------------------------------- polygon geometry


def signed_area(polygon: FloatArray) -> float:
    """Shoelace area (m²), positive for counter-clockwise polygons ``(N, 2)``."""
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _cross(o: FloatArray, a: FloatArray, b: FloatArray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _segments_cross(p1, p2, q1, q2) -> bool:
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    return (d1 * d2 < 0.0) and (d3 * d4 < 0.0)


def check_polygon(polygon: FloatArray) -> None:
    """Raise ValueError unless ``(N, 2)`` is a simple counter-clockwise polygon."""
    area = signed_area(polygon)
    if abs(area) < MIN_AREA:
        msg = f"polygon is degenerate (area {area:.2e} m²)"
        raise ValueError(msg)
    if area < 0.0:
        msg = "polygon must be counter-clockwise (its signed area is negative)"
        raise ValueError(msg)
    edges = np.linalg.norm(np.roll(polygon, -1, axis=0) - polygon, axis=1)
    if np.any(edges < MIN_EDGE):
        msg = f"polygon has a repeated vertex or an edge shorter than {MIN_EDGE} m"
        raise ValueError(msg)
    n = len(polygon)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _segments_cross(polygon[i], polygon[(i + 1) % n], polygon[j], polygon[(j + 1) % n]):
                msg = f"polygon is not simple: edges {i} and {j} cross"
                raise ValueError(msg)


def rounded_polygon(
    polygon: FloatArray, radius: float, vertices: tuple[int, ...] | None = None
) -> FloatArray:
    """Replace convex vertices by circular arcs of ``radius`` (all if ``vertices`` is None).

    Each arc is tangent to both edges and has :data:`ARC_SEGMENTS` segments. Raises
    ValueError if a vertex to round is reflex or the arcs do not fit on the edges.
    """
    polygon = np.asarray(polygon, dtype=np.float64)
    if radius <= 0.0:
        return polygon
    n = len(polygon)
    chosen = range(n) if vertices is None else vertices
    cut = np.zeros(n)  # distance from each vertex to its tangent points
    for i in chosen:
        prev, cur, nxt = polygon[i - 1], polygon[i], polygon[(i + 1) % n]
        a, b = prev - cur, nxt - cur
        if _cross(prev, cur, nxt) <= 0.0:
            msg = f"vertex {i} is reflex or flat and cannot be rounded"
            raise ValueError(msg)
        cos = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
        theta = np.arccos(np.clip(cos, -1.0, 1.0))  # interior angle
        cut[i] = radius / np.tan(0.5 * theta)
    for i in range(n):
        j = (i + 1) % n
        if cut[i] + cut[j] > np.linalg.norm(polygon[j] - polygon[i]) + MIN_EDGE:
            msg = f"round_radius {radius} m is too large for edge {i}"
            raise ValueError(msg)
    out = []
    for i in range(n):
        cur = polygon[i]
        if cut[i] == 0.0:
            out.append(cur)
            continue
        u_prev = (polygon[i - 1] - cur) / np.linalg.norm(polygon[i - 1] - cur)
        u_next = (polygon[(i + 1) % n] - cur) / np.linalg.norm(polygon[(i + 1) % n] - cur)
        t0, t1 = cur + cut[i] * u_prev, cur + cut[i] * u_next
        bis = u_prev + u_next
        bis /= np.linalg.norm(bis)
        centre = cur + bis * np.sqrt(cut[i] ** 2 + radius**2)
        a0 = np.arctan2(*(t0 - centre)[::-1])
        a1 = np.arctan2(*(t1 - centre)[::-1])
        sweep = (a1 - a0) % (2.0 * np.pi)  # counter-clockwise from t0 to t1
        angles = a0 + sweep * np.linspace(0.0, 1.0, ARC_SEGMENTS + 1)
        out.extend(centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=-1))
    result = np.asarray(out)
    keep = np.linalg.norm(result - np.roll(result, 1, axis=0), axis=1) > MIN_EDGE
    return result[keep]


def _is_convex(polygon: FloatArray) -> bool:
    n = len(polygon)
    return all(
        _cross(polygon[i - 1], polygon[i], polygon[(i + 1) % n]) >= -COLLINEAR_TOL
        for i in range(n)
    )


def _ear_clip(polygon: FloatArray) -> list[list[int]]:
    """Triangles (vertex index triples, counter-clockwise) of a simple CCW polygon."""
    remaining = list(range(len(polygon)))
    triangles: list[list[int]] = []
    guard = 0
    while len(remaining) > 3:
        guard += 1
        if guard > 10 * len(polygon) ** 2:
            msg = "polygon could not be triangulated (is it simple?)"
            raise ValueError(msg)
        m = len(remaining)
        for k in range(m):
            ia, ib, ic = remaining[k - 1], remaining[k], remaining[(k + 1) % m]
            a, b, c = polygon[ia], polygon[ib], polygon[ic]
            if _cross(a, b, c) <= COLLINEAR_TOL:
                continue  # reflex or flat corner: not an ear
            inside = False
            for j in remaining:
                if j in (ia, ib, ic):
                    continue
                p = polygon[j]
                if _cross(a, b, p) >= 0 and _cross(b, c, p) >= 0 and _cross(c, a, p) >= 0:
                    inside = True
                    break
            if not inside:
                triangles.append([ia, ib, ic])
                remaining.pop(k)
                break
    triangles.append(remaining)
    return triangles


def convex_pieces(polygon: FloatArray) -> list[FloatArray]:
    """Split a simple CCW polygon ``(N, 2)`` into convex CCW polygons (Hertel–Mehlhorn).

    A convex polygon is returned whole. Otherwise: ear-clip into triangles, then merge
    pieces across shared diagonals while the union stays convex.
    """
    polygon = np.asarray(polygon, dtype=np.float64)
    if _is_convex(polygon):
        return [polygon]
    pieces = _ear_clip(polygon)
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                union = _merge(pieces[i], pieces[j])
                if union is not None and _is_convex(polygon[union]):
                    pieces[i] = union
                    pieces.pop(j)
                    merged = True
                    break
            if merged:
                break
    return [polygon[p] for p in pieces]


def _merge(p: list[int], q: list[int]) -> list[int] | None:
    """Union of two CCW index polygons sharing an edge (a→b in p, b→a in q), else None."""
    for k in range(len(p)):
        a, b = p[k], p[(k + 1) % len(p)]
        for m in range(len(q)):
            if q[m] == b and q[(m + 1) % len(q)] == a:
                # p from b round to a, then q's vertices strictly between a and b.
                p_part = [p[(k + 1 + t) % len(p)] for t in range(len(p))]  # b ... a
                q_part = [q[(m + 2 + t) % len(q)] for t in range(len(q) - 2)]
                return p_part + q_part
    return None


def convex_hull_edges(polygon: FloatArray) -> list[int]:
    """Indices ``i`` of edges ``polygon[i] → polygon[i+1]`` that lie on the convex hull."""
    n = len(polygon)
    edges = []
    for i in range(n):
        a, b = polygon[i], polygon[(i + 1) % n]
        sides = [_cross(a, b, polygon[j]) for j in range(n) if j not in (i, (i + 1) % n)]
        if min(sides) >= -1e-9:
            edges.append(i)
    return edges
