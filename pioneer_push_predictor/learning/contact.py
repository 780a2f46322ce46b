"""Contact models (paper §IV-A): robot–object for the bumper links, object–environment.

A :class:`ContactModel` holds weighted kernels ``(u_j, r_j, w_j)``: ``u_j = v_j⁻¹ ∘ s`` the
pose of the body in contact (a link, or the ground frame ``z_j``) relative to feature
``j``'s contact frame (:mod:`~pioneer_push_predictor.learning.frames`), ``r_j`` its
curvature descriptor. Its density ``C(u, r)`` is a :class:`~pioneer_push_predictor.density.
ProductKDE` over ``SE(3) × R²`` with the bandwidths of :class:`ContactBandwidths`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.density import GaussianBlock, ProductKDE, QuaternionBlock
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import relative
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.frames import contact_frames, ground_frames
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.robot import Link, distance_to_link_face, parse_link

#: Floor of curvature bandwidths (descriptor units), so a constant descriptor still works.
MIN_CURVATURE_SIGMA = 1e-4


@dataclass(frozen=True)
class ContactBandwidths:
    """Kernel bandwidths of a contact model (tuned on the validation set later).

    ``sigma_p``: position (m); ``kappa``: vMF concentration; ``curvature_factor``: Scott's
    rule factor ``s`` for the per-dimension curvature bandwidths.
    """

    sigma_p: float = 0.005
    kappa: float = 200.0
    curvature_factor: float = 1.0


@dataclass(frozen=True)
class ContactSettings:
    """How contact models are learned (paper §V-A; docs/method.md).

    Robot–object: features within ``receptive_field`` (m) of the link face, weight
    ``exp(−λ d²)`` with ``distance_lambda`` λ (m⁻²; 1e4 gives 0.37 at the 1 cm edge of the
    receptive field: a soft weighting, not the λ = 50 m⁻² of the authors' implementation,
    which is a hard cut-off in metres), at least ``min_contacts`` features.
    Object–environment: ``env_samples`` features drawn from the shot, binary weights within
    ``env_cutoff`` (m) of the ground at ``ground_z``.
    """

    receptive_field: float = 0.01
    distance_lambda: float = 1.0e4
    min_contacts: int = 50
    env_samples: int = 1000
    env_cutoff: float = 0.05
    ground_z: float = 0.0
    min_env_contacts: int = 20
    bandwidths: ContactBandwidths = field(default_factory=ContactBandwidths)


@dataclass(frozen=True)
class ContactModel:
    """Weighted contact kernels, the part both kinds of contact model share: a model is a
    :class:`LinkContactModel` (robot–object, one link) or an
    :class:`EnvironmentContactModel` (object–environment).

    ``u``: ``(K, 7)`` body poses relative to the features' contact frames; ``r``: ``(K, 2)``;
    ``weights``: ``(K,)`` summing to 1; ``sigma_r``: ``(2,)`` curvature bandwidths.
    """

    u: FloatArray
    r: FloatArray
    weights: FloatArray
    sigma_p: float
    kappa: float
    sigma_r: FloatArray

    def __post_init__(self) -> None:
        k = len(self.u)
        if self.u.shape != (k, 7) or self.r.shape != (k, 2) or self.weights.shape != (k,):
            msg = (
                f"contact model needs u (K, 7), r (K, 2), weights (K,), got {self.u.shape}, "
                f"{self.r.shape}, {self.weights.shape}"
            )
            raise LearningError(msg)

    def __len__(self) -> int:
        return len(self.u)

    @cached_property
    def density(self) -> ProductKDE:
        """``C(u, r)`` as a KDE over (position, quaternion, curvature)."""
        blocks = (
            GaussianBlock(self.u[:, :3], self.sigma_p),
            QuaternionBlock(self.u[:, 3:], self.kappa),
            GaussianBlock(self.r, self.sigma_r),
        )
        return ProductKDE.from_weights(blocks, self.weights)

    def log_density(self, u: ArrayLike, r: ArrayLike) -> FloatArray:
        """``(Q,)`` log ``C(u, r)`` for contact poses ``(Q, 7)`` and descriptors ``(Q, 2)``."""
        u = as_float(u, 7, "contact poses").reshape(-1, 7)
        return self.density.log_density(u[:, :3], u[:, 3:], np.asarray(r).reshape(-1, 2))


@dataclass(frozen=True)
class LinkContactModel(ContactModel):
    """The robot–object contact model ``C^L`` of one link: ``u`` are the link's poses
    relative to the features' contact frames."""

    link: Link


@dataclass(frozen=True)
class EnvironmentContactModel(ContactModel):
    """The object–environment contact model ``C^E``: ``u`` are ground frames relative to
    the contact frames of features near the ground."""


def _curvature_sigma(r: FloatArray, weights: FloatArray, factor: float) -> FloatArray:
    if len(r) < 2:
        return np.full(2, MIN_CURVATURE_SIGMA)
    # Scott's rule, σ_j = s · n^(−1/6) · std_j (d = 2), on the weighted effective sample.
    mean = np.average(r, axis=0, weights=weights)
    std = np.sqrt(np.average((r - mean) ** 2, axis=0, weights=weights))
    n_eff = 1.0 / np.sum(weights**2)
    sigma = factor * n_eff ** (-1.0 / 6.0) * std
    return np.maximum(sigma, MIN_CURVATURE_SIGMA)


def learn_robot_contact_model(
    features: SurfaceFeatures,
    link_pose: ArrayLike,
    link: Link | str,
    settings: ContactSettings | None = None,
) -> LinkContactModel:
    """Robot–object contact model of ``link`` posed at ``link_pose`` (world, in full contact).

    Features farther than the receptive field from the link's face are dropped, the rest
    weighted ``exp(−λ d²)``; raises :class:`LearningError` when fewer than
    ``min_contacts`` remain.
    """
    settings = settings or ContactSettings()
    link = parse_link(link)
    link_pose = as_float(link_pose, 7, "link pose")
    d = distance_to_link_face(features.positions, link_pose, link)
    keep = np.flatnonzero(d <= settings.receptive_field)
    if len(keep) < settings.min_contacts:
        msg = (
            f"only {len(keep)} features lie within {settings.receptive_field * 100:.1f} cm of "
            f"the {link.value} link's face (need {settings.min_contacts}); is the link in full "
            "contact with a visible face?"
        )
        raise LearningError(msg)
    w = np.exp(-settings.distance_lambda * d[keep] ** 2)
    w /= w.sum()
    frames = contact_frames(features.poses[keep])
    u = relative(frames, link_pose)
    r = features.curvatures[keep]
    b = settings.bandwidths
    return LinkContactModel(
        u, r, w, b.sigma_p, b.kappa, _curvature_sigma(r, w, b.curvature_factor), link=link
    )


def environment_candidates(
    features: SurfaceFeatures, settings: ContactSettings | None = None
) -> np.ndarray:
    """Indices of features within the object–environment cut-off of the ground."""
    settings = settings or ContactSettings()
    return np.flatnonzero(
        np.abs(features.positions[:, 2] - settings.ground_z) < settings.env_cutoff
    )


def learn_environment_contact_model(
    features: SurfaceFeatures, settings: ContactSettings | None = None, rng: RngLike = None
) -> EnvironmentContactModel:
    """Object–environment contact model from ``env_samples`` features of one shot.

    Binary weights: 1 within ``env_cutoff`` of the ground, else 0 (those are dropped).
    """
    settings = settings or ContactSettings()
    gen = as_generator(rng)
    n = min(settings.env_samples, len(features))
    sample = np.sort(gen.choice(len(features), size=n, replace=False))
    near = sample[np.abs(features.positions[sample, 2] - settings.ground_z) < settings.env_cutoff]
    if len(near) < settings.min_env_contacts:
        msg = (
            f"only {len(near)} of {n} sampled features lie within "
            f"{settings.env_cutoff * 100:.0f} cm of the ground (need "
            f"{settings.min_env_contacts}); does the shot see the object's lower part?"
        )
        raise LearningError(msg)
    frames = contact_frames(features.poses[near])
    u = relative(frames, ground_frames(features.poses[near], settings.ground_z))
    r = features.curvatures[near]
    w = np.full(len(near), 1.0 / len(near))
    b = settings.bandwidths
    return EnvironmentContactModel(
        u, r, w, b.sigma_p, b.kappa, _curvature_sigma(r, w, b.curvature_factor)
    )
