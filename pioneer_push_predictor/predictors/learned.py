"""The learned predictors: the product of experts with 0, 3 or 5 object–environment
experts, and the flat + curved pair that picks a model set per push.

- ``ro``, ``ro3oe``, ``ro5oe`` (the defaults): experts conditioned on the contact *and its
  context* — where the object's centre and the link are, seen from the contact frame
  (:mod:`~pioneer_push_predictor.learning.context`) — with the model's context
  bandwidths, object–environment experts that can veto a motion by at most
  :data:`ENV_VETO` nats, the curved model set on round shots (:func:`shot_is_round`), and
  a calibrated density (a covariance per prediction,
  :mod:`~pioneer_push_predictor.learning.calibration`);
- ``ro_paper``, ``ro3oe_paper``, ``ro5oe_paper``: the paper's experts as published (contact
  pose and curvature only, the model's paper bandwidths, no density, only the discrete
  motion models of the trained actions);
- ``ro_fc``, ``ro3oe_fc``: the paper's experts with a flat and a curved model set.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import quat_to_matrix
from pioneer_push_predictor.learning import (
    LearningError,
    MotionExpert,
    MotionKind,
    PredictorBudget,
    PushModel,
    PushPrediction,
    PushPredictor,
    context_model,
    discrete_model,
    find_motion_model,
)
from pioneer_push_predictor.learning.selection import ModelSelector
from pioneer_push_predictor.predictors.base import (
    Family,
    GroundTruth,
    Needs,
    PredictorResources,
    PredictorSpec,
    PushQuery,
    ShotMemo,
    register,
)
from pioneer_push_predictor.predictors.errors import PredictorError
from pioneer_push_predictor.predictors.physics import NominalCheck
from pioneer_push_predictor.reconstruction import ReconstructionError, reconstruct

#: Names of the flat + curved model sets.
FLAT_CURVED_NAMES = ("flat", "curved")


class ProductOfExperts:
    """The paper's RO+kOE on a trained model (``num_env_contacts`` = k); with a ``check``
    (the improved predictors), the density of each prediction is widened by how far the
    check disagrees with its best prediction
    (:meth:`~pioneer_push_predictor.learning.DensityCalibration.check_inflation`)."""

    def __init__(
        self, predictor: PushPredictor, num_env_contacts: int, check: NominalCheck | None = None
    ) -> None:
        self.predictor = predictor
        self.num_env_contacts = int(num_env_contacts)
        self.check = check

    @property
    def model(self) -> PushModel:
        return self.predictor.model

    def answers(self, query: PushQuery) -> bool:
        """Does the model have the motion models this push needs (its link and action)?"""
        kinds = tuple(MotionKind) if self.num_env_contacts else (MotionKind.ROBOT,)
        try:
            for kind in kinds:
                find_motion_model(self.model.motion_models, query.link, query.action, kind)
        except LearningError:
            return False
        return True

    def push_experts(self, query: PushQuery, rng: np.random.Generator) -> list[MotionExpert]:
        """The experts this product multiplies for ``query`` (robot–object first), each
        scoring object motions relative to the features' object pose."""
        experts, _, _ = self.predictor.experts(
            query.features, query.action, query.link, query.link_pose,
            self.num_env_contacts, rng, centre=query.object_centre,
            contact_index=query.contact_index,
        )  # fmt: skip
        return experts

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction:
        del truth  # a learned predictor sees only the shot
        pred = self.predictor.predict(
            query.features,
            query.action,
            link=query.link,
            link_pose=query.link_pose,
            num_env_contacts=self.num_env_contacts,
            num_predictions=query.num_predictions,
            rng=rng,
            centre=query.object_centre,
            contact_index=query.contact_index,
        )
        density = self.predictor.density
        if self.check is None or pred.covariances is None or density is None:
            return pred
        distance = self.check.distance(query, pred)
        factor = density.check_inflation(distance)
        note = "none" if distance is None else f"{distance:.4f}"
        return dataclasses.replace(
            pred, covariances=factor * pred.covariances, check_distance=distance,
            notes={**pred.notes, "check_distance": note},
        )  # fmt: skip


#: How :class:`FlatCurved` chooses the model set: ``patch`` — per push, the set whose
#: training contacts look most like the touched patch
#: (:class:`~pioneer_push_predictor.learning.selection.ModelSelector`); ``shape`` — per
#: shot, the curved set when the shot's footprint reconstructs as a circle
#: (:func:`shot_is_round`), else the flat set (the patch rule where the shot does not
#: reconstruct).
SELECTIONS = ("patch", "shape")
#: Shots whose roundness :class:`FlatCurved` keeps (each keeps its features alive).
ROUNDNESS_KEPT = 8


def shot_is_round(features: SurfaceFeatures) -> bool | None:
    """Does the shot's footprint reconstruct as a circle (a cylinder's), as the physics
    predictor would build it (:func:`~pioneer_push_predictor.reconstruction.reconstruct`
    from the features alone)? None when it does not reconstruct."""
    normals = quat_to_matrix(features.poses[:, 3:])[:, :, 2]
    try:
        return reconstruct(features.positions, normals).radius is not None
    except ReconstructionError:
        return None


class FlatCurved:
    """Two model sets (flat: the cube's, curved: a cylinder's), one chosen per push as
    ``selection`` says (:data:`SELECTIONS`), unless only the flat set has a motion model
    for the push's action (its action-conditioned models). The prediction's
    ``notes["model_set"]`` names the set used."""

    def __init__(
        self,
        predictors: tuple[PushPredictor, PushPredictor],
        num_env_contacts: int,
        curved_env_contacts: int | None = None,
        selection: str = "patch",
        check: NominalCheck | None = None,
    ) -> None:
        """``curved_env_contacts``: the curved set's OE experts (None: ``num_env_contacts``);
        ``check``: both sets' (:class:`ProductOfExperts`)."""
        if selection not in SELECTIONS:
            msg = f"selection must be one of {SELECTIONS}, got {selection!r}"
            raise PredictorError(msg)
        self.selection = selection
        self.selector = ModelSelector(tuple(p.model for p in predictors), FLAT_CURVED_NAMES)
        curved = num_env_contacts if curved_env_contacts is None else curved_env_contacts
        self.experts = [
            ProductOfExperts(predictors[0], num_env_contacts, check),
            ProductOfExperts(predictors[1], curved, check),
        ]
        self._round: ShotMemo[bool | None] = ShotMemo(ROUNDNESS_KEPT)

    def choose(self, query: PushQuery, rng: np.random.Generator) -> tuple[int, str]:
        """Index and name of the model set that predicts ``query``."""
        round_ = None
        check = self.experts[0].check
        if self.selection == "shape" and check is not None:
            round_ = check.is_round(query)  # the check's reconstruction, made once per shot
        elif self.selection == "shape":
            features = query.features
            round_ = self._round.get(features, lambda: shot_is_round(features))
        if round_ is None:
            choice = self.selector.choose(query.features, query.link, query.link_pose, rng)
            index = choice.index
        else:
            index = int(round_)
        if not self.experts[index].answers(query) and self.experts[0].answers(query):
            # Only the flat set has the action-conditioned models: an action not trained
            # exactly is the flat set's to predict.
            index = 0
        return index, FLAT_CURVED_NAMES[index]

    def push_experts(self, query: PushQuery, rng: np.random.Generator) -> list[MotionExpert]:
        """The experts of the model set chosen for ``query`` (as :meth:`predict` would
        multiply them)."""
        index, _ = self.choose(query, rng)
        return self.experts[index].push_experts(query, rng)

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction:
        index, name = self.choose(query, rng)
        pred = self.experts[index].predict(query, rng, truth)
        return dataclasses.replace(pred, notes={**pred.notes, "model_set": name})


def _poe(k: int):
    """Factory of the paper's RO+kOE."""

    def factory(resources: PredictorResources) -> ProductOfExperts:
        assert resources.model is not None
        return ProductOfExperts(
            PushPredictor(discrete_model(resources.model), resources.budget), k
        )

    return factory


#: The improved predictors' object–environment experts' veto (nats below an expert's
#: bound; :attr:`~pioneer_push_predictor.learning.motion.MotionExpert.veto`). Without one,
#: a familiar-looking ground contact on an octagonal prism ruled out the true motion by
#: 50–90 nats and RO+3OE erred 2.5 × RO. On the validation shapes' flat-set pushes (best
#: d_norm, nominal / perturbed; RO 0.0416 / 0.0586): no veto 0.0510 / 0.0632, 20 nats
#: 0.0435 / 0.0583, 10: 0.0425 / 0.0575, 5: 0.0421 / 0.0574, 2: 0.0406 / 0.0569,
#: 1: 0.0403 / 0.0569, 0.5: 0.0401 / 0.0568 (``scripts/oe_check.py``): flat below 2 nats;
#: 1 nat keeps the experts' say as tie-breakers.
ENV_VETO = 1.0


def improved_predictors(
    model: PushModel, budget: PredictorBudget, base: PushPredictor | None = None
) -> tuple[PushPredictor, ...]:
    """The improved predictors' search(es) on ``model``: context bandwidths, its density
    calibration and the object–environment veto :data:`ENV_VETO`; a second one on the
    curved set when the model has one. ``base``: a predictor on ``model`` whose per-shot
    cache the first shares."""
    ctx = context_model(model)
    density = model.settings.calibration
    flat = (base.variant(ctx, density, ENV_VETO) if base is not None
            else PushPredictor(ctx, budget, density=density, env_veto=ENV_VETO))  # fmt: skip
    if ctx.curved is None:
        return (flat,)
    # The curved set's contact frame is the support point, where its training pushes take
    # it too: on the validation cylinders the contact model's likeliest feature lay beside
    # it, its normal turned from the push by up to 25°, and the predicted motion turned
    # with it (scripts/curved_contact_check.py).
    return flat, PushPredictor(ctx.curved, budget, density=density, contact_choice="support")


#: Object–environment experts of the improved predictors' curved set, whatever k: on the
#: validation shapes the curved set's OE experts made it worse (best d_norm 0.109 with 3,
#: 0.097 without, 42 pushes; ``python scripts/oe_check.py --workers 2``).
CURVED_ENV_CONTACTS = 0


#: How the improved predictors choose the model set (:data:`SELECTIONS`): by the shot's
#: shape. On the validation shapes the patch rule sent most pushes on a cylinder of
#: another radius to the flat set and most on a small hexagonal prism (and, in the
#: perturbed world, on a pentagonal and a tall triangular prism) to the curved one; the
#: reconstruction calls exactly the cylinders round (RESULTS.md, "The model set by the
#: shot's shape").
IMPROVED_SELECTION = "shape"


def improved(
    searches: tuple[PushPredictor, ...], k: int, check: bool = True
) -> ProductOfExperts | FlatCurved:
    """The improved RO+kOE over :func:`improved_predictors`' searches (the curved set with
    :data:`CURVED_ENV_CONTACTS` OE experts, the set chosen as :data:`IMPROVED_SELECTION`
    says), with the density calibration of RO+kOE
    (``ModelSettings.calibration_for``; a search with another one is replaced by a variant
    that shares its per-shot cache) and, with ``check``, its density widened by a
    :class:`~pioneer_push_predictor.predictors.physics.NominalCheck`."""
    density = searches[0].model.settings.calibration_for(k)
    searches = tuple(s if s.density == density else s.variant(s.model, density) for s in searches)
    nominal = NominalCheck() if check else None
    if len(searches) == 1:
        return ProductOfExperts(searches[0], k, nominal)
    return FlatCurved(
        (searches[0], searches[1]), k, min(k, CURVED_ENV_CONTACTS), IMPROVED_SELECTION,
        nominal,
    )  # fmt: skip


def _improved(k: int):
    """Factory of the improved RO+kOE: context bandwidths and a calibrated density; with a
    curved model set in the model file, the flat and the curved set chosen per push."""

    def factory(resources: PredictorResources) -> ProductOfExperts | FlatCurved:
        assert resources.model is not None
        return improved(improved_predictors(resources.model, resources.budget), k)

    return factory


def _flat_curved(k: int):
    """Factory of the paper's experts with a flat and a curved model set (each choosing its
    contact frames as its training pushes did)."""

    def factory(resources: PredictorResources) -> FlatCurved:
        assert resources.model is not None and resources.curved_model is not None
        flat, curved = discrete_model(resources.model), discrete_model(resources.curved_model)
        budget = resources.budget
        searches = tuple(
            PushPredictor(m, budget, contact_choice=m.settings.motion.contact_choice)
            for m in (flat, curved)
        )
        return FlatCurved((searches[0], searches[1]), k)

    return factory


_MODEL = frozenset({Needs.MODEL})
_TWO_MODELS = frozenset({Needs.MODEL, Needs.CURVED_MODEL})


def _register_learned(
    name: str, label: str, factory, needs: frozenset[Needs], description: str, rank: int
) -> PredictorSpec:
    spec = PredictorSpec(name, label, Family.LEARNED, factory, needs, description, rank)
    return register(spec)


RO = _register_learned(
    "ro", "RO", _improved(0), _MODEL,
    "the robot–object expert, conditioned on the contact's context, with a density", 10,
)  # fmt: skip
RO3OE = _register_learned(
    "ro3oe", "RO+3OE", _improved(3), _MODEL,
    "RO and 3 object–environment experts (contexts, density)", 11,
)  # fmt: skip
RO5OE = _register_learned(
    "ro5oe", "RO+5OE", _improved(5), _MODEL,
    "RO and 5 object–environment experts (contexts, density)", 12,
)  # fmt: skip
RO_PAPER = _register_learned(
    "ro_paper", "RO (paper)", _poe(0), _MODEL, "the paper's robot–object expert alone", 20
)
RO3OE_PAPER = _register_learned(
    "ro3oe_paper", "RO+3OE (paper)", _poe(3), _MODEL,
    "the paper's RO and 3 object–environment experts", 21,
)  # fmt: skip
RO5OE_PAPER = _register_learned(
    "ro5oe_paper", "RO+5OE (paper)", _poe(5), _MODEL,
    "the paper's RO and 5 object–environment experts", 22,
)  # fmt: skip
RO_FC = _register_learned(
    "ro_fc", "RO f+c", _flat_curved(0), _TWO_MODELS,
    "RO with a flat (cube) and a curved (cylinder) model set, chosen per push", 60,
)  # fmt: skip
RO3OE_FC = _register_learned(
    "ro3oe_fc", "RO+3OE f+c", _flat_curved(3), _TWO_MODELS,
    "RO+3OE with a flat and a curved model set, chosen per push", 61,
)  # fmt: skip

__all__ = [
    "FLAT_CURVED_NAMES",
    "RO",
    "RO3OE",
    "RO3OE_FC",
    "RO3OE_PAPER",
    "RO5OE",
    "RO5OE_PAPER",
    "RO_FC",
    "RO_PAPER",
    "FlatCurved",
    "ProductOfExperts",
    "improved",
    "improved_predictors",
]
