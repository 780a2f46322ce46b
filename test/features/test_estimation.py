"""Features of analytic shapes seen through the synthetic Kinect (with its noise)."""

from __future__ import annotations

import numpy as np
import pytest
from feature_checks import check_box, check_cylinder, check_frames, check_sphere

from pioneer_push_predictor.features import (
    FeatureParams,
    FeaturesError,
    Subsampling,
    curvature_from_descriptor,
    estimate_object_pose,
    extract_features,
    farthest_point_indices,
    feature_frames,
)
from pioneer_push_predictor.features.synthetic import Box, Cylinder, Scene, Sphere, SyntheticKinect
from pioneer_push_predictor.geometry import (
    make_pose,
    pose_from_se2,
    quat_from_yaw,
    quat_to_matrix,
    wrap_angle,
    yaw_from_quat,
)

PARAMS = FeatureParams()
KINECT = SyntheticKinect()
CAMERA = KINECT.camera_pose()


def _features(shape, seed=0, params=PARAMS, robot_pose=None):
    robot_pose = make_pose([0.0, 0.0, 0.0]) if robot_pose is None else robot_pose
    cloud = KINECT.render(Scene((shape,)), robot_pose, rng=seed)
    return extract_features(cloud, KINECT.camera_pose(robot_pose), params, rng=seed)


@pytest.fixture(scope="module")
def plane_r1() -> float:
    """Median r1 on the flat faces of a large box (the 'plane')."""
    box = Box(size=(0.3, 0.6, 0.4), xy=(1.1, 0.0))
    return check_box(_features(box), box, PARAMS)


@pytest.mark.parametrize("xy", [(0.8, 0.0), (1.0, 0.1), (1.2, -0.1)])
def test_cylinder_features(xy, plane_r1):
    cyl = Cylinder(radius=0.1, height=0.2, xy=xy)
    side_r1 = check_cylinder(_features(cyl), cyl, PARAMS)
    assert side_r1 > 10.0 * plane_r1, (side_r1, plane_r1)


def test_plane_descriptor_is_near_zero(plane_r1):
    cyl_expected = PARAMS.curvature_radius**2 / (4.0 * 0.1**2)
    assert plane_r1 < 0.1 * cyl_expected


@pytest.mark.parametrize("yaw", [0.0, 0.5])
def test_cube_features(yaw):
    cube = Box(size=(0.2, 0.2, 0.2), xy=(1.0, 0.0), yaw=yaw)
    features = _features(cube)
    check_box(features, cube, PARAMS)
    # Object pose (paper §V-B): centroid of the visible points (biased towards the camera
    # by at most half the cube), z up.
    assert np.linalg.norm(features.object_pose[:2] - cube.pose[:2]) < 0.1
    np.testing.assert_allclose(quat_to_matrix(features.object_pose[3:])[:, 2], [0, 0, 1],
                               atol=0.02)  # fmt: skip


def test_sphere_features():
    sphere = Sphere(radius=0.15, xy=(1.0, 0.0))
    check_sphere(_features(sphere), sphere, PARAMS)


def test_features_from_a_moved_robot_are_in_odom():
    robot = pose_from_se2([2.0, -1.0, 0.7])
    cyl_local = np.array([1.0, 0.05, 0.0])
    c, s = np.cos(0.7), np.sin(0.7)
    xy = (2.0 + c * cyl_local[0] - s * cyl_local[1], -1.0 + s * cyl_local[0] + c * cyl_local[1])
    cyl = Cylinder(xy=xy)
    check_cylinder(_features(cyl, robot_pose=robot), cyl, PARAMS)


def test_unorganized_cloud_and_count():
    cyl = Cylinder()
    cloud = KINECT.render(Scene((cyl,)), rng=3).reshape(-1, 3)
    cloud = cloud[np.isfinite(cloud[:, 2])]
    params = FeatureParams(num_features=200, subsampling=Subsampling.RANDOM)
    features = extract_features(cloud, CAMERA, params, rng=3)
    assert len(features) == 200
    check_frames(features)


def test_same_seed_same_features():
    cloud = KINECT.render(Scene((Cylinder(),)), rng=5)
    a = extract_features(cloud, CAMERA, PARAMS, rng=9)
    b = extract_features(cloud, CAMERA, PARAMS, rng=9)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.curvatures, b.curvatures)


def test_nearest_object_is_chosen():
    near, far = Cylinder(xy=(0.9, 0.3)), Box(xy=(1.6, -0.3))
    cloud = KINECT.render(Scene((near, far)), rng=1)
    features = extract_features(cloud, CAMERA, PARAMS, rng=1)
    assert np.linalg.norm(features.object_pose[:2] - np.asarray(near.xy)) < 0.1


@pytest.mark.parametrize(
    ("cloud", "match"),
    [
        (np.zeros((0, 3), np.float32), "empty"),
        (np.full((480, 640, 3), np.nan, np.float32), "no valid point"),
        (np.zeros((10, 4)), r"shape \(H, W, 3\) or \(N, 3\)"),
        (np.full((100, 3), [0.0, 0.0, 9.0]), "none with depth"),
    ],
)
def test_bad_clouds_raise(cloud, match):
    with pytest.raises(FeaturesError, match=match):
        extract_features(cloud, CAMERA, PARAMS, rng=0)


def test_ground_only_has_no_object():
    cloud = KINECT.render(Scene(()), rng=0)
    with pytest.raises(FeaturesError, match="no object"):
        extract_features(cloud, CAMERA, PARAMS, rng=0)


def test_no_ground_is_reported():
    # A wall facing the camera and no floor: no near-horizontal plane.
    wall = Box(size=(0.05, 4.0, 3.0), xy=(1.5, 0.0))
    cloud = KINECT.render(Scene((wall,), ground=False), rng=0)
    with pytest.raises(FeaturesError, match="ground"):
        extract_features(cloud, CAMERA, PARAMS, rng=0)


def test_bad_camera_pose_raises():
    cloud = KINECT.render(Scene((Cylinder(),)), rng=0)
    with pytest.raises(FeaturesError, match="camera pose"):
        extract_features(cloud, np.zeros(6), PARAMS, rng=0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"voxel_size": 0.0}, "voxel_size"),
        ({"num_features": 0}, "num_features"),
        ({"min_depth": 3.0}, "min_depth"),
        ({"subsampling": "grid"}, "subsampling"),
    ],
)
def test_bad_params_raise(kwargs, match):
    with pytest.raises(FeaturesError, match=match):
        FeatureParams(**kwargs)


def test_subsampling_from_string():
    assert FeatureParams(subsampling="random").subsampling is Subsampling.RANDOM


@pytest.mark.parametrize("yaw", [0.3, -1.0, 1.4])
def test_object_pose_of_an_elongated_box(yaw):
    box = Box(size=(0.35, 0.16, 0.15), xy=(1.1, 0.0), yaw=yaw)
    features = _features(box)
    est = yaw_from_quat(features.object_pose[3:])
    err = wrap_angle(2.0 * (est - yaw)) / 2.0  # major axis: sign-free (mod π)
    assert abs(err) < np.deg2rad(12.0), np.rad2deg(err)


def test_object_pose_on_exact_points_is_consistent():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, size=(2000, 3)) * [0.3, 0.1, 0.05]
    yaw = 2.5  # x sign is chosen towards +x of odom: yaw - π
    q = quat_from_yaw(yaw)
    world = np.asarray([1.0, 2.0, 0.1]) + (quat_to_matrix(q) @ pts.T).T
    pose = estimate_object_pose(world)
    np.testing.assert_allclose(pose[:3], world.mean(axis=0))
    assert abs(wrap_angle(yaw_from_quat(pose[3:]) - (yaw - np.pi))) < 0.05
    full = estimate_object_pose(world, up=None)
    m = quat_to_matrix(full[3:])
    np.testing.assert_allclose(np.linalg.det(m), 1.0)
    assert abs(m[:, 2] @ [0, 0, 1]) > 0.99  # minor axis = the thin z extent


def test_object_pose_needs_points():
    with pytest.raises(FeaturesError, match=">= 3 finite points"):
        estimate_object_pose(np.zeros((2, 3)))


def test_feature_frames_degenerate_direction_is_still_a_frame():
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    frames = quat_to_matrix(feature_frames(normals, normals.copy()))
    np.testing.assert_allclose(frames[:, :, 2], normals, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(frames), 1.0)


def test_farthest_point_sampling_covers():
    rng = np.random.default_rng(0)
    pts = rng.uniform(size=(3000, 3))
    idx = farthest_point_indices(pts, 50, rng)
    assert len(set(idx.tolist())) == 50
    assert len(farthest_point_indices(pts[:10], 50, rng)) == 10


def test_curvature_from_descriptor_inverts_the_disc_model():
    rho = PARAMS.curvature_radius
    np.testing.assert_allclose(curvature_from_descriptor(rho**2 / (4 * 0.1**2), rho), 10.0)
