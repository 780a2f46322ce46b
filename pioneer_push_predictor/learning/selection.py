"""Flat + curved: several model sets, the most familiar one chosen per push.

The paper's discussion (§VI) expects that "learning one model for flat surfaces and one for
curved surfaces alone will greatly increase prediction accuracy". A
:class:`ModelSelector` holds several :class:`~pioneer_push_predictor.learning.PushModel`
sets, each learned on its own training object (here the cube and a cylinder). For a push
with a given link pose on a new object's features it scores every set by the
*familiarity* of the surface the link would touch, and the most familiar set predicts with
its own contact, motion and object–environment models (hard selection: a product of
experts across sets would multiply opinions learned on different objects).

Familiarity compares the curvature descriptors of the surface the link would touch (the
features within the receptive field of the link face, weighted ``exp(−λ d²)`` as in
training) with those of each set's training contacts — the curvature term of the query
density (step 2 in docs/method.md), made robust: the log density of the patch's weighted
median descriptor under a Gaussian centred on the weighted median of the set's contact
kernels, with one diagonal covariance pooled over the sets (the root mean square of each
set's ``1.4826 · MAD_j``, as linear discriminant analysis pools class covariances).

Medians and median absolute deviations, because both training patches include edge
features whose large descriptors inflate the standard deviation: the contact models'
Scott bandwidths are σ_r1 ≈ 0.03 for both sets, while the training cube's faces have
r1 ≈ 0.001 and the training cylinder r1 ≈ 0.02. Pooled, because one set's training patch
may simply be cleaner than a new surface's (the cube's side-link patch has an r1 spread
under 0.001, below the descriptor noise of flat faces seen from elsewhere) and must not be
penalised for that. There is no threshold and no fitted weight; on the training objects'
validation poses (cube and training cylinder, 80 contacts each) the right set is chosen
for 79/80 and 75/80 contacts.

A first version scored each set by its full contact density ``log C^L(u, r)`` at the
contact frame it chooses; with the std-based bandwidths it preferred the cylinder set on
flat faces (:meth:`ModelSelector.contact_familiarity` keeps it for comparison).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry.se3 import _as_float
from pioneer_push_predictor.learning.contact import MIN_CURVATURE_SIGMA, ContactModel
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.model import PushModel
from pioneer_push_predictor.learning.query import choose_contact_frame
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.robot import Link, distance_to_link_face, parse_link

#: σ of a normal distribution per median absolute deviation.
MAD_PER_SIGMA = 1.4826
#: Doublings of the receptive field tried when no feature lies within it.
MAX_FIELD_WIDENINGS = 4


def _weighted_quantile(x: np.ndarray, w: np.ndarray, q: float) -> float:
    order = np.argsort(x, kind="stable")
    cdf = np.cumsum(w[order])
    return float(x[order][min(np.searchsorted(cdf, q * cdf[-1]), len(x) - 1)])


def robust_curvature_fit(model: ContactModel) -> tuple[np.ndarray, np.ndarray]:
    """``(2,)`` weighted median and ``(2,)`` MAD-based σ (``1.4826 · MAD``) of the kernels'
    descriptors ``r``."""
    w = model.weights / model.weights.sum()
    dims = range(model.r.shape[1])
    centre = np.array([_weighted_quantile(model.r[:, j], w, 0.5) for j in dims])
    mad = np.array([_weighted_quantile(np.abs(model.r[:, j] - centre[j]), w, 0.5) for j in dims])
    return centre, np.maximum(MAD_PER_SIGMA * mad, MIN_CURVATURE_SIGMA)


def patch_median(r: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``(2,)`` weighted median of descriptors ``r`` ``(N, 2)``."""
    w = np.asarray(weights, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    return np.array([_weighted_quantile(r[:, j], w, 0.5) for j in range(r.shape[1])])


@dataclass(frozen=True)
class Selection:
    """Which set was chosen (``index`` into the selector's models, ``name``) and every
    set's familiarity ``scores`` (``(M,)`` log ``C^L``; ``-inf`` where a set cannot
    place the contact)."""

    index: int
    name: str
    scores: np.ndarray


class ModelSelector:
    """Chooses among model sets by contact familiarity (see the module docstring)."""

    def __init__(self, models: Sequence[PushModel], names: Sequence[str]) -> None:
        if len(models) == 0 or len(models) != len(names):
            msg = "a model selector needs one name per model set and at least one set"
            raise LearningError(msg)
        self.models = tuple(models)
        self.names = tuple(names)
        #: :func:`robust_curvature_fit` of each set's contact model, by (set, link): a
        #: function of the model alone (it sorts every kernel's descriptors).
        self._fits: dict[tuple[int, Link], tuple[np.ndarray, np.ndarray]] = {}

    def _fit(self, i: int, link: Link) -> tuple[np.ndarray, np.ndarray]:
        fit = self._fits.get((i, link))
        if fit is None:
            fit = self._fits[(i, link)] = robust_curvature_fit(self.models[i].contact_models[link])
        return fit

    def familiarity(
        self,
        features: SurfaceFeatures,
        link: Link | str,
        link_pose: ArrayLike,
        rng: RngLike = None,
    ) -> np.ndarray:
        """``(M,)`` familiarity of the touched patch under each set (module docstring)."""
        del rng  # deterministic; the same call shape as contact_familiarity
        link = parse_link(link)
        link_pose = _as_float(link_pose, 7, "link pose").reshape(7)
        scores = np.full(len(self.models), -np.inf)
        d = distance_to_link_face(features.positions, link_pose, link)
        fits, patches = {}, {}
        for i, model in enumerate(self.models):
            if link not in model.contact_models:
                continue
            cs = model.settings.contact
            field = cs.receptive_field
            for _ in range(MAX_FIELD_WIDENINGS + 1):
                near = np.flatnonzero(d <= field)
                if len(near):
                    break
                field *= 2.0
            else:
                continue
            omega = np.exp(-cs.distance_lambda * d[near] ** 2)
            patches[i] = patch_median(features.curvatures[near], omega)
            fits[i] = self._fit(i, link)
        if not fits:
            return scores
        sigma = np.sqrt(np.mean([f[1] ** 2 for f in fits.values()], axis=0))
        norm = -np.sum(np.log(sigma)) - 0.5 * len(sigma) * np.log(2.0 * np.pi)
        for i, (centre, _) in fits.items():
            z = (patches[i] - centre) / sigma
            scores[i] = float(-0.5 * z @ z + norm)
        return scores

    def contact_familiarity(
        self,
        features: SurfaceFeatures,
        link: Link | str,
        link_pose: ArrayLike,
        rng: RngLike = None,
    ) -> np.ndarray:
        """``(M,)`` log ``C^L(u, r)`` at the contact frame each set chooses (first version)."""
        link = parse_link(link)
        link_pose = _as_float(link_pose, 7, "link pose").reshape(7)
        gen = as_generator(rng)
        scores = np.full(len(self.models), -np.inf)
        for i, model in enumerate(self.models):
            if link not in model.contact_models:
                continue
            try:
                cf = choose_contact_frame(
                    model.contact_models[link], features, link_pose, model.settings.query,
                    model.settings.contact, gen,
                )  # fmt: skip
            except LearningError:
                continue
            scores[i] = cf.log_q
        return scores

    def choose(
        self,
        features: SurfaceFeatures,
        link: Link | str,
        link_pose: ArrayLike,
        rng: RngLike = None,
    ) -> Selection:
        """The most familiar set for this push; :class:`LearningError` if none can place it."""
        scores = self.familiarity(features, link, link_pose, rng)
        if not np.isfinite(scores).any():
            msg = f"no model set can place a {parse_link(link).value} contact at this link pose"
            raise LearningError(msg)
        index = int(np.argmax(scores))
        return Selection(index, self.names[index], scores)
