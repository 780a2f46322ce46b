"""A trained push model: contact models, motion models, the settings and seed that made it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.learning.calibration import DensityCalibration
from pioneer_push_predictor.learning.contact import (
    ContactSettings,
    EnvironmentContactModel,
    LinkContactModel,
    learn_environment_contact_model,
    learn_robot_contact_model,
)
from pioneer_push_predictor.learning.motion import (
    MotionBandwidths,
    MotionModel,
    MotionSettings,
    TrainingPush,
    train_motion_models,
    with_extra_kernels,
)
from pioneer_push_predictor.learning.query import QuerySettings
from pioneer_push_predictor.rng import as_generator
from pioneer_push_predictor.robot import Link


@dataclass(frozen=True)
class ModelSettings:
    """Every setting that shapes a model, stored inside the model file; ``calibration``:
    how the improved predictors' covariances are scaled (fitted on the validation set, with
    RO+3OE's predictions); ``ro_calibration``: the improved RO's own, fitted the same way
    on its predictions (None: RO uses ``calibration``, as models calibrated before)."""

    contact: ContactSettings = field(default_factory=ContactSettings)
    query: QuerySettings = field(default_factory=QuerySettings)
    motion: MotionSettings = field(default_factory=MotionSettings)
    calibration: DensityCalibration = field(default_factory=DensityCalibration)
    ro_calibration: DensityCalibration | None = None

    def calibration_for(self, num_env_contacts: int) -> DensityCalibration:
        """The density calibration of the improved RO+kOE with ``k = num_env_contacts``:
        ``ro_calibration`` for RO alone when the model has one, else ``calibration``."""
        if num_env_contacts == 0 and self.ro_calibration is not None:
            return self.ro_calibration
        return self.calibration


@dataclass(frozen=True)
class PushModel:
    """Contact models per link, the object–environment model, motion models, provenance;
    ``curved``: a second model set trained on a curved object (a cylinder), which the
    improved predictors choose per push where the touched surface looks curved
    (:mod:`~pioneer_push_predictor.learning.selection`); None for one training object."""

    contact_models: dict[Link, LinkContactModel]
    environment_model: EnvironmentContactModel
    motion_models: tuple[MotionModel, ...]
    settings: ModelSettings
    seed: int
    info: dict[str, Any] = field(default_factory=dict)
    curved: PushModel | None = None

    def prepare(self) -> None:
        """Compute now, for every motion model (and the curved set's), what the first
        prediction would otherwise compute (:meth:`MotionModel.prepare`)."""
        for m in self.motion_models:
            m.prepare()
        if self.curved is not None:
            self.curved.prepare()


def train_model(
    cube_features: SurfaceFeatures,
    contact_link_poses: dict[Link, FloatArray],
    pushes: Sequence[TrainingPush],
    settings: ModelSettings | None = None,
    seed: int = 0,
    info: dict[str, Any] | None = None,
) -> PushModel:
    """Learn a :class:`PushModel` from the training object's single shot and its pushes.

    ``contact_link_poses``: for each link, its world pose in full contact with a visible face
    of the object as seen in ``cube_features`` (paper §V-A).
    """
    settings = settings or ModelSettings()
    gen = as_generator(seed)
    contact_models = {
        link: learn_robot_contact_model(cube_features, pose, link, settings.contact)
        for link, pose in contact_link_poses.items()
    }
    env = learn_environment_contact_model(cube_features, settings.contact, gen)
    motion = train_motion_models(
        pushes, contact_models, env, settings.motion, settings.contact, settings.query, gen
    )
    return PushModel(contact_models, env, tuple(motion), settings, int(seed), dict(info or {}))


def with_extra_object(
    model: PushModel, extra: Sequence[MotionModel], info: dict[str, Any] | None = None
) -> PushModel:
    """``model`` whose motion models also hold the kernels of ``extra``: motion models
    (discrete or action-conditioned) trained on an extra training object's pushes with
    ``model``'s contact models
    (:func:`~pioneer_push_predictor.learning.motion.with_extra_kernels`; a (link, action,
    kind) that ``model`` lacks is added, marked as not primary). Kernels of an earlier
    extra object are replaced (all of them: a model given no extra kernels here keeps its
    primary ones alone); the curved set is kept. The paper's predictors still see the
    primary object's kernels alone. Action-conditioned models lose their stored
    familiarity references (recompute them:
    :func:`~pioneer_push_predictor.learning.with_known_supports`). ``info``: recorded as
    ``info["extra_object"]``."""
    out: list[MotionModel] = []
    used: set[int] = set()
    for mm in model.motion_models:
        match = next(
            (i for i, e in enumerate(extra) if i not in used and mm.answers_like(e)), None
        )
        if match is None:
            primary = mm.primary()
            if primary is not None:
                out.append(primary)
            continue
        used.add(match)
        out.append(with_extra_kernels(mm, extra[match]))
    out += [with_extra_kernels(None, e) for i, e in enumerate(extra) if i not in used]
    new_info = {**model.info}
    if info is not None:
        new_info["extra_object"] = info
    return replace(model, motion_models=tuple(out), info=new_info)


def with_bandwidths(model: PushModel, bandwidths: MotionBandwidths) -> PushModel:
    """``model`` with every motion model's bandwidths replaced (``σ_r`` rescaled by the
    ratio of the curvature factors, as Scott's rule is linear in it). The kernels are not
    retrained: bandwidths are a choice made at prediction time."""
    motions = tuple(
        replace(
            mm,
            bandwidths=bandwidths,
            sigma_r=np.maximum(
                mm.sigma_r * bandwidths.curvature_factor / mm.bandwidths.curvature_factor, 1e-4
            ),
        )
        for mm in model.motion_models
    )
    settings = replace(
        model.settings, motion=replace(model.settings.motion, bandwidths=bandwidths)
    )
    return replace(model, motion_models=motions, settings=settings)


def context_model(model: PushModel) -> PushModel:
    """``model`` (and its curved set) with the model's improved (context) bandwidths in
    force: what the improved predictors search with (see
    :mod:`~pioneer_push_predictor.learning.context`)."""
    bandwidths = model.settings.motion.context_bandwidths
    curved = None if model.curved is None else with_bandwidths(model.curved, bandwidths)
    return replace(with_bandwidths(model, bandwidths), curved=curved)
