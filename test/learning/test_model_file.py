"""Model files round-trip; other versions and damaged files are refused clearly."""

import json

import numpy as np
import pytest

from pioneer_push_predictor.learning import (
    MODEL_FORMAT_VERSION,
    STRAIGHT,
    ModelFileError,
    PushPredictor,
    load_model,
    save_model,
)
from pioneer_push_predictor.learning.synthetic import synthetic_cube_shot


def test_round_trip_gives_the_same_predictions(synthetic, tmp_path):
    model = synthetic[0]
    path = save_model(model, tmp_path / "model.npz")
    loaded = load_model(path)
    assert loaded.seed == model.seed and loaded.settings == model.settings
    assert len(loaded.motion_models) == len(model.motion_models)
    features, _ = synthetic_cube_shot(3)
    a = PushPredictor(model).predict(features, STRAIGHT, link="front", num_env_contacts=3, rng=1)
    b = PushPredictor(loaded).predict(features, STRAIGHT, link="front", num_env_contacts=3, rng=1)
    np.testing.assert_array_equal(a.object_poses, b.object_poses)


def test_other_version_is_refused(synthetic, tmp_path):
    path = save_model(synthetic[0], tmp_path / "model.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    meta["format_version"] = MODEL_FORMAT_VERSION + 1
    np.savez(tmp_path / "future.npz", meta=np.array(json.dumps(meta)), **arrays)
    v = MODEL_FORMAT_VERSION
    refusal = rf"format version {v + 1}.*reads version {v}.*retrain"
    with pytest.raises(ModelFileError, match=refusal):
        load_model(tmp_path / "future.npz")


def test_missing_and_foreign_files(tmp_path):
    with pytest.raises(ModelFileError, match="does not exist"):
        load_model(tmp_path / "nope.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ModelFileError, match="not a pioneer_push_predictor model"):
        load_model(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ModelFileError, match="not a pioneer_push_predictor model"):
        load_model(tmp_path / "other.npz")


def test_support_contact_training_is_recorded_and_a_bad_choice_refused(synthetic, tmp_path):
    from dataclasses import replace

    from pioneer_push_predictor.learning import LearningError, ModelSettings, train_model
    from pioneer_push_predictor.learning.synthetic import CUBE_SIZE, face_contact_link_pose

    model, pushes, features, pose = synthetic
    settings = ModelSettings()
    support = replace(settings, motion=replace(settings.motion, contact_choice="support"))
    links = {lk: face_contact_link_pose(CUBE_SIZE, pose, 1, lk) for lk in model.contact_models}
    trained = train_model(features, links, pushes, support, seed=0)
    loaded = load_model(save_model(trained, tmp_path / "support.npz"))
    assert loaded.settings.motion.contact_choice == "support"
    assert model.settings.motion.contact_choice == "density"
    assert len(loaded.motion_models) == len(model.motion_models)
    with pytest.raises(LearningError, match="contact_choice must be one of"):
        replace(settings.motion, contact_choice="nearest")
