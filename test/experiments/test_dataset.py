"""Dataset files: the typed record, its file keys, round trips, versions, bad files."""

from __future__ import annotations

import json
from dataclasses import fields, replace

import numpy as np
import pytest

from pioneer_push_predictor.experiments import (
    DATASET_FORMAT_VERSION,
    PUSH_KEYS,
    SHOT_KEYS,
    CollectPlan,
    ContactSource,
    DatasetError,
    ExperimentError,
    PushDataset,
    ShotData,
    collect,
    dataset_keys,
    load_push_set,
)

FACES = CollectPlan(
    "training_cube", link="side", contacts=2, rollouts=1, duration=1.0, yaw_rates_deg=(0.0, 10.0)
)


@pytest.fixture(scope="module")
def faces():
    """A small face-middle dataset: 2 placements × 2 actions × 1 rollout, 1 s pushes."""
    return collect(FACES, seed=3)


def _file_arrays(path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


def _assert_same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert list(a) == list(b)
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_key_tables_match_the_record_fields():
    assert [f.name for f in fields(ShotData)] == list(SHOT_KEYS)
    assert [f.name for f in fields(PushDataset)][2:-2] == list(PUSH_KEYS)
    assert dataset_keys(shots=False)[:3] == ("format_version", "object_name", "object_yaml")


def test_face_middle_dataset_round_trip(faces, tmp_path):
    assert len(faces) == 4 and faces.shots is None
    assert faces.contact_source is ContactSource.FACE_MIDDLE
    assert faces.object_trajectory.shape == (4, 11, 7) and faces.touched.shape[0] == 4
    path = tmp_path / "faces.npz"
    summary = faces.save(path)
    written = _file_arrays(path)
    assert tuple(written) == dataset_keys(shots=False)
    assert int(written["format_version"]) == DATASET_FORMAT_VERSION == 1
    _assert_same(written, faces.to_arrays())
    _assert_same(PushDataset.load(path).to_arrays(), written)
    assert json.loads(path.with_suffix(".json").read_text()) == summary
    assert summary["pushes"] == 4 and summary["link"] == "side"


def test_same_seed_same_arrays(faces):
    again = collect(FACES, seed=3)
    _assert_same(again.to_arrays(), faces.to_arrays())
    other = collect(replace(FACES, yaw_rates_deg=(0.0,)), seed=4)
    assert not np.array_equal(other.seed, faces.seed[: len(other)])


def test_query_density_dataset_round_trip(tiny_set, tmp_path):
    written = _file_arrays(tiny_set)
    assert tuple(written) == dataset_keys(shots=True)
    dataset = PushDataset.load(tiny_set)
    assert dataset.contact_source is ContactSource.QUERY_DENSITY
    _assert_same(dataset.to_arrays(), written)
    # A format-1 file written by plain numpy (as every dataset made so far) reads the same.
    plain = tmp_path / "plain.npz"
    np.savez_compressed(plain, **written)
    again = load_push_set(plain)
    _assert_same(again.dataset.to_arrays(), written)
    assert len(again.features) == len(dataset.shots) == int(written["shot_index"].max()) + 1
    np.testing.assert_array_equal(again.features[0].poses, written["shot_feature_poses"][
        : int(written["shot_feature_count"][0])])  # fmt: skip


def test_other_versions_and_bad_files_are_refused(tiny_set, tmp_path):
    arrays = _file_arrays(tiny_set)
    future = tmp_path / "future.npz"
    np.savez(future, **(arrays | {"format_version": np.array(2)}))
    with pytest.raises(DatasetError, match=r"format version 2.*reads version 1.*pioneer-push"):
        PushDataset.load(future)
    with pytest.raises(ExperimentError, match="format version 2"):
        load_push_set(future)
    no_version = tmp_path / "no_version.npz"
    np.savez(no_version, **{k: v for k, v in arrays.items() if k != "format_version"})
    with pytest.raises(DatasetError, match="not a pioneer_push_predictor dataset"):
        PushDataset.load(no_version)
    lacking = tmp_path / "lacking.npz"
    np.savez(lacking, **{k: v for k, v in arrays.items() if k != "shot_points"})
    with pytest.raises(DatasetError, match=r"lacks shot_points.*pioneer-push collect"):
        PushDataset.load(lacking)
    bent = tmp_path / "bent.npz"
    np.savez(bent, **(arrays | {"object_end": arrays["object_end"][:, :6]}))
    with pytest.raises(DatasetError, match=r"object_end has shape \(20, 6\), expected \(N, 7\)"):
        PushDataset.load(bent)
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(DatasetError, match="not a dataset file"):
        PushDataset.load(tmp_path / "junk.npz")
    with pytest.raises(DatasetError, match="does not exist"):
        PushDataset.load(tmp_path / "nothing.npz")


def test_record_checks_shapes_and_suffix(faces, tmp_path):
    with pytest.raises(DatasetError, match=r"friction has shape \(3,\), expected \(N,\) with N=4"):
        replace(faces, friction=faces.friction[:3])
    with pytest.raises(DatasetError, match=r"must end in \.npz"):
        faces.save(tmp_path / "faces.h5")
