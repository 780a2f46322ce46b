"""Model files: one ``.npz`` holding a :class:`~pioneer_push_predictor.learning.model.PushModel`.

Layout (format version :data:`MODEL_FORMAT_VERSION`): a JSON string ``meta`` with keys
``format``, ``format_version``, ``seed``, ``settings`` (every setting, bandwidths included),
``info`` (free provenance), ``contact_models`` and ``motion_models`` (per model: its
scalars and the array-name prefix); and float64 arrays ``<prefix>/u``, ``/r``, ``/m``,
``/weights``, ``/sigma_r`` and, for models with contexts, ``/context``; an
action-conditioned motion model (:mod:`~pioneer_push_predictor.learning.actions`) has
``"action": null``, a ``conditioned`` entry (``action_range``, ``action_bandwidths`` and,
optional, ``known_support``: its familiarity references as ``[key, value]`` pairs) and
the array ``/actions`` (each kernel's ``(v, ω, T)``); a model with a curved model set
(:attr:`~pioneer_push_predictor.learning.PushModel.curved`) nests that set's meta under
``curved`` and its arrays under the prefix ``curved/``; a motion model with kernels of an
extra training object has ``primary_kernels`` (how many of its kernels, the first ones,
are the primary object's). A model without action-conditioned
motion models is written as version 2 (:func:`format_version`). Version 1 files (no
contexts) and 2 (no action-conditioned models) still load; any other version is refused
with :class:`~pioneer_push_predictor.learning.errors.ModelFileError`.
"""

from __future__ import annotations

import json
import os
import zipfile
import zlib
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from pioneer_push_predictor.learning.actions import (
    ANY_ACTION,
    ActionBandwidths,
    ActionMotionModel,
    ActionRange,
)
from pioneer_push_predictor.learning.calibration import DensityCalibration
from pioneer_push_predictor.learning.contact import (
    ContactBandwidths,
    ContactSettings,
    EnvironmentContactModel,
    LinkContactModel,
)
from pioneer_push_predictor.learning.errors import ModelFileError
from pioneer_push_predictor.learning.model import ModelSettings, PushModel
from pioneer_push_predictor.learning.motion import (
    Action,
    MotionBandwidths,
    MotionModel,
    MotionSettings,
)
from pioneer_push_predictor.learning.query import QuerySettings
from pioneer_push_predictor.robot import Link

MODEL_FORMAT = "pioneer_push_predictor.model"
MODEL_FORMAT_VERSION = 3
#: Older versions this one still reads (version 1: no contexts, one bandwidth profile;
#: version 2: no action-conditioned motion models).
READABLE_VERSIONS = (1, 2, 3)


def _settings_from_dict(d: dict[str, Any]) -> ModelSettings:
    contact = dict(d["contact"])
    contact["bandwidths"] = ContactBandwidths(**contact["bandwidths"])
    motion = dict(d["motion"])
    motion["bandwidths"] = MotionBandwidths(**motion["bandwidths"])
    if motion.get("context_bandwidths") is not None:
        motion["context_bandwidths"] = MotionBandwidths(**motion["context_bandwidths"])
    calibration = DensityCalibration(**d.get("calibration", {}))
    ro = d.get("ro_calibration")
    return ModelSettings(
        ContactSettings(**contact),
        QuerySettings(**d["query"]),
        MotionSettings(**motion),
        calibration,
        None if ro is None else DensityCalibration(**ro),
    )


def _pack(model: PushModel, root: str, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The meta of ``model`` (arrays added to ``arrays`` under ``root``), with its curved
    set nested under ``curved/``."""
    contacts = []
    for name, cm in [(lk.value, m) for lk, m in model.contact_models.items()] + [
        ("environment", model.environment_model)
    ]:
        prefix = f"{root}contact/{name}"
        contacts.append({"name": name, "prefix": prefix, "sigma_p": cm.sigma_p, "kappa": cm.kappa})
        for key in ("u", "r", "weights", "sigma_r"):
            arrays[f"{prefix}/{key}"] = np.asarray(getattr(cm, key), dtype=np.float64)
    motions = []
    for i, mm in enumerate(model.motion_models):
        prefix = f"{root}motion/{i}"
        entry: dict[str, Any] = {
            "prefix": prefix,
            "link": mm.link.value,
            "action": list(mm.action),
            "kind": mm.kind,
            "bandwidths": asdict(mm.bandwidths),
        }
        if mm.primary_kernels is not None:
            entry["primary_kernels"] = mm.primary_kernels
        if isinstance(mm, ActionMotionModel):
            entry["action"] = None
            entry["conditioned"] = {
                "action_range": asdict(mm.action_range),
                "action_bandwidths": asdict(mm.action_bandwidths),
            }
            if mm.known_support:
                entry["conditioned"]["known_support"] = [[k, v] for k, v in mm.known_support]
            arrays[f"{prefix}/actions"] = np.asarray(mm.actions, dtype=np.float64)
        motions.append(entry)
        for key in ("u", "r", "m", "weights", "sigma_r"):
            arrays[f"{prefix}/{key}"] = np.asarray(getattr(mm, key), dtype=np.float64)
        if mm.context is not None:
            arrays[f"{prefix}/context"] = np.asarray(mm.context, dtype=np.float64)
    meta = {
        "seed": model.seed,
        "settings": asdict(model.settings),
        "info": model.info,
        "contact_models": contacts,
        "motion_models": motions,
    }
    if model.curved is not None:
        meta["curved"] = _pack(model.curved, f"{root}curved/", arrays)
    return meta


def format_version(model: PushModel) -> int:
    """The version ``model`` is written in: :data:`MODEL_FORMAT_VERSION` with
    action-conditioned motion models, else 2 (the same layout, so readers of version 2 load
    it)."""
    sets = [model] if model.curved is None else [model, model.curved]
    conditioned = any(isinstance(m, ActionMotionModel) for s in sets for m in s.motion_models)
    return MODEL_FORMAT_VERSION if conditioned else 2


def save_model(model: PushModel, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` to ``path`` (``.npz``; written to a temporary file, then renamed)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {}
    meta = {"format": MODEL_FORMAT, "format_version": format_version(model),
            **_pack(model, "", arrays)}  # fmt: skip
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        # The ignore: mypy cannot tell that no key of ``arrays`` is "allow_pickle".
        np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)  # type: ignore[arg-type]
    tmp.replace(path)
    return path


def _motion_model(m: dict[str, Any], arrays: dict[str, np.ndarray]) -> MotionModel:
    """One motion model of the meta's ``motion_models`` (discrete or action-conditioned)."""
    p = m["prefix"]
    args = (
        Link(m["link"]),
        ANY_ACTION if m["action"] is None else Action(*m["action"]),
        m["kind"],
        arrays[f"{p}/u"],
        arrays[f"{p}/r"],
        arrays[f"{p}/m"],
        arrays[f"{p}/weights"],
        arrays[f"{p}/sigma_r"],
        MotionBandwidths(**m["bandwidths"]),
        arrays.get(f"{p}/context"),
    )
    primary = m.get("primary_kernels")
    primary = None if primary is None else int(primary)
    conditioned = m.get("conditioned")
    if not conditioned:
        return MotionModel(*args, primary_kernels=primary)
    ranges = {k: tuple(v) for k, v in conditioned["action_range"].items()}
    return ActionMotionModel(
        *args,
        actions=arrays[f"{p}/actions"],
        action_range=ActionRange(**ranges),
        action_bandwidths=ActionBandwidths(**conditioned["action_bandwidths"]),
        known_support=tuple((str(k), float(v)) for k, v in conditioned.get("known_support", ())),
        primary_kernels=primary,
    )


def _unpack(meta: dict[str, Any], arrays: dict[str, np.ndarray], path: Path) -> PushModel:
    try:
        settings = _settings_from_dict(meta["settings"])
        contact_models: dict[Link, LinkContactModel] = {}
        env = None
        for c in meta["contact_models"]:
            p = c["prefix"]
            kernels = (
                arrays[f"{p}/u"], arrays[f"{p}/r"], arrays[f"{p}/weights"],
                float(c["sigma_p"]), float(c["kappa"]), arrays[f"{p}/sigma_r"],
            )  # fmt: skip
            if c["name"] == "environment":
                env = EnvironmentContactModel(*kernels)
            else:
                link = Link(c["name"])
                contact_models[link] = LinkContactModel(*kernels, link=link)
        motions = tuple(_motion_model(m, arrays) for m in meta["motion_models"])
    except (KeyError, TypeError, ValueError) as err:
        msg = f"model file {path} is damaged: {err}"
        raise ModelFileError(msg) from err
    if env is None:
        msg = f"model file {path} has no object–environment contact model"
        raise ModelFileError(msg)
    curved = _unpack(meta["curved"], arrays, path) if meta.get("curved") else None
    return PushModel(contact_models, env, motions, settings, int(meta["seed"]), meta["info"],
                     curved)  # fmt: skip


def load_model(path: str | os.PathLike[str]) -> PushModel:
    """Read a model file; :class:`ModelFileError` says what is wrong with a bad one."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in data.files if k != "meta"}
    except FileNotFoundError as err:
        msg = f"model file {path} does not exist"
        raise ModelFileError(msg) from err
    except (
        OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error,
        json.JSONDecodeError,
    ) as err:  # fmt: skip
        msg = f"{path} is not a pioneer_push_predictor model file ({err or type(err).__name__})"
        raise ModelFileError(msg) from err
    broken = sorted(
        k for k, a in arrays.items() if a.dtype.kind in "fc" and not np.isfinite(a).all()
    )
    if broken:
        msg = f"model file {path} is damaged: {', '.join(broken)} hold non-finite values"
        raise ModelFileError(msg)
    if meta.get("format") != MODEL_FORMAT:
        msg = f"{path} is not a pioneer_push_predictor model file (format {meta.get('format')!r})"
        raise ModelFileError(msg)
    version = meta.get("format_version")
    if version not in READABLE_VERSIONS:
        msg = (
            f"model file {path} has format version {version}, but this pioneer_push_predictor "
            f"reads version {MODEL_FORMAT_VERSION}; retrain it with `pioneer-push train`"
        )
        raise ModelFileError(msg)
    return _unpack(meta, arrays, path)
