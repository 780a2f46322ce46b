"""Accuracy checks on features of analytic shapes, shared by the core and the DDS tests."""

from __future__ import annotations

import numpy as np

from pioneer_push_predictor.features import FeatureParams, SurfaceFeatures
from pioneer_push_predictor.features.synthetic import Box, Cylinder, Sphere, surface_distance
from pioneer_push_predictor.geometry import quat_to_matrix

#: Median / 95th-percentile distance of features to the true surface (m).
MEDIAN_SURFACE_TOL = 0.003
P95_SURFACE_TOL = 0.006
#: Median angle between estimated and true normals (rad).
NORMAL_ANGLE_TOL = np.deg2rad(6.0)
#: The descriptor's predicted value ρ²/(4R²) must be met within this factor.
DESCRIPTOR_FACTOR = (0.6, 1.5)


def frames(features: SurfaceFeatures) -> np.ndarray:
    return quat_to_matrix(features.poses[:, 3:])


def check_frames(features: SurfaceFeatures) -> None:
    q = features.poses[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
    m = frames(features)
    np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-4)
    np.testing.assert_allclose(m.transpose(0, 2, 1) @ m, np.broadcast_to(np.eye(3), m.shape),
                               atol=1e-4)  # fmt: skip
    r = features.curvatures
    assert np.all(r[:, 0] >= r[:, 1]) and np.all(r[:, 1] >= 0.0)


def check_on_surface(features: SurfaceFeatures, shape) -> None:
    d = surface_distance(shape, features.positions)
    assert np.median(d) < MEDIAN_SURFACE_TOL, np.median(d)
    assert np.percentile(d, 95) < P95_SURFACE_TOL, np.percentile(d, 95)


def expected_descriptor(radius: float, params: FeatureParams) -> float:
    return params.curvature_radius**2 / (4.0 * radius**2)


def cylinder_side(features: SurfaceFeatures, cyl: Cylinder, margin: float) -> np.ndarray:
    """Mask of features on the cylinder's side, ``margin`` away from its rims."""
    p = features.positions
    z_axis = frames(features)[:, :, 2]
    return (np.abs(z_axis[:, 2]) < 0.3) & (p[:, 2] > margin) & (p[:, 2] < cyl.height - margin)


def check_cylinder(features: SurfaceFeatures, cyl: Cylinder, params: FeatureParams) -> float:
    """Returns the median r1 on the side (for comparison with a plane)."""
    check_frames(features)
    check_on_surface(features, cyl)
    side = cylinder_side(features, cyl, params.curvature_radius)
    assert side.sum() > 50, side.sum()
    m = frames(features)[side]
    p = features.positions[side]
    radial = p[:, :2] - np.asarray(cyl.xy)
    radial = np.concatenate([radial, np.zeros((len(p), 1))], axis=1)
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    angle = np.arccos(np.clip(np.sum(m[:, :, 2] * radial, axis=1), -1.0, 1.0))
    assert np.median(angle) < NORMAL_ANGLE_TOL, np.rad2deg(np.median(angle))
    # Principal direction around the axis: x ⟂ the (vertical) axis.
    assert np.median(np.abs(m[:, 2, 0])) < 0.25
    r = features.curvatures[side]
    lo, hi = DESCRIPTOR_FACTOR
    expected = expected_descriptor(cyl.radius, params)
    assert lo * expected < np.median(r[:, 0]) < hi * expected, (np.median(r[:, 0]), expected)
    assert np.median(r[:, 1]) < 0.2 * np.median(r[:, 0])
    return float(np.median(r[:, 0]))


def box_face_interior(features: SurfaceFeatures, box: Box, margin: float) -> np.ndarray:
    """Mask of features on a box face, ``margin`` (m) away from the face's edges."""
    from pioneer_push_predictor.geometry import inverse, transform_points

    local = transform_points(inverse(box.pose), features.positions)
    half = np.asarray(box.size) / 2.0
    inside = np.abs(local) < half - margin
    # On a face: one coordinate at ±half, the other two inside.
    return np.sum(inside, axis=1) == 2


def check_box(features: SurfaceFeatures, box: Box, params: FeatureParams) -> float:
    """Returns the median r1 on the faces' interiors; normals checked against the faces."""
    from pioneer_push_predictor.geometry import inverse, quat_rotate, transform_points

    check_frames(features)
    check_on_surface(features, box)
    interior = box_face_interior(features, box, params.curvature_radius)
    assert interior.sum() > 50, interior.sum()
    local = transform_points(inverse(box.pose), features.positions[interior])
    half = np.asarray(box.size) / 2.0
    axis = np.argmax(np.abs(local) / half, axis=1)
    true_n = np.zeros_like(local)
    true_n[np.arange(len(local)), axis] = np.sign(local[np.arange(len(local)), axis])
    true_n = quat_rotate(box.pose[3:], true_n)
    normals = frames(features)[interior][:, :, 2]
    angle = np.arccos(np.clip(np.sum(normals * true_n, axis=1), -1.0, 1.0))
    assert np.median(angle) < NORMAL_ANGLE_TOL, np.rad2deg(np.median(angle))
    return float(np.median(features.curvatures[interior, 0]))


def check_sphere(features: SurfaceFeatures, sphere: Sphere, params: FeatureParams) -> None:
    check_frames(features)
    check_on_surface(features, sphere)
    centre = sphere.pose[:3]
    p = features.positions
    away = p[:, 2] > 0.5 * sphere.radius  # far from the ground contact and the ground cut
    r = features.curvatures[away]
    assert len(r) > 50
    lo, hi = DESCRIPTOR_FACTOR
    expected = expected_descriptor(sphere.radius, params)
    assert lo * expected < np.median(r[:, 0]) < hi * expected, (np.median(r[:, 0]), expected)
    assert np.median(r[:, 1] / r[:, 0]) > 0.5
    radial = p[away] - centre
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    normals = frames(features)[away][:, :, 2]
    angle = np.arccos(np.clip(np.sum(normals * radial, axis=1), -1.0, 1.0))
    assert np.median(angle) < NORMAL_ANGLE_TOL
