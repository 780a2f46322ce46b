"""Flat + curved model selection by curvature familiarity."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.learning import ContactSettings
from pioneer_push_predictor.learning.contact import LinkContactModel
from pioneer_push_predictor.learning.selection import ModelSelector, robust_curvature_fit
from pioneer_push_predictor.robot import LINK_Z_CENTRE, Link


def _contact_model(r1: float, spread: float, edges: float, rng) -> LinkContactModel:
    """Kernels around ``r1`` with a fraction ``edges`` of large (edge) descriptors."""
    n = 200
    r = np.column_stack([r1 + spread * rng.standard_normal(n), np.full(n, 5e-4)])
    r[: int(edges * n), 0] = 0.08
    u = np.tile(make_pose([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]), (n, 1))
    return LinkContactModel(u, np.abs(r), np.full(n, 1.0 / n), 0.005, 200.0,
                            np.array([0.03, 0.001]), link=Link.FRONT)  # fmt: skip


def _model_set(cm: LinkContactModel):
    return SimpleNamespace(contact_models={Link.FRONT: cm},
                           settings=SimpleNamespace(contact=ContactSettings()))  # fmt: skip


def _patch(r1: float, rng) -> tuple[SurfaceFeatures, np.ndarray]:
    """Features on a plane 0.5 m ahead of a front link pose, with descriptor ``r1``."""
    link_pose = make_pose([0.0, 0.0, LINK_Z_CENTRE], quat_from_yaw(0.0))
    n = 100
    pos = np.column_stack([np.zeros(n), rng.uniform(-0.1, 0.1, n),
                           LINK_Z_CENTRE + rng.uniform(-0.02, 0.02, n)])  # fmt: skip
    poses = np.column_stack([pos, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))])
    r = np.column_stack([np.abs(r1 + 1e-3 * rng.standard_normal(n)), np.full(n, 5e-4)])
    return SurfaceFeatures(poses, r, make_pose([0.1, 0.0, 0.1], [0, 0, 0, 1.0]), pos), link_pose


def test_robust_fit_ignores_a_minority_of_edge_kernels():
    rng = np.random.default_rng(0)
    centre, sigma = robust_curvature_fit(_contact_model(0.001, 3e-4, 0.3, rng))
    assert abs(centre[0] - 0.001) < 5e-4
    assert sigma[0] < 0.002  # the std-based (Scott) bandwidth would be ~0.03


def test_flat_and_curved_surfaces_pick_their_own_model_set():
    rng = np.random.default_rng(1)
    flat = _model_set(_contact_model(0.001, 3e-4, 0.3, rng))
    curved = _model_set(_contact_model(0.02, 3e-3, 0.1, rng))
    selector = ModelSelector((flat, curved), ("flat", "curved"))
    for r1, want in ((0.002, "flat"), (0.016, "curved")):
        features, link_pose = _patch(r1, rng)
        choice = selector.choose(features, Link.FRONT, link_pose)
        assert choice.name == want, (r1, choice.scores)
