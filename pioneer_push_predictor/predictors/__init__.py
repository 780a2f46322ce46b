"""Push predictors behind one interface, by name: the paper's baseline and learned
product-of-experts predictors, the physics oracle and noise floor, the physics-from-the-shot
predictor and its hybrid with the learned experts. Pure core, no ROS.

``build_predictor("ro3oe", PredictorResources(model=...))`` makes one;
``predictor_names()`` lists them in table order; each answers ``predict(PushQuery, rng,
truth)`` with a :class:`~pioneer_push_predictor.learning.PushPrediction`.
"""

from pioneer_push_predictor.predictors import (  # noqa: F401  (registers)
    hybrid,
    learned,
    noise_floor,
    physics,
    reference,
)
from pioneer_push_predictor.predictors.base import (
    Family,
    GroundTruth,
    Needs,
    Predictor,
    PredictorResources,
    PredictorSpec,
    PushQuery,
    build_predictor,
    predictor_names,
    predictor_spec,
    register,
)
from pioneer_push_predictor.predictors.errors import PredictorError
from pioneer_push_predictor.predictors.learned import (
    FLAT_CURVED_NAMES,
    FlatCurved,
    ProductOfExperts,
)
from pioneer_push_predictor.predictors.reference import ORACLE_FRICTION, Baseline, Oracle

__all__ = [
    "FLAT_CURVED_NAMES",
    "ORACLE_FRICTION",
    "Baseline",
    "Family",
    "FlatCurved",
    "GroundTruth",
    "Needs",
    "Oracle",
    "Predictor",
    "PredictorError",
    "PredictorResources",
    "PredictorSpec",
    "ProductOfExperts",
    "PushQuery",
    "build_predictor",
    "predictor_names",
    "predictor_spec",
    "register",
]
