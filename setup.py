"""ament_python build of ballscrew_ros (colcon build / pip install .)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "ballscrew_ros"

# One executable per ROS node / tool, each a ``main()``; ``ros2 run ballscrew_ros <name>`` finds them under
# ``lib/ballscrew_ros`` and ``python -m ballscrew_ros <name>`` reaches the same functions from a venv.
# They are installed as data files (the small launchers in ballscrew_ros/nodes/bin run
# ``python -m ballscrew_ros <name>``), not console_scripts: pip would put console scripts on PATH as bare
# ``plant``/``controller`` and never under lib/ballscrew_ros, where ros2 run and ament look.
EXECUTABLES: dict[str, str] = {
    "plant": "ballscrew_ros.nodes.plant:main",
    "controller": "ballscrew_ros.nodes.controller:main",
    "reference": "ballscrew_ros.nodes.reference:main",
    "bringup": "ballscrew_ros.cli.bringup:main",
    "recorder": "ballscrew_ros.nodes.recorder:main",
    "relay": "ballscrew_ros.nodes.relay:main",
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
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"lib/{PACKAGE}", [f"{PACKAGE}/nodes/bin/{name}" for name in EXECUTABLES]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ballscrew_ros maintainers",
    maintainer_email="maintainers@ballscrew-ros.invalid",
    description="Networked ball-screw servo axis with LuGre friction and sliding-mode controllers for ROS 2.",
    license="Apache-2.0",
)
