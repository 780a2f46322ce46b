"""Where the shipped configuration and the shipped model live (pure core).

From a source checkout (``make setup`` installs it editable) the repository's ``config/``
folder is used, so edits take effect at once; from an installed package (colcon, pip),
the copy in ``share/pioneer_push_predictor/config``.
"""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = "pioneer_push_predictor"
#: The shipped model file, inside the package (next to its ``.json`` record).
SHIPPED_MODEL = Path(__file__).resolve().parent / "data" / "models" / "default.npz"


class ConfigError(FileNotFoundError):
    """The configuration folder or a file in it cannot be found."""


def config_dir() -> Path:
    """The folder holding the shipped ``*.yaml`` parameter files."""
    source = Path(__file__).resolve().parents[1] / "config"
    if source.is_dir():
        return source
    installed = Path(sys.prefix) / "share" / PACKAGE / "config"
    if installed.is_dir():
        return installed
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE)) / "config"
    except Exception as err:  # ament_index raises its own error types
        msg = f"cannot find {PACKAGE}'s config folder (looked in {source} and {installed})"
        raise ConfigError(msg) from err


def config_files() -> list[Path]:
    """Every shipped parameter file, sorted; each node reads its own section of each."""
    return sorted(config_dir().glob("*.yaml"))


def shipped_model_path() -> Path:
    """The shipped model file (``pioneer_push_predictor/data/models/default.npz``): what
    the predictor node, ``demo``, ``evaluate`` and ``train --default`` use by default."""
    return SHIPPED_MODEL
