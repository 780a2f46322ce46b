"""Shapes from real MuJoCo shots of validation objects (never the test objects)."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.experiments import object_pose_on_ground
from pioneer_push_predictor.geometry import quat_to_matrix
from pioneer_push_predictor.reconstruction import (
    Completion,
    ReconstructionError,
    ReconstructionSettings,
    reconstruct,
)
from pioneer_push_predictor.sim import World, load_object, viewing_pose
from pioneer_push_predictor.sim.objects import signed_area

VALIDATION = "examples/validation_objects"


def _shot(name, mount=None, distance=None, yaw=0.5, seed=0):
    world = World(load_object(name))
    if mount is not None:
        world.mount = mount
    pose = object_pose_on_ground(world, 1.1, 0.2, yaw)
    from pioneer_push_predictor.experiments.shot import Shot
    from pioneer_push_predictor.features import extract_features

    robot = viewing_pose(pose, 0.15, distance, world.mount)
    world.place(robot, pose, 0.25)
    cloud = world.depth_cloud(seed)
    features = extract_features(cloud, world.camera_pose(), rng=seed)
    return world, Shot(features, world.object_pose(), world.camera_pose(), robot)


def _normals(features):
    return quat_to_matrix(features.poses[:, 3:])[:, :, 2]


def test_cube_seen_from_above_is_its_top():
    _, shot = _shot("training_cube")
    rec = reconstruct(shot.features.positions, _normals(shot.features))
    assert rec.completion is Completion.TOP
    assert rec.height == pytest.approx(0.2, abs=0.005)
    assert rec.area == pytest.approx(0.04, rel=0.08)
    assert np.linalg.norm(rec.centroid - shot.object_pose[:2]) < 0.005


def test_tall_cylinder_seen_from_below_its_top_is_a_circle():
    from pioneer_push_predictor.camera import CameraMount

    low = CameraMount(xyz_rpy=(-0.1, 0.0, 0.35, 0.0, np.deg2rad(8.0), 0.0))
    _, shot = _shot(f"{VALIDATION}/val_tall_cylinder.yaml", low, 1.3)
    rec = reconstruct(shot.features.positions, _normals(shot.features))
    assert rec.completion is Completion.CIRCLE
    assert rec.area == pytest.approx(np.pi * 0.09**2, rel=0.1)
    assert np.linalg.norm(rec.centroid - shot.object_pose[:2]) < 0.01


def test_round_footprints_become_cylinders_and_others_stay_prisms():
    """A circle (fitted to the side features, or a seen top's outline) is simulated as a
    smooth cylinder: a polygon's facets would catch on the bumper."""
    from pioneer_push_predictor.camera import CameraMount
    from pioneer_push_predictor.sim.objects import ObjectType

    low = CameraMount(xyz_rpy=(-0.1, 0.0, 0.35, 0.0, np.deg2rad(8.0), 0.0))
    _, side_seen = _shot(f"{VALIDATION}/val_tall_cylinder.yaml", low, 1.3)
    _, top_seen = _shot("training_cylinder")
    for shot in (side_seen, top_seen):
        rec = reconstruct(shot.features.positions, _normals(shot.features))
        spec = rec.spec(mass=0.5)
        assert spec.type is ObjectType.CYLINDER, rec.completion
        true_radius = 0.09 if shot is side_seen else load_object("training_cylinder").radius
        assert spec.radius == pytest.approx(true_radius, abs=0.006)
        assert np.linalg.norm(rec.centroid - shot.object_pose[:2]) < 0.01
    for name in ("training_cube", "pioneer_push_predictor/data/validation_objects/"
                 "val_rounded_square.yaml", f"{VALIDATION}/val_l_prism.yaml"):  # fmt: skip
        _, shot = _shot(name)
        rec = reconstruct(shot.features.positions, _normals(shot.features))
        assert rec.radius is None and rec.spec(mass=0.5).type is ObjectType.PRISM, name


def test_a_box_seen_from_above_is_a_rectangle_and_a_rounded_square_is_not():
    """A seen top that fills its smallest bounding rectangle is that rectangle (four
    straight faces: a noisy outline's bowed faces would roll on the bumper)."""
    _, shot = _shot("training_cube")
    rec = reconstruct(shot.features.positions, _normals(shot.features))
    assert len(rec.footprint) == 4
    assert rec.area == pytest.approx(0.04, rel=0.05)
    edges = np.linalg.norm(np.roll(rec.footprint, -1, axis=0) - rec.footprint, axis=1)
    assert edges == pytest.approx(0.2, abs=0.006)
    rounded = "pioneer_push_predictor/data/validation_objects/val_rounded_square.yaml"
    _, shot = _shot(rounded)
    rec = reconstruct(shot.features.positions, _normals(shot.features))
    assert len(rec.footprint) > 4 and rec.radius is None


@pytest.mark.parametrize("use_camera", [False, True])
def test_a_hidden_top_is_completed_not_a_slab(use_camera):
    _, shot = _shot("training_cube", yaw=0.6)
    f = shot.features
    keep = f.positions[:, 2] < 0.17  # the top 3 cm unseen, as from a lower camera
    cam = shot.camera_pose[:3] if use_camera else None
    rec = reconstruct(f.positions[keep], _normals(f)[keep], cam)
    assert rec.completion is not Completion.TOP
    assert rec.depth > 0.5 * rec.width
    assert rec.area == pytest.approx(0.04, rel=0.35)


def test_l_prism_stays_non_convex():
    _, shot = _shot(f"{VALIDATION}/val_l_prism.yaml", yaw=0.3)
    rec = reconstruct(shot.features.positions, _normals(shot.features))
    true_area = abs(signed_area(load_object(f"{VALIDATION}/val_l_prism.yaml").outline()))
    assert rec.area == pytest.approx(true_area, rel=0.15)
    hull = abs(signed_area(rec.footprint[_hull(rec.footprint)]))
    assert rec.area < 0.9 * hull


def _hull(points):
    from scipy.spatial import ConvexHull

    return ConvexHull(points).vertices


def test_too_few_features_is_a_clear_error():
    with pytest.raises(ReconstructionError, match="too few"):
        reconstruct(np.zeros((3, 3)) + [1.0, 0.0, 0.1], np.tile([0, 0, 1.0], (3, 1)))


def test_a_depth_stretch_leaves_a_seen_top_alone():
    _, shot = _shot("training_cube")
    rec = reconstruct(shot.features.positions, _normals(shot.features))
    assert rec.with_depth_scale(1.3) is rec


def test_l_prism_stays_non_convex_under_the_perturbed_worlds_depth_noise():
    """Noise frays the traced outline into slivers, bites and shallow dents; the hull
    minus the real notch survives them (before: 4 of 4 of these shots became the hull)."""
    from pioneer_push_predictor.experiments import take_shot
    from pioneer_push_predictor.experiments.shapes import SHAPE_HEADING, SHAPE_POSE

    spec = load_object(f"{VALIDATION}/val_l_prism.yaml")
    world = World(spec, world="perturbed")
    gen = np.random.default_rng([1, 23, 7])
    x, y, yaw = SHAPE_POSE
    true_area = abs(signed_area(spec.outline()))
    non_convex, ratios = 0, []
    for k in range(4):
        pose = object_pose_on_ground(world, x, y, yaw + 0.5 * np.pi * k)
        shot = take_shot(world, pose, SHAPE_HEADING, gen)
        rec = reconstruct(shot.features.positions, _normals(shot.features))
        if rec.completion is Completion.TOP:
            hull = abs(signed_area(rec.footprint[_hull(rec.footprint)]))
            non_convex += rec.area < 0.9 * hull
            ratios.append(rec.area / true_area)
    assert non_convex >= 3
    assert np.mean(ratios) < 1.3


def _polygon(n, radius=0.1, stretch=0.0, turn=0.3):
    """A regular ``n``-gon (an ``n`` of 200: a circle) stretched by ``1 ± stretch``."""
    a = turn + np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return radius * np.stack([(1.0 + stretch) * np.cos(a), (1.0 - stretch) * np.sin(a)], -1)


def test_roundness_tells_corners_from_an_elongation():
    from pioneer_push_predictor.reconstruction.shape import roundness

    circle = roundness(_polygon(200), 0.002, 12)
    assert circle.radius == pytest.approx(0.1, rel=1e-3)
    assert circle.polygon < 0.002 and circle.ellipse < 0.002 and circle.max_residual < 1e-3
    oval = roundness(_polygon(200, stretch=0.05), 0.002, 12)
    assert oval.ellipse == pytest.approx(0.05, abs=0.005) and oval.polygon < 0.005
    assert oval.max_residual < 0.002
    for n, lo in ((5, 0.05), (6, 0.03)):
        corners = roundness(_polygon(n), 0.002, 12)
        assert corners.polygon > lo and corners.ellipse < 0.005, n
    bitten = _polygon(200)
    bitten = bitten[bitten[:, 0] < 0.08]  # a flat cut 2 cm into the circle: not round
    m, s = roundness(bitten, 0.002, 12), ReconstructionSettings()
    assert m.polygon > s.round_residual or m.max_residual > s.round_max_residual


def test_a_noisy_cylinder_top_is_round_and_a_noisy_polygon_is_not():
    """The perturbed world's camera (depth noise × 2, quantised) stretches a round top's
    outline along the view; it stays a cylinder, and polygons stay prisms."""
    from pioneer_push_predictor.experiments import take_shot
    from pioneer_push_predictor.experiments.shapes import SHAPE_HEADING, SHAPE_POSE

    x, y, yaw = SHAPE_POSE
    pentagon = "pioneer_push_predictor/data/validation_objects/val_pentagonal_prism.yaml"
    names = ("training_cylinder", pentagon, f"{VALIDATION}/val_small_hexagonal_prism.yaml")
    for name, round_ in zip(names, (True, False, False), strict=True):
        world = World(load_object(name), world="perturbed")
        gen = np.random.default_rng([1, 23, 1])
        for k in range(3):
            pose = object_pose_on_ground(world, x, y, yaw + 2.0 * np.pi * k / 4)
            f = take_shot(world, pose, SHAPE_HEADING, gen).features
            rec = reconstruct(f.positions, _normals(f))
            assert rec.completion is Completion.TOP, name
            assert (rec.radius is not None) is round_, (name, k)


def test_a_regular_polygon_is_told_from_a_circle_and_a_rounded_square():
    from pioneer_push_predictor.reconstruction.shape import regular_fit
    from pioneer_push_predictor.sim.objects import rounded_polygon

    s = ReconstructionSettings()
    noise = np.random.default_rng(3).normal(0.0, 0.0008, (5, 2))
    pentagon = regular_fit(_polygon(5) + noise, s.round_sample, s.regular_sides)
    assert pentagon.sides == 5 and pentagon.radius == pytest.approx(0.1, abs=0.003)
    assert pentagon.rms < s.regular_residual * pentagon.radius
    assert pentagon.rms < s.regular_gain * pentagon.circle_rms
    corners = pentagon.corners()
    assert (
        np.min(np.linalg.norm(corners[:, None] - _polygon(5)[None], axis=-1), axis=1).max() < 0.005
    )
    circle = regular_fit(_polygon(200), s.round_sample, s.regular_sides)
    assert circle.rms > s.regular_gain * circle.circle_rms  # a circle stays a circle
    square = np.array([[0.11, 0.11], [-0.11, 0.11], [-0.11, -0.11], [0.11, -0.11]])
    rounded = regular_fit(rounded_polygon(square, 0.05), s.round_sample, s.regular_sides)
    assert rounded.rms > s.regular_residual * rounded.radius  # its corners are round


def test_an_octagon_seen_from_above_keeps_its_faces():
    """A regular polygon's outline is snapped to it: an octagon is not taken for a circle
    (its faces are line contacts on the bumper), a pentagon gets its corners back."""
    pentagon = "pioneer_push_predictor/data/validation_objects/val_pentagonal_prism.yaml"
    for name, sides in ((f"{VALIDATION}/val_octagonal_prism.yaml", 8), (pentagon, 5)):
        _, shot = _shot(name)
        rec = reconstruct(shot.features.positions, _normals(shot.features))
        assert rec.radius is None and len(rec.footprint) == sides, name
        true_area = abs(signed_area(load_object(name).outline()))
        assert rec.area == pytest.approx(true_area, rel=0.08), name


def test_a_seen_face_is_cut_back_to_its_features_line():
    """Side features scattered ±1 cm about a face at x = 0.1 (the outline, kept at their
    outermost, bulges to x = 0.12): the face is cut back to within 3 mm of x = 0.1, and
    the faces without features stay where they were."""
    from pioneer_push_predictor.reconstruction.shape import _fitted_faces

    gen = np.random.default_rng(0)
    outline = np.array([[-0.1, -0.1], [0.11, -0.1], [0.12, 0.0], [0.11, 0.1], [-0.1, 0.1]])
    ys = gen.uniform(-0.09, 0.09, 120)
    xy = np.column_stack([0.1 + gen.normal(0.0, 0.01, len(ys)), ys])
    normals = np.tile([1.0, 0.0], (len(ys), 1)) + gen.normal(0.0, 0.05, (len(ys), 2))
    s = ReconstructionSettings(face_min_features=15)
    fitted = _fitted_faces(outline, xy, normals, s)
    assert fitted[:, 0].max() == pytest.approx(0.1, abs=0.003)
    assert fitted[:, 0].min() == pytest.approx(-0.1) and np.abs(fitted[:, 1]).max() == 0.1
    off = ReconstructionSettings(face_min_features=0)
    assert _fitted_faces(outline, xy, normals, off) is outline
    few = _fitted_faces(outline, xy[:10], normals[:10], s)
    assert few is outline  # ten features are no face


def test_seen_faces_of_a_noisy_tall_prism_fit_the_truth_better():
    """The perturbed world's camera on the tall triangular prism (validation): with the
    seen faces fitted the footprint overlaps the true one more, or as much where the
    traced outline is already a regular triangle."""
    from pioneer_push_predictor.experiments import take_shot
    from pioneer_push_predictor.experiments.shapes import SHAPE_HEADING, SHAPE_POSE
    from pioneer_push_predictor.geometry import yaw_from_quat

    spec = load_object(f"{VALIDATION}/val_tall_triangular_prism.yaml")
    world = World(spec, world="perturbed")
    gen = np.random.default_rng([1, 23, 0])
    x, y, yaw = SHAPE_POSE
    better = 0
    for k in range(4):
        shot = take_shot(world, object_pose_on_ground(world, x, y, yaw + 0.5 * np.pi * k),
                         SHAPE_HEADING, gen)  # fmt: skip
        t = float(yaw_from_quat(shot.object_pose[3:]))
        rot = np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
        truth = spec.outline() @ rot + shot.object_pose[:2]
        f = shot.features
        fitted = reconstruct(f.positions, _normals(f))
        plain = reconstruct(f.positions, _normals(f),
                            settings=ReconstructionSettings(face_min_features=0))  # fmt: skip
        gain = _iou(fitted.footprint, truth) - _iou(plain.footprint, truth)
        assert gain >= 0.0, k
        better += gain > 0.01
    assert better >= 2


def _iou(a, b, cell=0.002):
    """Intersection over union of two polygons, rasterised on ``cell`` (m)."""
    from matplotlib.path import Path

    lo, hi = np.minimum(a.min(0), b.min(0)), np.maximum(a.max(0), b.max(0))
    xs, ys = np.arange(lo[0], hi[0], cell), np.arange(lo[1], hi[1], cell)
    grid = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    ina, inb = Path(a).contains_points(grid), Path(b).contains_points(grid)
    return np.count_nonzero(ina & inb) / np.count_nonzero(ina | inb)
