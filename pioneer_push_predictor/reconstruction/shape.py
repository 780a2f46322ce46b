"""A collision shape from one depth shot: an upright prism (footprint polygon × height).

Input: what ``/surface_features`` carries — feature positions and their outward normals
(the feature frames' z axes, oriented towards the camera), in ``odom`` with the ground at
``z = 0`` — and, when known, the camera's position and the raw object points (they help;
nothing needs them). Output: a :class:`Reconstruction`.

Method (details and failure cases: ``docs/physics_predictor.md``):

1. **Height** from the top: the median height of the upward-facing features when there are
   enough of them; else the highest feature plus half the feature spacing (the top edge
   seen from below).
2. **Visible footprint**: every point of an upright prism projects into its footprint, so
   the ground-plane projection of all features, rasterised and closed over the feature
   spacing, is a part of the footprint. When the top face is seen over most of that
   region (:attr:`ReconstructionSettings.top_coverage`), it *is* the footprint
   (:attr:`Completion.TOP`), shrunk by the inflation its depth noise causes
   (:attr:`ReconstructionSettings.noise_shrink`).
3. **Completion of the unseen side** otherwise, along the viewing direction (from the
   camera position, or the mean horizontal normal of the side features: they face the
   camera): a circle when the side features fit one (:attr:`Completion.CIRCLE`); else
   point symmetry about the midpoint of the two silhouette points (for a centrally
   symmetric body seen from afar those are antipodal) (:attr:`Completion.SYMMETRY`);
   when that leaves the object thinner along the view than
   :attr:`ReconstructionSettings.min_depth_ratio` × its width (one face seen face-on:
   symmetry adds nothing) the visible front is extruded away from the camera to the prior
   depth (:attr:`Completion.PRIOR`).
4. **Free-space carving**: no material is left on a camera ray in front of a surface it
   saw — cells of the completed footprint that a ray to a seen point crosses below the
   object's height are removed (with the camera position, exactly; without it, rays
   descend at :attr:`ReconstructionSettings.assumed_elevation`).
5. The occupied cells' outline becomes the polygon: the convex hull when that hull is
   filled to :attr:`ReconstructionSettings.convex_fill` (a convex object), else the hull
   minus its real notches, traced and simplified (a non-convex footprint such as a T or
   an L; notches too thin or too small to be more than noise are ignored).
6. A seen top that fills its smallest bounding rectangle
   (:attr:`ReconstructionSettings.box_fill`) becomes that rectangle: straight faces.
7. Else a seen top whose outline a regular polygon fits
   (:attr:`ReconstructionSettings.regular_residual`) becomes that polygon: the traced
   outline rounds corners off, and an octagon would pass for a circle.
8. A round footprint — a circle completion, or a seen top whose outline has a circle's
   shape (:attr:`ReconstructionSettings.round_residual`) — has a
   :attr:`Reconstruction.radius` and becomes a cylinder (:meth:`Reconstruction.spec`): a
   polygon's facets would catch on the bumper.
9. Any other convex footprint is cut back to the lines of its seen faces: groups of side
   features with one normal (:attr:`ReconstructionSettings.face_min_features`), whose
   depth noise made the traced face bulge towards the camera. A seen top is fitted
   before the rectangle test (6) and, when its traced outline is not a regular polygon,
   before the regular-polygon test (7); the round test (8) reads the traced outline.

:meth:`Reconstruction.with_depth_scale` stretches the completed (unseen) part along the
view, for ensembles that sample what the shot cannot tell.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError, cKDTree

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, wrap_angle
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.reconstruction.errors import ReconstructionError
from pioneer_push_predictor.sim.objects import (
    ObjectSpec,
    ObjectType,
    check_polygon,
    convex_pieces,
    signed_area,
)


class Completion(Enum):
    """How the unseen part of the footprint was filled in (see the module docstring)."""

    TOP = "top"
    CIRCLE = "circle"
    SYMMETRY = "symmetry"
    PRIOR = "prior"


@dataclass(frozen=True)
class ReconstructionSettings:
    """Every number of the reconstruction (m, rad); defaults chosen on the training cube
    and cylinder (never on test objects)."""

    #: Features lower than this are ground clutter, not object.
    min_height: float = 0.008
    #: Normals within this angle of +z are the top face; within this of horizontal, sides.
    top_angle: float = float(np.deg2rad(25.0))
    side_angle: float = float(np.deg2rad(30.0))
    #: Fewer top features than this: the top is not seen.
    min_top_features: int = 12
    #: Raster cell of the footprint (m).
    cell: float = 0.004
    #: Closing radius over the feature spacing (× the median nearest-neighbour distance).
    closing_factor: float = 1.0
    #: The top counts as seen when it covers this share of the visible footprint and its
    #: features are not sparser than this × the side features' (a top seen at a grazing
    #: angle loses its far part: its features thin out first).
    top_coverage: float = 0.6
    top_sparse_ratio: float = 1.8
    #: Circle completion: RMS radial residual at most this (m), normals within this angle
    #: of radial (rad), visible arc at least this (rad), radius in this range (m).
    circle_residual: float = 0.004
    circle_normal_angle: float = float(np.deg2rad(20.0))
    circle_min_arc: float = float(np.deg2rad(50.0))
    circle_radius: tuple[float, float] = (0.02, 0.4)
    #: A footprint read from a seen top is round — simulated as a cylinder — when its
    #: outline, sampled every ``round_sample`` m, has the shape of a circle: its radial
    #: residual about the fitted circle, as a Fourier series in the angle, holds at most
    #: ``round_residual`` × the radius (RMS) in harmonics 3 to ``round_harmonics`` — where
    #: a polygon's corners are (an n-gon's at n) — at most ``round_ellipse`` × the radius
    #: in harmonic 2 (an elongation: the perturbed camera's depth noise and quantisation
    #: stretch a round top's outline by up to 7 % of its radius along the view), and
    #: nowhere more than ``round_max_residual`` (m) once harmonics 0–2 are removed (no
    #: flat or bite out of the circle). Chosen on validation shots
    #: (``scripts/round_check.py``): cylinders' outlines 0.009–0.020 × r in harmonics 3+
    #: in both worlds (harmonic 2: ≤ 0.016 nominal, ≤ 0.068 perturbed); a 5 cm hexagon
    #: 0.027–0.039 nominal and 0.046–0.073 perturbed, pentagonal prisms 0.050–0.071,
    #: the rounded square 0.052–0.069, the cube 0.09–0.10; a 10 cm octagon (0.016–0.032)
    #: passes for round in most shots.
    #: A footprint read from a seen top that fills at least this share of
    #: its smallest bounding rectangle is that rectangle, shrunk to the footprint's area:
    #: four straight faces, where a noisy outline's bowed faces would roll on the bumper.
    #: Chosen on validation shots (``scripts/round_check.py``): boxes fill 0.969–0.988 in
    #: the nominal world and 0.950–0.975 in the perturbed one (a tall box seen at a grazing
    #: angle 0.88); the rounded square 0.920–0.934 and 0.895–0.913, other shapes ≤ 0.82.
    box_fill: float = 0.945
    #: A seen top (not a rectangle) is a regular polygon of ``n`` sides (``n`` in
    #: ``regular_sides``) — corners and straight faces, where the traced outline rounds
    #: the corners off and a round test would take an octagon for a circle — when a
    #: regular n-gon fits its outline (RMS radial residual, sampled every
    #: ``round_sample`` m) within ``regular_residual`` × its circumradius and at most
    #: ``regular_gain`` × the circle's residual. Chosen on validation shots
    #: (``scripts/round_check.py``): in the nominal world pentagonal prisms fit a pentagon
    #: within 0.9–2.0 % (0.16–0.36 × the circle's residual), the tall triangular prism a
    #: triangle within 0.6–1.2 %, the octagon an octagon within 1.0–1.6 % (0.56–0.97 ×);
    #: cylinders' best n-gon is 1.5–2.3 × worse than their circle (1.02–1.50 × in the
    #: perturbed world), the rounded square's square 3.5–3.8 %, the 5 cm hexagon's hexagon
    #: 2.7–3.0 %. The perturbed world's stretched outlines fit few (a pentagon in 2 of 8
    #: shots, a triangle in 1 of 4).
    regular_sides: tuple[int, int] = (3, 8)
    regular_residual: float = 0.025
    regular_gain: float = 0.8
    round_residual: float = 0.0235
    round_harmonics: int = 12
    round_ellipse: float = 0.08
    round_max_residual: float = 0.010
    round_sample: float = 0.002
    #: A completion thinner along the view than this × its width falls back to the prior.
    min_depth_ratio: float = 0.5
    #: Prior depth along the view (× the visible width) for what the shot cannot show.
    prior_depth_ratio: float = 1.0
    #: Carving without a camera position: rays descend at this elevation (rad).
    assumed_elevation: float = float(np.deg2rad(25.0))
    #: Cells this close (m) to a seen point are never carved (noise).
    carve_margin: float = 0.012
    #: The footprint's cells are closed over this radius (m) before the convexity test and
    #: the outline: notches narrower than about twice it are not resolved.
    outline_closing: float = 0.015
    #: A convex hull filled to at least this share is used as the footprint.
    convex_fill: float = 0.9
    #: A non-convex outline needing more convex pieces than this falls back to the hull
    #: (each piece is a MuJoCo geom with its own contacts: cost grows with the count).
    max_pieces: int = 4
    #: Outline simplification tolerance (m) of non-convex and of convex footprints.
    simplify: float = 0.006
    convex_simplify: float = 0.0015
    #: A non-convex footprint is its hull minus its notches: the connected parts of the
    #: hull's cells outside the footprint that an opening of radius ``notch_opening`` (m)
    #: leaves and that hold at least ``notch_share`` of the hull, each cut out as its
    #: convex hull. Depth noise frays faces into slivers and corners into small bites; a
    #: real notch (an L's, a T's) is centimetres wide and a good part of the hull.
    notch_opening: float = 0.01
    notch_share: float = 0.05
    #: Dents of a non-convex outline shallower than this (m) are filled before it is split
    #: into convex pieces: depth noise roughens a straight face into a row of shallow
    #: dents, each one more piece, while a real notch (an L's, a T's) is centimetres deep.
    dent_depth: float = 0.02
    #: The footprint is grown by this (m): features sit on the surface, not beyond it.
    edge_margin: float = 0.0
    #: A footprint read from a seen top is shrunk by this × the top features' height
    #: noise (their robust spread about the median, m) along its outline: depth noise
    #: scatters the edge features outwards, and the closing over their spacing keeps the
    #: outermost. Fitted on validation shots (``scripts/reconstruction_check.py``: the
    #: per-side inflation is ≈ 5 × that spread, 1–2 mm nominal, up to 9 mm in the
    #: perturbed world).
    noise_shrink: float = 5.0
    #: Seen faces: side features whose normals agree within ``face_angle`` — at least
    #: ``face_min_features`` of them, spanning at least ``face_min_length`` (m) — are a
    #: face, whose line (the features' median offset, direction within ``face_turn`` of
    #: their normals') cuts a convex footprint back by at most ``face_max_cut`` of its
    #: area and ``face_max_depth`` (m) deep. Depth noise scatters a face's features both
    #: ways along the view, and the closing over them keeps the outermost: a seen face
    #: bulges towards the camera by a centimetre or two; a line deeper inside the hull is
    #: not a bulge (a notch's face, when the footprint fell back to its hull).
    #: 0 features = off.
    face_min_features: int = 30
    face_min_length: float = 0.05
    face_angle: float = float(np.deg2rad(20.0))
    face_turn: float = float(np.deg2rad(10.0))
    face_max_cut: float = 0.15
    face_max_depth: float = 0.025

    def __post_init__(self) -> None:
        if not (self.cell > 0.0 and self.closing_factor >= 0.0 and self.simplify >= 0.0):
            msg = f"reconstruction settings need cell > 0 and non-negative factors: {self}"
            raise ReconstructionError(msg)


@dataclass(frozen=True)
class Reconstruction:
    """An upright prism in the world (``odom``) frame.

    ``footprint``: ``(M, 2)`` counter-clockwise polygon (m, world x, y); ``height`` m;
    ``completion``; ``view``: ``(2,)`` unit horizontal direction from the camera towards
    the object; ``seen_far``: the largest coordinate along ``view`` of anything seen (m,
    world); ``width``: extent across the view (m); ``spacing``: median feature spacing (m);
    ``top_features``: how many upward-facing features there were; ``radius`` (m): set
    when the footprint is a circle (then a 32-gon about its centre), which
    :meth:`spec` makes a cylinder.
    """

    footprint: FloatArray
    height: float
    completion: Completion
    view: FloatArray
    seen_far: float
    width: float
    spacing: float
    top_features: int
    radius: float | None = None

    @property
    def depth(self) -> float:
        """Extent of the footprint along the view (m)."""
        w = self.footprint @ self.view
        return float(w.max() - w.min())

    @property
    def area(self) -> float:
        return signed_area(self.footprint)

    @property
    def centroid(self) -> FloatArray:
        """``(2,)`` area centroid of the footprint."""
        return area_centroid(self.footprint)

    def with_depth_scale(self, scale: float) -> Reconstruction:
        """The same shape with its unseen part (beyond :attr:`seen_far` along the view)
        stretched by ``scale`` along the view; unchanged for a seen top or a circle."""
        if self.completion in (Completion.TOP, Completion.CIRCLE) or scale == 1.0:
            return self
        w = self.footprint @ self.view
        beyond = np.maximum(w - self.seen_far, 0.0)
        moved = self.footprint + np.outer(beyond * (scale - 1.0), self.view)
        try:
            check_polygon(moved)
        except ValueError:
            return self
        return replace(self, footprint=moved)

    def frame(self, yaw: float = 0.0) -> FloatArray:
        """``(7,)`` world pose of the prism's object frame: footprint centroid at mid
        height, turned by ``yaw``."""
        c = self.centroid
        return make_pose([c[0], c[1], 0.5 * self.height], quat_from_yaw(yaw))

    def spec(self, mass: float, yaw: float = 0.0, name: str = "reconstruction") -> ObjectSpec:
        """The prism as an :class:`ObjectSpec` in :meth:`frame` coordinates: a cylinder
        (MuJoCo's smooth primitive) when the footprint is a circle (:attr:`radius`), else
        a prism of the footprint."""
        if self.radius is not None:
            return ObjectSpec(
                name=name,
                type=ObjectType.CYLINDER,
                mass=float(mass),
                height=float(self.height),
                radius=float(self.radius),
                source="<reconstruction>",
            )
        c, s = np.cos(yaw), np.sin(yaw)
        local = (self.footprint - self.centroid) @ np.array([[c, -s], [s, c]])
        return ObjectSpec(
            name=name,
            type=ObjectType.PRISM,
            mass=float(mass),
            height=float(self.height),
            polygon=tuple((float(x), float(y)) for x, y in local),
            source="<reconstruction>",
        )


# ------------------------------------------------------------------------------ helpers


def area_centroid(polygon: FloatArray) -> FloatArray:
    """``(2,)`` area centroid of a simple polygon ``(M, 2)``."""
    q = np.roll(polygon, -1, axis=0)
    cross = polygon[:, 0] * q[:, 1] - q[:, 0] * polygon[:, 1]
    a = 0.5 * cross.sum()
    return np.array(
        [((polygon[:, 0] + q[:, 0]) * cross).sum(), ((polygon[:, 1] + q[:, 1]) * cross).sum()]
    ) / (6.0 * a)


def _unit(v: FloatArray) -> FloatArray:
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else np.array([1.0, 0.0])


def _hull_polygon(xy: FloatArray) -> FloatArray:
    """Counter-clockwise convex hull vertices of ``(N, 2)`` points."""
    try:
        hull = ConvexHull(xy)
    except (QhullError, ValueError) as err:
        msg = f"the footprint is degenerate ({len(xy)} points on a line or fewer than 3)"
        raise ReconstructionError(msg) from err
    return xy[hull.vertices]


def _fit_circle(xy: FloatArray, normals: FloatArray, s: ReconstructionSettings):
    """``(centre (2,), radius)`` if the side points ``xy`` with normals lie on a circle."""
    fit = _least_squares_circle(xy)
    if fit is None:
        return None
    centre, radius = fit
    if not s.circle_radius[0] <= radius <= s.circle_radius[1]:
        return None
    rel = xy - centre
    dist = np.linalg.norm(rel, axis=1)
    if np.sqrt(np.mean((dist - radius) ** 2)) > s.circle_residual:
        return None
    radial = rel / np.maximum(dist[:, None], 1e-9)
    n = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-9)
    if (
        np.median(np.arccos(np.clip(np.sum(radial * n, axis=1), -1.0, 1.0)))
        > s.circle_normal_angle
    ):
        return None
    angles = np.sort(np.arctan2(rel[:, 1], rel[:, 0]))
    gaps = np.diff(np.r_[angles, angles[0] + 2.0 * np.pi])
    if 2.0 * np.pi - gaps.max() < s.circle_min_arc:
        return None
    return centre, radius


def _ring(centre: FloatArray, radius: float) -> FloatArray:
    """The 32-gon of a circle (the footprint polygon of a round reconstruction)."""
    angles = np.linspace(0.0, 2.0 * np.pi, 32, endpoint=False)
    return centre + radius * np.stack([np.cos(angles), np.sin(angles)], -1)


def _least_squares_circle(xy: FloatArray) -> tuple[FloatArray, float] | None:
    """``(centre (2,), radius)`` of the algebraic least-squares circle through ``xy``
    ``(N, 2)``; None for fewer than 10 points or a degenerate fit."""
    if len(xy) < 10:
        return None
    sol, *_ = np.linalg.lstsq(np.c_[2.0 * xy, np.ones(len(xy))], np.sum(xy * xy, axis=1),
                              rcond=None)  # fmt: skip
    centre = sol[:2]
    radius2 = sol[2] + centre @ centre
    if radius2 <= 0.0:
        return None
    return centre, float(np.sqrt(radius2))


def outline_circle(
    polygon: FloatArray, sample: float
) -> tuple[FloatArray, float, FloatArray] | None:
    """The circle fitted to the outline of the closed ``polygon`` ``(M, 2)`` sampled every
    ``sample`` m: ``(centre (2,), radius, radial residuals (K,))``, or None (degenerate)."""
    fit = _outline_fit(polygon, sample)
    return None if fit is None else fit[:3]


def _outline_fit(polygon: FloatArray, sample: float):
    """:func:`outline_circle` plus the samples' angles about the centre ``(K,)``."""
    q = np.roll(polygon, -1, axis=0)
    pts = []
    for a, b in zip(polygon, q, strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / sample)))
        pts.append(a + (np.arange(n)[:, None] / n) * (b - a))
    xy = np.concatenate(pts)
    fit = _least_squares_circle(xy)
    if fit is None:
        return None
    centre, radius = fit
    d = xy - centre
    return centre, radius, np.linalg.norm(d, axis=1) - radius, np.arctan2(d[:, 1], d[:, 0])


class RoundnessMeasures(NamedTuple):
    """How far a closed outline is from a circle, as shares of the fitted ``radius`` (m):
    ``ellipse`` the amplitude of the radial residual's harmonic 2 (an elongation),
    ``polygon`` the RMS of harmonics 3 to ``harmonics`` (corners), ``max_residual`` (m)
    the largest residual left once harmonics 0–2 are removed (a flat or a bite)."""

    centre: FloatArray
    radius: float
    ellipse: float
    polygon: float
    max_residual: float


def roundness(polygon: FloatArray, sample: float, harmonics: int) -> RoundnessMeasures | None:
    """The :class:`RoundnessMeasures` of the closed ``polygon`` ``(M, 2)``, its outline
    sampled every ``sample`` m (about uniform in the angle for a near-circle: the Fourier
    coefficients are a least-squares fit over the samples); None when degenerate."""
    fit = _outline_fit(polygon, sample)
    if fit is None:
        return None
    centre, radius, residual, angle = fit
    k = np.arange(1, harmonics + 1)
    basis = np.column_stack([np.ones_like(angle), np.cos(np.outer(angle, k)),
                             np.sin(np.outer(angle, k))])  # fmt: skip
    if len(angle) <= basis.shape[1]:
        return None
    coef, *_ = np.linalg.lstsq(basis, residual, rcond=None)
    cos_c, sin_c = coef[1 : harmonics + 1], coef[harmonics + 1 :]
    amplitude = np.hypot(cos_c, sin_c)
    low_order = [0, 1, 2, harmonics + 1, harmonics + 2]  # harmonics 0, 1 and 2
    low = basis[:, low_order] @ coef[low_order]
    return RoundnessMeasures(
        centre,
        radius,
        float(amplitude[1] / radius),
        float(np.sqrt(0.5 * np.sum(amplitude[2:] ** 2)) / radius),
        float(np.abs(residual - low).max()),
    )


def min_area_rectangle(polygon: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    """``(centre (2,), size (2,), angle)`` of the smallest rectangle holding ``polygon``
    ``(M, 2)`` (one of its sides lies on an edge of the convex hull)."""
    hull = _hull_polygon(polygon)
    best = None
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        edge = b - a
        if not np.any(edge):
            continue
        angle = float(np.arctan2(edge[1], edge[0]))
        c, sn = np.cos(angle), np.sin(angle)
        local = hull @ np.array([[c, -sn], [sn, c]])
        lo, hi = local.min(axis=0), local.max(axis=0)
        area = float(np.prod(hi - lo))
        if best is None or area < best[0]:
            mid = 0.5 * (lo + hi)
            centre = np.array([[c, sn], [-sn, c]]).T @ mid
            best = (area, centre, hi - lo, angle)
    assert best is not None  # a hull has edges
    return best[1], best[2], best[3]


def _rectangle(centre: FloatArray, size: FloatArray, angle: float) -> FloatArray:
    """The counter-clockwise corners of a rectangle."""
    c, sn = np.cos(angle), np.sin(angle)
    half = 0.5 * size
    local = np.array([[half[0], -half[1]], [half[0], half[1]], [-half[0], half[1]],
                      [-half[0], -half[1]]])  # fmt: skip
    return centre + local @ np.array([[c, sn], [-sn, c]])


def _rectangular_footprint(footprint: FloatArray, s: ReconstructionSettings):
    """The rectangle of ``footprint``'s area on its smallest bounding rectangle, when the
    footprint fills at least :attr:`~ReconstructionSettings.box_fill` of that; else None."""
    centre, size, angle = min_area_rectangle(footprint)
    box_area = float(np.prod(size))
    if box_area <= 0.0 or abs(signed_area(footprint)) < s.box_fill * box_area:
        return None
    scale = np.sqrt(abs(signed_area(footprint)) / box_area)
    return _rectangle(centre, scale * size, angle)


def _regular_radius(theta: FloatArray, radius: float, phase: float, n: int) -> FloatArray:
    """The distance from its centre to the outline of a regular ``n``-gon of circumradius
    ``radius`` with a corner at angle ``phase``, along the angles ``theta``."""
    half = np.pi / n
    u = np.mod(theta - phase, 2.0 * half) - half
    return radius * np.cos(half) / np.cos(u)


class RegularFit(NamedTuple):
    """A regular polygon fitted to an outline: ``sides``, ``centre`` (2,), circumradius
    ``radius`` (m), ``phase`` (rad, the angle of a corner), ``rms`` (m, radial residual)
    and ``circle_rms`` (m, the fitted circle's)."""

    sides: int
    centre: FloatArray
    radius: float
    phase: float
    rms: float
    circle_rms: float

    def corners(self) -> FloatArray:
        """``(sides, 2)`` counter-clockwise corners."""
        a = self.phase + 2.0 * np.pi * np.arange(self.sides) / self.sides
        return self.centre + self.radius * np.stack([np.cos(a), np.sin(a)], -1)


def regular_fit(
    polygon: FloatArray, sample: float, sides: tuple[int, int], candidates: int = 2
) -> RegularFit | None:
    """The regular polygon with ``sides[0]``–``sides[1]`` sides that best fits the outline
    of the closed ``polygon`` ``(M, 2)`` sampled every ``sample`` m: least squares on the
    radial residual, from the circle fit and the phase of the residual's harmonic n, for
    the ``candidates`` side counts whose harmonics are strongest (an n-gon's corners put
    its residual's power at n); None when degenerate."""
    from scipy.optimize import least_squares

    fit = _outline_fit(polygon, sample)
    if fit is None:
        return None
    centre, radius, residual, angle = fit
    xy = centre + (radius + residual)[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
    circle_rms = float(np.sqrt(np.mean(residual**2)))

    def radial(p: FloatArray, n: int) -> FloatArray:
        d = xy - p[:2]
        return np.hypot(d[:, 0], d[:, 1]) - _regular_radius(
            np.arctan2(d[:, 1], d[:, 0]), p[2], p[3], n
        )

    ns = np.arange(sides[0], sides[1] + 1)
    cos_n = (residual[:, None] * np.cos(np.outer(angle, ns))).mean(axis=0)
    sin_n = (residual[:, None] * np.sin(np.outer(angle, ns))).mean(axis=0)
    strongest = ns[np.argsort(-np.hypot(cos_n, sin_n), kind="stable")[:candidates]]
    best: RegularFit | None = None
    for n in (int(k) for k in strongest):
        i = n - sides[0]
        phase0 = float(np.arctan2(sin_n[i], cos_n[i])) / n
        for phase in (phase0, phase0 + np.pi / n):  # corners at the peaks, or between
            start = np.array([centre[0], centre[1], radius, phase])
            sol = least_squares(
                radial, start, args=(n,), method="lm", x_scale=[0.01, 0.01, 0.01, 0.1]
            )
            rms = float(np.sqrt(np.mean(sol.fun**2)))
            if sol.x[2] > 0.0 and (best is None or rms < best.rms):
                best = RegularFit(n, sol.x[:2].copy(), float(sol.x[2]), float(sol.x[3]), rms,
                                  circle_rms)  # fmt: skip
    return best


def _regular_footprint(footprint: FloatArray, s: ReconstructionSettings):
    """The corners of the regular polygon that fits ``footprint``'s outline within the
    regular limits (:attr:`~ReconstructionSettings.regular_residual`, ``regular_gain``),
    else None."""
    fit = regular_fit(footprint, s.round_sample, s.regular_sides)
    if fit is None or fit.rms > s.regular_residual * fit.radius:
        return None
    if fit.rms > s.regular_gain * fit.circle_rms:
        return None
    return fit.corners()


def _round_footprint(footprint: FloatArray, s: ReconstructionSettings):
    """``(centre (2,), radius)`` when the closed polygon ``footprint`` is a circle (its
    outline sampled every :attr:`~ReconstructionSettings.round_sample` m has a circle's
    :func:`roundness` within the round limits), else None."""
    m = roundness(footprint, s.round_sample, s.round_harmonics)
    if m is None or not s.circle_radius[0] <= m.radius <= s.circle_radius[1]:
        return None
    if m.polygon > s.round_residual or m.ellipse > s.round_ellipse:
        return None
    if m.max_residual > s.round_max_residual:
        return None
    return m.centre, m.radius


class _Grid:
    """A raster over the ground plane: cell ``(i, j)`` covers x from ``x0 + i·c``."""

    def __init__(self, lo: FloatArray, hi: FloatArray, cell: float) -> None:
        self.cell = cell
        self.lo = lo - 2.0 * cell
        self.shape = tuple(np.ceil((hi - self.lo) / cell).astype(int) + 3)
        ii, jj = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij")
        self.centres = self.lo + (np.stack([ii, jj], axis=-1) + 0.5) * cell

    def index(self, xy: FloatArray) -> tuple[np.ndarray, np.ndarray]:
        ij = np.floor((xy - self.lo) / self.cell).astype(int)
        ij[:, 0] = np.clip(ij[:, 0], 0, self.shape[0] - 1)
        ij[:, 1] = np.clip(ij[:, 1], 0, self.shape[1] - 1)
        return ij[:, 0], ij[:, 1]

    def mark(self, xy: FloatArray) -> np.ndarray:
        occ = np.zeros(self.shape, dtype=bool)
        occ[self.index(xy)] = True
        return occ

    def inside(self, polygon: FloatArray) -> np.ndarray:
        """Cells whose centre lies inside the convex CCW ``polygon``."""
        c = self.centres.reshape(-1, 2)
        inside = np.ones(len(c), dtype=bool)
        for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
            e = b - a
            inside &= (e[0] * (c[:, 1] - a[1]) - e[1] * (c[:, 0] - a[0])) >= -1e-12
        return inside.reshape(self.shape)


def _gap(xy: FloatArray) -> float:
    """The 75th percentile of the points' nearest-neighbour distances (m), ``(N, 2 or 3)``."""
    dist, _ = cKDTree(xy).query(xy, k=2)
    return float(np.percentile(dist[:, 1], 75.0))


def _on_box(mask: np.ndarray, reach: int, op) -> np.ndarray:
    """``op(mask)`` for a morphological ``op`` that moves nothing farther than ``reach``
    cells, computed on the set cells' bounding box with a frame of ``reach + 2`` empty
    cells (clipped at the grid's edge): the same cells as on the whole grid, which is
    sized for completions several times larger than the object (the morphology was most
    of the reconstruction's time)."""
    out = np.zeros_like(mask)
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return out
    pad = reach + 2
    box = (
        slice(max(rows.min() - pad, 0), min(rows.max() + pad + 1, mask.shape[0])),
        slice(max(cols.min() - pad, 0), min(cols.max() + pad + 1, mask.shape[1])),
    )
    out[box] = op(mask[box])
    return out


def _close_and_fill(mask: np.ndarray, radius_cells: int) -> np.ndarray:
    """``mask`` closed with a disk of ``radius_cells``, holes filled."""
    disk = _disk(radius_cells)
    return _on_box(
        mask,
        radius_cells,
        lambda m: ndimage.binary_fill_holes(ndimage.binary_closing(m, structure=disk)),
    )


def _closed(grid: _Grid, xy: FloatArray, gap: float, s: ReconstructionSettings) -> np.ndarray:
    """Cells of ``xy`` closed over ``gap`` (m), holes filled."""
    return _close_and_fill(grid.mark(xy), round(s.closing_factor * max(gap, s.cell) / s.cell))


def _disk(radius_cells: int) -> np.ndarray:
    r = max(int(radius_cells), 0)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return (xx * xx + yy * yy) <= r * r


def _outline(grid: _Grid, occ: np.ndarray, s: ReconstructionSettings) -> FloatArray:
    """The footprint polygon of occupied cells (see step 5 of the module docstring)."""
    pts = grid.centres[occ]
    if len(pts) < 3:
        msg = "the reconstructed footprint is empty"
        raise ReconstructionError(msg)
    hull = _hull_polygon(pts)
    inside = grid.inside(hull)
    hull_cells = inside.sum()
    occ = _close_and_fill(occ, round(s.outline_closing / grid.cell))
    if hull_cells == 0 or occ.sum() / hull_cells >= s.convex_fill:
        return _convex_simplify(_grow(hull, s.edge_margin), s.convex_simplify)
    opening = round(s.notch_opening / grid.cell)
    disk = _disk(opening)
    notches, count = ndimage.label(
        _on_box(inside & ~occ, opening, lambda m: ndimage.binary_opening(m, structure=disk))
    )
    occ = inside.copy()
    for label in range(1, count + 1):
        cells = notches == label
        if cells.sum() >= s.notch_share * hull_cells:
            try:
                occ &= ~grid.inside(_hull_polygon(grid.centres[cells]))
            except ReconstructionError:
                continue  # a degenerate (flat) notch: nothing to cut
    if occ.sum() / hull_cells >= s.convex_fill:
        return _convex_simplify(_grow(hull, s.edge_margin), s.convex_simplify)
    import contourpy

    padded = np.pad(occ.astype(float), 1)
    gen = contourpy.contour_generator(z=padded.T, name="serial")
    lines = gen.lines(0.5)
    best, best_area = None, 0.0
    for line in lines:
        if len(line) < 4:
            continue
        xy = grid.lo + (np.asarray(line, dtype=np.float64) - 1.0 + 0.5) * grid.cell
        area = abs(signed_area(xy))
        if area > best_area:
            best, best_area = xy, area
    if best is None:
        return _grow(hull, s.edge_margin)
    poly = _simplify(best[:-1] if np.allclose(best[0], best[-1]) else best, s.simplify)
    if signed_area(poly) < 0.0:
        poly = poly[::-1]
    poly = _fill_dents(poly, s.dent_depth)
    try:
        check_polygon(poly)
        pieces = len(convex_pieces(poly))
    except ValueError:
        pieces = s.max_pieces + 1
    if pieces > s.max_pieces:  # a ragged outline, not a clean notch: the hull is safer
        return _convex_simplify(_grow(hull, s.edge_margin), s.convex_simplify)
    return poly


def _fill_dents(polygon: FloatArray, depth: float) -> FloatArray:
    """A CCW polygon without its reflex vertices that lie less than ``depth`` inside the
    line joining their neighbours (the shallowest first, until none is left)."""
    poly = [p for p in polygon]
    while len(poly) > 3:
        best, best_d = -1, depth
        for i in range(len(poly)):
            a, b, c = poly[i - 1], poly[i], poly[(i + 1) % len(poly)]
            ac = c - a
            cross = ac[0] * (b[1] - a[1]) - ac[1] * (b[0] - a[0])
            if cross <= 0.0:
                continue  # b right of a→c (a convex vertex of a CCW polygon), or collinear
            d = cross / max(float(np.hypot(*ac)), 1e-12)
            if d < best_d:
                best, best_d = i, d
        if best < 0:
            break
        poly.pop(best)
    return np.asarray(poly)


def _convex_simplify(polygon: FloatArray, tol: float) -> FloatArray:
    """Drop vertices of a convex CCW polygon while the area lost per vertex stays below
    ``tol`` × the neighbours' distance (near-collinear runs along a face become one edge:
    fewer mesh vertices, fewer ground contacts to simulate)."""
    poly = [p for p in polygon]
    changed = True
    while changed and len(poly) > 3:
        changed = False
        best, best_h = -1, tol
        for i in range(len(poly)):
            a, b, c = poly[i - 1], poly[i], poly[(i + 1) % len(poly)]
            ac = c - a
            h = abs(ac[0] * (b[1] - a[1]) - ac[1] * (b[0] - a[0])) / max(np.hypot(*ac), 1e-12)
            if h < best_h:
                best, best_h = i, h
        if best >= 0:
            poly.pop(best)
            changed = True
    return np.asarray(poly)


def _face_lines(
    xy: FloatArray, normals: FloatArray, s: ReconstructionSettings
) -> list[tuple[FloatArray, float]]:
    """``[(n (2,), c)]``: the lines ``n · p = c`` of the seen faces, from the side
    features' ground positions ``xy`` ``(N, 2)`` and horizontal normals ``(N, 2)``: the
    features grouped by normal direction (the densest group within
    :attr:`~ReconstructionSettings.face_angle` first), each group of at least
    ``face_min_features`` spanning ``face_min_length`` a line through its median offset
    along its fitted normal."""
    if s.face_min_features <= 0 or len(xy) < s.face_min_features:
        return []
    angle = np.arctan2(normals[:, 1], normals[:, 0])
    left = np.ones(len(xy), dtype=bool)
    lines = []
    while left.sum() >= s.face_min_features:
        idx = np.flatnonzero(left)
        counts = _window_counts(angle[idx], s.face_angle)
        k = int(np.argmax(counts))  # the first of the densest, in feature order
        if counts[k] < s.face_min_features:
            break
        members = idx[np.abs(wrap_angle(angle[idx] - angle[idx[k]])) <= s.face_angle]
        mean = np.angle(np.exp(1j * angle[members]).mean())
        members = idx[np.abs(wrap_angle(angle[idx] - mean)) <= s.face_angle]
        left[members] = False
        n = np.array([np.cos(mean), np.sin(mean)])
        pts = xy[members]
        d = np.array([-n[1], n[0]])
        if np.ptp(pts @ d) < s.face_min_length:
            continue
        o = pts @ n
        dev = np.abs(o - np.median(o))
        pts = pts[dev <= np.quantile(dev, 0.9)]
        # the points' own direction, within face_turn of the normals'
        _, _, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
        fit = vt[0] if vt[0] @ d >= 0.0 else -vt[0]
        turn = float(np.clip(np.arctan2(d[0] * fit[1] - d[1] * fit[0], d @ fit),
                             -s.face_turn, s.face_turn))  # fmt: skip
        mean += turn
        n = np.array([np.cos(mean), np.sin(mean)])
        lines.append((n, float(np.median(pts @ n))))
    return lines


def _window_counts(angle: FloatArray, half: float) -> np.ndarray:
    """For each of ``angle`` (rad), how many of them lie within ``half`` of it on the
    circle (itself included), in O(N log N)."""
    order = np.argsort(angle, kind="stable")
    a = angle[order]
    ext = np.concatenate([a - 2.0 * np.pi, a, a + 2.0 * np.pi])
    hi = np.searchsorted(ext, a + half, side="right")
    lo = np.searchsorted(ext, a - half, side="left")
    counts = np.empty(len(a), dtype=np.int64)
    counts[order] = np.minimum(hi - lo, len(a))
    return counts


def _fitted_faces(
    polygon: FloatArray, xy: FloatArray, normals: FloatArray, s: ReconstructionSettings
) -> FloatArray:
    """A convex CCW ``polygon`` cut back to its seen faces' lines (:func:`_face_lines`;
    :attr:`~ReconstructionSettings.face_min_features`): depth noise scatters a face's
    features both ways along the view and the closing over them keeps the outermost, so
    a seen face bulges towards the camera. Unchanged when not convex, when no face is
    found, or when a cut would remove more than ``face_max_cut`` of the area or reach
    deeper than ``face_max_depth``."""
    if s.face_min_features <= 0 or len(polygon) < 3:
        return polygon
    area = signed_area(polygon)
    try:
        hull = _hull_polygon(polygon)
    except ReconstructionError:
        return polygon
    if abs(signed_area(hull)) > 1.01 * area:  # not convex
        return polygon
    poly = polygon
    for n, c in _face_lines(xy, normals, s):
        if float(np.max(poly @ n)) - c > s.face_max_depth:
            continue  # not a bulge: a face inside the hull (a notch's), or a stray group
        cut = _clip_half_plane(poly, n, c)
        if len(cut) >= 3 and signed_area(cut) >= (1.0 - s.face_max_cut) * signed_area(poly):
            poly = cut
    try:
        check_polygon(poly)
    except ValueError:
        return polygon
    return poly


def _clip_half_plane(polygon: FloatArray, n: FloatArray, c: float) -> FloatArray:
    """The part of a convex CCW ``polygon`` where ``n · p ≤ c`` (Sutherland–Hodgman)."""
    out = []
    side = polygon @ n - c
    for i in range(len(polygon)):
        j = (i + 1) % len(polygon)
        if side[i] <= 0.0:
            out.append(polygon[i])
        if (side[i] < 0.0) != (side[j] < 0.0) and side[i] != side[j]:
            t = side[i] / (side[i] - side[j])
            out.append(polygon[i] + t * (polygon[j] - polygon[i]))
    if not out:
        return np.zeros((0, 2))
    poly = np.asarray(out)
    keep = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1) > 1e-6
    return poly[keep]


def _shrunk(polygon: FloatArray, inset: float) -> FloatArray:
    """``polygon`` (CCW) scaled about its area centroid so that its area drops by about
    its perimeter × ``inset`` (m): an inward offset by ``inset``, for a shape without
    thin parts (scaled by at least 0.8)."""
    if inset <= 0.0:
        return polygon
    area = signed_area(polygon)
    perimeter = float(np.linalg.norm(np.roll(polygon, -1, axis=0) - polygon, axis=1).sum())
    factor = float(np.sqrt(max(1.0 - perimeter * inset / max(area, 1e-12), 0.64)))
    centre = area_centroid(polygon)
    return centre + factor * (polygon - centre)


def _grow(polygon: FloatArray, margin: float) -> FloatArray:
    """A convex CCW polygon moved outwards by ``margin`` along each vertex's bisector."""
    if margin <= 0.0:
        return polygon
    centre = polygon.mean(axis=0)
    out = polygon - centre
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return centre + out * (1.0 + margin / np.maximum(norm, 1e-9))


def _simplify(poly: FloatArray, tol: float) -> FloatArray:
    """Douglas–Peucker on a closed polygon (keeps the two points farthest apart)."""
    if len(poly) <= 4 or tol <= 0.0:
        return poly
    start = 0
    far = int(np.argmax(np.linalg.norm(poly - poly[start], axis=1)))

    def dp(points: FloatArray) -> list[int]:
        if len(points) <= 2:
            return list(range(len(points)))
        a, b = points[0], points[-1]
        ab = b - a
        denom = float(np.hypot(*ab)) or 1e-12
        d = np.abs(ab[0] * (points[:, 1] - a[1]) - ab[1] * (points[:, 0] - a[0])) / denom
        k = int(np.argmax(d))
        if d[k] <= tol:
            return [0, len(points) - 1]
        left = dp(points[: k + 1])
        right = dp(points[k:])
        return left[:-1] + [i + k for i in right]

    first = poly[start : far + 1]
    second = np.vstack([poly[far:], poly[:1]])
    keep1 = [start + i for i in dp(first)]
    keep2 = [(far + i) % len(poly) for i in dp(second)]
    keep = keep1[:-1] + keep2[:-1]
    return poly[keep]


# ------------------------------------------------------------------------------ main


def reconstruct(
    positions: ArrayLike,
    normals: ArrayLike,
    camera_position: ArrayLike | None = None,
    points: ArrayLike | None = None,
    settings: ReconstructionSettings | None = None,
) -> Reconstruction:
    """An upright prism from one shot's features (see the module docstring).

    ``positions``, ``normals``: ``(N, 3)`` world (``odom``, ground at z = 0);
    ``camera_position``: ``(3,)`` world, optional; ``points``: ``(M, 3)`` raw object
    points (world), optional, used for the visible footprint and carving. Raises
    :class:`ReconstructionError` when too little of the object is seen.
    """
    s = settings or ReconstructionSettings()
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if len(pos) != len(nrm):
        msg = f"positions {pos.shape} and normals {nrm.shape} differ in length"
        raise ReconstructionError(msg)
    keep = np.isfinite(pos).all(axis=1) & np.isfinite(nrm).all(axis=1) & (pos[:, 2] > s.min_height)
    pos, nrm = pos[keep], nrm[keep]
    if len(pos) < 10:
        msg = f"only {len(pos)} object features above the ground: too few to reconstruct"
        raise ReconstructionError(msg)
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    dist, _ = cKDTree(pos).query(pos, k=2)
    spacing = float(np.median(dist[:, 1]))
    top = nrm[:, 2] > np.cos(s.top_angle)
    side = np.abs(nrm[:, 2]) < np.sin(s.side_angle)
    n_top = int(top.sum())
    if n_top >= s.min_top_features:
        height = float(np.median(pos[top, 2]))
    else:
        height = float(pos[:, 2].max() + 0.5 * spacing)
    # Features sit on fitted tangent planes: their outline is sharper than the raw points',
    # which only add free space (carving).
    cloud = pos
    if points is not None:
        raw = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        raw = raw[np.isfinite(raw).all(axis=1) & (raw[:, 2] > s.min_height)]
        if len(raw) >= 10:
            cloud = raw
    xy = pos[:, :2]
    centroid = pos[:, :2].mean(axis=0)
    cam = None if camera_position is None else np.asarray(camera_position, dtype=np.float64)
    if cam is not None:
        view = _unit(centroid - cam[:2])
    elif side.any():
        view = -_unit(nrm[side, :2].sum(axis=0))
    else:
        view = _unit(centroid - pos[:, :2].mean(axis=0) + np.array([1e-9, 0.0]))
    across = np.array([-view[1], view[0]])
    u, w = xy @ across, xy @ view
    width = float(u.max() - u.min())
    seen_far = float(w.max())
    reach = max(width, 0.05) * max(2.0, s.prior_depth_ratio + 1.0)
    lo = xy.min(axis=0) - reach
    hi = xy.max(axis=0) + reach
    grid = _Grid(lo, hi, s.cell)
    gap = _gap(pos)
    seen = _closed(grid, xy, max(gap, _gap(xy)), s)
    if n_top >= s.min_top_features:
        top_gap = _gap(pos[top])
        top_occ = _closed(grid, pos[top, :2], top_gap, s)
        side_gap = _gap(pos[side]) if side.sum() >= 3 else top_gap
        dense = top_gap <= s.top_sparse_ratio * side_gap
        if dense and top_occ.sum() >= s.top_coverage * seen.sum():
            occ = seen | top_occ
            z = pos[top, 2]
            noise = 1.4826 * float(np.median(np.abs(z - np.median(z))))
            footprint = _shrunk(_outline(grid, occ, s), s.noise_shrink * noise)
            fitted = _fitted_faces(footprint, pos[side, :2], nrm[side, :2], s)
            round_ = None
            if (box := _rectangular_footprint(fitted, s)) is not None:
                footprint = box
            elif (regular := _regular_footprint(footprint, s)) is not None or (
                regular := _regular_footprint(fitted, s)
            ) is not None:
                footprint = regular
            elif (round_ := _round_footprint(footprint, s)) is not None:
                footprint = _ring(*round_)
            else:
                footprint = fitted
            return Reconstruction(
                footprint, height, Completion.TOP, view, seen_far, width, spacing, n_top,
                None if round_ is None else round_[1],
            )  # fmt: skip
    circle = _fit_circle(pos[side, :2], nrm[side, :2], s)
    if circle is not None:
        centre, radius = circle
        radius += s.edge_margin
        return Reconstruction(
            _ring(centre, radius), height, Completion.CIRCLE, view, seen_far, width, spacing,
            n_top, radius,
        )  # fmt: skip
    lo_i, hi_i = int(np.argmin(u)), int(np.argmax(u))
    centre = 0.5 * (xy[lo_i] + xy[hi_i])
    mirrored = 2.0 * centre - xy
    completed = np.vstack([xy, mirrored])
    completion = Completion.SYMMETRY
    cw = completed @ view
    if cw.max() - cw.min() < s.min_depth_ratio * width:
        depth = s.prior_depth_ratio * width
        shift = max(depth - (w.max() - w.min()), 0.0)
        completed = np.vstack([xy, xy + shift * view])
        completion = Completion.PRIOR
    hull = _hull_polygon(completed)
    occ = grid.inside(hull) | seen
    occ &= ~_carved(grid, cloud, height, cam, view, s) | seen
    footprint = _fitted_faces(_outline(grid, occ, s), pos[side, :2], nrm[side, :2], s)
    return Reconstruction(footprint, height, completion, view, seen_far, width, spacing, n_top)


def _carved(
    grid: _Grid,
    cloud: FloatArray,
    height: float,
    cam: FloatArray | None,
    view: FloatArray,
    s: ReconstructionSettings,
) -> np.ndarray:
    """Cells a camera ray to a seen point crosses below ``height`` (free space)."""
    free = np.zeros(grid.shape, dtype=bool)
    below = cloud[cloud[:, 2] < height - s.carve_margin]
    if len(below) == 0:
        return free
    if cam is not None:
        horiz = cam[:2] - below[:, :2]
        dist = np.linalg.norm(horiz, axis=1)
        back = horiz / np.maximum(dist[:, None], 1e-9)
        slope = (cam[2] - below[:, 2]) / np.maximum(dist, 1e-9)
    else:
        back = np.tile(-view, (len(below), 1))
        slope = np.full(len(below), np.tan(s.assumed_elevation))
        dist = np.full(len(below), np.inf)
    # Horizontal run (m) along which the ray back to the camera stays below the top.
    run = np.minimum((height - below[:, 2]) / np.maximum(slope, 1e-6), dist)
    steps = np.arange(s.carve_margin, max(float(run.max()), s.carve_margin) + s.cell, s.cell)
    for t in steps:
        sel = run >= t
        if not sel.any():
            break
        xy = below[sel, :2] + t * back[sel]
        free[grid.index(xy)] = True
    return free
