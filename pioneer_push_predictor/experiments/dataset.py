"""Datasets of simulated pushes: one typed, versioned record and its ``.npz`` file.

A :class:`PushDataset` is what ``pioneer-push collect`` writes and ``pioneer-push train``
reads: N pushes of one object, each with its command, friction, seed, start and end poses,
trajectories and contacts (:data:`PUSH_KEYS`). A dataset whose contacts were drawn from a
query density on camera shots also carries those shots (:class:`ShotData`,
:data:`SHOT_KEYS`): the features and the full-contact link poses its contact models are
learned from, so that it is self-contained for training.

File: one ``.npz`` (numpy arrays only, no pickles; written to a temporary file, then
renamed) whose keys are ``format_version``, ``object_name``, ``object_yaml``, the
:data:`PUSH_KEYS` and, for query-density sets, ``contact_source`` and the
:data:`SHOT_KEYS`; a ``.json`` summary beside it. A file of another
:data:`DATASET_FORMAT_VERSION` is refused with a message saying how to make it again.
docs/interfaces.md describes every key.

Shapes use N pushes, K trajectory samples, G robot geoms, S shots, F features and P object
points over all shots, L learned contact models. Poses are ``[x, y, z, qx, qy, qz, qw]``
in the world (``odom``) frame, metres.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from pioneer_push_predictor.experiments.errors import DatasetError
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.robot import Link, parse_link

#: The dataset file format this code writes and reads.
DATASET_FORMAT_VERSION = 1

#: Keys of every dataset, in file order: shape (symbols as in the module docstring) and
#: meaning.
PUSH_KEYS: dict[str, tuple[tuple[str | int, ...], str]] = {
    "link": (("N",), "str, front / side / side_right"),
    "contact_index": (("N",), "int, which contact (placement) the push starts from"),
    "face_index": (("N",), "int, the face of a face-middle placement; -1 for query density"),
    "twist": (("N", 2), "commanded (vx m/s, wz rad/s) in base_link"),
    "duration": (("N",), "s the twist was held"),
    "friction": (("N",), "the contact friction of the rollout"),
    "seed": (("N",), "int, the rollout's seed"),
    "robot_start": (("N", 7), "base_link pose at t = 0"),
    "object_start": (("N", 7), "object pose at t = 0"),
    "object_end": (("N", 7), "object pose at t = duration"),
    "robot_end": (("N", 7), "base_link pose at t = duration"),
    "times": (("K",), "s, the trajectory samples"),
    "object_trajectory": (("N", "K", 7), "object poses at times"),
    "robot_trajectory": (("N", "K", 7), "base_link poses at times"),
    "link_touched": (("N",), "bool, the pushing link touched the object"),
    "touched": (("N", "G"), "bool, robot geom robot_geoms[g] touched the object"),
    "robot_geoms": (("G",), "str, the robot's geom names"),
    "ground_contact": (("N", "K"), "int, object-ground contact points at times"),
}

#: Keys a query-density dataset adds (after ``contact_source``), in file order.
SHOT_KEYS: dict[str, tuple[tuple[str | int, ...], str]] = {
    "link_pose": (("N", 7), "the pushing link's world pose at t = 0"),
    "action_repeat": (("N",), "int, which repetition of the (contact, action)"),
    "shot_index": (("N",), "int, the shot the push starts from"),
    "shot_object_pose": (("S", 7), "the object's true pose at each shot"),
    "shot_camera_pose": (("S", 7), "camera_depth_optical_frame pose at each shot"),
    "shot_estimated_pose": (("S", 7), "the features' object-pose estimate"),
    "shot_feature_count": (("S",), "int, features per shot (rows of the next two, in order)"),
    "shot_feature_poses": (("F", 7), "feature frames (world)"),
    "shot_feature_curvatures": (("F", 2), "curvature descriptors"),
    "shot_point_count": (("S",), "int, object points per shot"),
    "shot_points": (("P", 3), "segmented object points (world)"),
    "contact_model_link": (("L",), "str, links with a learned contact model"),
    "contact_model_link_pose": (("L", 7), "full-contact link pose on shot 0 it was learned from"),
}

#: What to run to make a dataset again (in messages about unreadable files).
REMAKE_HINT = (
    "make it again with `pioneer-push collect` (a training, validation or query-density "
    "set for training; `pioneer-push train` remakes the shipped model's sets)"
)


class ContactSource(Enum):
    """Where a dataset's contacts come from."""

    #: The link flat against the middle of a face (``collect`` without a shot).
    FACE_MIDDLE = "face_middle"
    #: Drawn from a query density on a camera shot (the paper's training set).
    QUERY_DENSITY = "query_density"


def _check_shapes(
    arrays: Mapping[str, np.ndarray],
    spec: Mapping[str, tuple[tuple[str | int, ...], str]],
    sizes: dict[str, int],
    where: str,
) -> None:
    """Each array's shape against ``spec``; binds symbols in ``sizes`` on first sight."""
    for key, (shape, _) in spec.items():
        value = arrays[key]
        if value.ndim != len(shape):
            msg = f"{where}: {key} has shape {value.shape}, expected {_shape_text(shape)}"
            raise DatasetError(msg)
        for dim, want in zip(value.shape, shape, strict=True):
            if isinstance(want, str):
                want = sizes.setdefault(want, dim)
            if dim != want:
                msg = (
                    f"{where}: {key} has shape {value.shape}, expected {_shape_text(shape)} "
                    f"with {', '.join(f'{k}={v}' for k, v in sizes.items())}"
                )
                raise DatasetError(msg)


def _shape_text(shape: tuple[str | int, ...]) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"


@dataclass(frozen=True, eq=False)
class ShotData:
    """The camera shots of a query-density dataset and what was learned on them.

    Per push: ``link_pose`` ``(N, 7)``, ``action_repeat`` ``(N,)``, ``shot_index``
    ``(N,)``. Per shot: ``shot_object_pose``, ``shot_camera_pose``, ``shot_estimated_pose``
    ``(S, 7)``, ``shot_feature_count``, ``shot_point_count`` ``(S,)``; the shots' features
    and points one after the other: ``shot_feature_poses`` ``(F, 7)``,
    ``shot_feature_curvatures`` ``(F, 2)``, ``shot_points`` ``(P, 3)``. Contact models:
    ``contact_model_link`` ``(L,)`` str, ``contact_model_link_pose`` ``(L, 7)``.
    """

    link_pose: np.ndarray
    action_repeat: np.ndarray
    shot_index: np.ndarray
    shot_object_pose: np.ndarray
    shot_camera_pose: np.ndarray
    shot_estimated_pose: np.ndarray
    shot_feature_count: np.ndarray
    shot_feature_poses: np.ndarray
    shot_feature_curvatures: np.ndarray
    shot_point_count: np.ndarray
    shot_points: np.ndarray
    contact_model_link: np.ndarray
    contact_model_link_pose: np.ndarray

    def __post_init__(self) -> None:
        for key in SHOT_KEYS:
            object.__setattr__(self, key, np.asarray(getattr(self, key)))

    def __len__(self) -> int:
        """Number of shots."""
        return len(self.shot_object_pose)

    def features(self) -> tuple[SurfaceFeatures, ...]:
        """Each shot's :class:`SurfaceFeatures` (world frame)."""
        out, f0, p0 = [], 0, 0
        counts = zip(self.shot_feature_count, self.shot_point_count, strict=True)
        for s, (nf, npt) in enumerate(counts):
            out.append(
                SurfaceFeatures(
                    self.shot_feature_poses[f0 : f0 + nf],
                    self.shot_feature_curvatures[f0 : f0 + nf],
                    self.shot_estimated_pose[s],
                    self.shot_points[p0 : p0 + npt],
                )
            )
            f0, p0 = f0 + int(nf), p0 + int(npt)
        return tuple(out)

    def contact_link_poses(self) -> dict[Link, np.ndarray]:
        """The full-contact link pose ``(7,)`` each contact model was learned from."""
        pairs = zip(self.contact_model_link, self.contact_model_link_pose, strict=True)
        return {parse_link(str(link)): pose for link, pose in pairs}


@dataclass(frozen=True, eq=False)
class PushDataset:
    """N simulated pushes of one object (arrays as in :data:`PUSH_KEYS`), and for a
    query-density dataset its camera shots (``shots``).

    Build one from the simulation (:func:`~pioneer_push_predictor.experiments.collect`,
    :func:`~pioneer_push_predictor.experiments.make_push_set`), or with :meth:`load`;
    :meth:`save` writes it. Shapes are checked on construction (:class:`DatasetError`).
    """

    object_name: str
    object_yaml: str
    link: np.ndarray
    contact_index: np.ndarray
    face_index: np.ndarray
    twist: np.ndarray
    duration: np.ndarray
    friction: np.ndarray
    seed: np.ndarray
    robot_start: np.ndarray
    object_start: np.ndarray
    object_end: np.ndarray
    robot_end: np.ndarray
    times: np.ndarray
    object_trajectory: np.ndarray
    robot_trajectory: np.ndarray
    link_touched: np.ndarray
    touched: np.ndarray
    robot_geoms: np.ndarray
    ground_contact: np.ndarray
    shots: ShotData | None = None
    format_version: int = DATASET_FORMAT_VERSION

    def __post_init__(self) -> None:
        where = f"dataset of {self.object_name!r}"
        if self.format_version != DATASET_FORMAT_VERSION:
            msg = (
                f"{where}: format version {self.format_version}, but this code writes and "
                f"reads version {DATASET_FORMAT_VERSION}"
            )
            raise DatasetError(msg)
        for key in PUSH_KEYS:
            object.__setattr__(self, key, np.asarray(getattr(self, key)))
        sizes: dict[str, int] = {}
        _check_shapes({k: getattr(self, k) for k in PUSH_KEYS}, PUSH_KEYS, sizes, where)
        if self.shots is not None:
            _check_shapes({k: getattr(self.shots, k) for k in SHOT_KEYS}, SHOT_KEYS, sizes, where)
            if sizes["F"] != int(self.shots.shot_feature_count.sum()) or sizes["P"] != int(
                self.shots.shot_point_count.sum()
            ):
                msg = f"{where}: the shots' feature or point counts do not add up"
                raise DatasetError(msg)

    def __len__(self) -> int:
        """Number of pushes."""
        return len(self.friction)

    @property
    def contact_source(self) -> ContactSource:
        return ContactSource.FACE_MIDDLE if self.shots is None else ContactSource.QUERY_DENSITY

    # ------------------------------------------------------------------ arrays and files

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The file's arrays by key, in file order."""
        out: dict[str, np.ndarray] = {
            "format_version": np.array(self.format_version),
            "object_name": np.array(self.object_name),
            "object_yaml": np.array(self.object_yaml),
        }
        out |= {key: getattr(self, key) for key in PUSH_KEYS}
        if self.shots is not None:
            out["contact_source"] = np.array(self.contact_source.value)
            out |= {key: getattr(self.shots, key) for key in SHOT_KEYS}
        return out

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], where: str = "dataset") -> PushDataset:
        """A dataset from a file's arrays; :class:`DatasetError` names what is wrong."""
        if "format_version" not in arrays:
            msg = f"{where} is not a pioneer_push_predictor dataset (no format_version)"
            raise DatasetError(msg)
        version = int(arrays["format_version"])
        if version != DATASET_FORMAT_VERSION:
            msg = (
                f"{where} has dataset format version {version}, but this "
                f"pioneer_push_predictor reads version {DATASET_FORMAT_VERSION}; {REMAKE_HINT}"
            )
            raise DatasetError(msg)
        source = str(arrays.get("contact_source", ContactSource.FACE_MIDDLE.value))
        try:
            kind = ContactSource(source)
        except ValueError:
            msg = f"{where} has an unknown contact_source {source!r}"
            raise DatasetError(msg) from None
        wanted = ["object_name", "object_yaml", *PUSH_KEYS]
        if kind is ContactSource.QUERY_DENSITY:
            wanted += list(SHOT_KEYS)
        missing = [key for key in wanted if key not in arrays]
        if missing:
            msg = f"{where} lacks {', '.join(missing)}; {REMAKE_HINT}"
            raise DatasetError(msg)
        shots = None
        if kind is ContactSource.QUERY_DENSITY:
            shots = ShotData(**{key: arrays[key] for key in SHOT_KEYS})
        try:
            return cls(
                object_name=str(arrays["object_name"]),
                object_yaml=str(arrays["object_yaml"]),
                shots=shots,
                format_version=version,
                **{key: arrays[key] for key in PUSH_KEYS},
            )
        except DatasetError as err:
            msg = f"{where}: {err}; {REMAKE_HINT}"
            raise DatasetError(msg) from err

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> PushDataset:
        """Read a dataset file; :class:`DatasetError` says what is wrong with a bad one."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {key: data[key] for key in data.files}
        except FileNotFoundError as err:
            msg = f"dataset {path} does not exist"
            raise DatasetError(msg) from err
        except (OSError, ValueError) as err:
            msg = f"{path} is not a dataset file ({err})"
            raise DatasetError(msg) from err
        return cls.from_arrays(arrays, f"dataset {path}")

    def save(self, path: str | os.PathLike[str], extra: Mapping[str, Any] | None = None) -> dict:
        """Write the ``.npz`` and a ``.json`` summary (plus ``extra``) beside it; returns the
        summary."""
        path = Path(path)
        if path.suffix != ".npz":
            msg = f"a dataset file must end in .npz, got {path}"
            raise DatasetError(msg)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        arrays: dict[str, Any] = self.to_arrays()
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        tmp.replace(path)
        summary = self.summary(path) | dict(extra or {})
        text = json.dumps(summary, indent=2) + "\n"
        path.with_suffix(".json").write_text(text, encoding="utf-8")
        return summary

    def summary(self, path: str | os.PathLike[str]) -> dict:
        """What the ``.json`` beside the file says about it."""
        moved = np.linalg.norm(self.object_end[:, :2] - self.object_start[:, :2], axis=1)
        out: dict[str, Any] = {
            "file": str(path),
            "format_version": self.format_version,
            "object": self.object_name,
        }
        if self.shots is None:
            return out | {
                "link": str(self.link[0]),
                "pushes": len(self),
                "link_touched_fraction": float(self.link_touched.mean()),
                "object_displacement_mean_m": float(moved.mean()),
                "friction_min": float(self.friction.min()),
                "friction_max": float(self.friction.max()),
            }
        links, counts = np.unique(self.link, return_counts=True)
        return out | {
            "contact_source": self.contact_source.value,
            "pushes": len(self),
            "pushes_per_link": {str(k): int(v) for k, v in zip(links, counts, strict=True)},
            "shots": len(self.shots),
            "link_touched_fraction": float(self.link_touched.mean()),
            "object_displacement_mean_m": float(moved.mean()),
        }


def dataset_keys(shots: bool) -> tuple[str, ...]:
    """Every key of a dataset file, in file order (with or without shots)."""
    keys = ("format_version", "object_name", "object_yaml", *PUSH_KEYS)
    return (*keys, "contact_source", *SHOT_KEYS) if shots else keys
