"""ament_python build of ballscrew_ros (colcon build / pip install .)."""

import importlib.util
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "ballscrew_ros"


def _executables() -> dict[str, str]:
    """The ROS executables, from the one command table (``ballscrew_ros/__main__.py`` COMMANDS): every ``nodes``
    command and ``bringup``, each its module's ``main``. The table's module is loaded by path (it imports only
    the standard library), so building needs none of the package's dependencies."""
    path = Path(__file__).resolve().parent / PACKAGE / "__main__.py"
    spec = importlib.util.spec_from_file_location(f"{PACKAGE}_commands", path)
    table = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(table)
    return {
        name: f"{module}:main"
        for name, (module, _) in table.COMMANDS.items()
        if module.startswith(f"{PACKAGE}.nodes.") or name == "bringup"
    }


# console_scripts: a small script per executable whose shebang is the interpreter that installed it. colcon
# (setup.py install) puts them in lib/ballscrew_ros (setup.cfg), where ros2 run, ros2 pkg executables and
# launch look; pip puts them in the environment's bin/. ``python -m ballscrew_ros <name>`` runs the same main().
EXECUTABLES = _executables()

# Minimum versions: a ROS 2 Jazzy install's (Ubuntu 24.04; ballscrew_ros.MINIMUM_VERSIONS checks numpy, numba and
# scipy at import, requirements-jazzy.txt tests them) and, for the pip-only ones, the APIs used here. package.xml
# states the same floors (test/test_package_xml.py).
INSTALL_REQUIRES = [
    "numpy>=1.26",
    "scipy>=1.11",  # dbb (ISO 230-4 reference integration), ground-truth plant
    "matplotlib>=3.6",
    "numba>=0.59",
    "PyYAML>=6.0",
    "tqdm>=4.66",  # sweep progress bar
    "rosbags>=0.10",  # typestores (Stores.ROS2_JAZZY), rosbag2 MCAP writer and reader
    "mcap>=1.1",  # bag recover
    "foxglove-sdk>=0.30",  # live: the Foxglove WebSocket server
]
EXTRAS_REQUIRE = {
    # a plain venv has no /opt/ros: the ROS 2 Jazzy wheels of requirements.txt (rclpy + Fast DDS, the messages)
    "venv": ["ros-jazzy-rclpy[fastrtps]>=7.1.6", "ros-jazzy-common-interfaces>=5.3.6"],
    "dask": ["dask[distributed]"],  # sweep --scheduler ADDR
    "tune": ["optuna>=5.0"],  # tune: Bayesian optimisation of the gains (trial.set_constraint)
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["reporting/templates/*.html"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/axes", glob("config/axes/*.yaml")),  # the presets as axis files (doc/axis.md)
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/layouts", glob("layouts/*")),  # Foxglove and PlotJuggler (doc/live.md)
    ],
    install_requires=["setuptools", *INSTALL_REQUIRES],
    extras_require=EXTRAS_REQUIRE,
    python_requires=">=3.11",
    entry_points={"console_scripts": [f"{name} = {target}" for name, target in EXECUTABLES.items()]},
    zip_safe=True,
    maintainer="ballscrew_ros maintainers",
    maintainer_email="maintainers@ballscrew-ros.invalid",
    description="Networked ball-screw servo axis with LuGre friction and sliding-mode controllers for ROS 2.",
    license="Apache-2.0",
)
