"""ament_python package pioneer_push_predictor; the version is read from package.xml."""

import re
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "pioneer_push_predictor"
HERE = Path(__file__).resolve().parent


def _version() -> str:
    """The one version number of the project, from package.xml."""
    text = (HERE / "package.xml").read_text(encoding="utf-8")
    match = re.search(r"<version>\s*([^<\s]+)\s*</version>", text)
    if match is None:
        raise RuntimeError("package.xml has no <version>")
    return match.group(1)


setup(
    name=PACKAGE,
    version=_version(),
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={PACKAGE: ["data/**/*", "data/*", "py.typed"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    # The Ray backend of the experiment runner (``--backend ray``); pinned in
    # requirements-ray.txt, installed into .venv by ``make setup-ray``.
    extras_require={"ray": ["ray>=2.40"]},
    zip_safe=False,
    maintainer="pioneer_push_predictor maintainers",
    maintainer_email="maintainers@pioneer-push-predictor.org",
    description="Feature-based push prediction for a Pioneer 3-DX (ROS 2 Jazzy).",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [
            f"pioneer-push = {PACKAGE}.cli:main",
            f"predictor_node = {PACKAGE}.ros.predictor_node:main",
            f"push_executor = {PACKAGE}.ros.push_executor:main",
            f"fake_pioneer_driver = {PACKAGE}.ros.fake_pioneer_driver:main",
            f"pointcloud_node = {PACKAGE}.ros.pointcloud_node:main",
        ],
    },
)
