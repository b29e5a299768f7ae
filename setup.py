"""Build of the uav_fleet_planner ament_python package (also a plain pip-installable package)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "uav_fleet_planner"


def config_files() -> list[tuple[str, list[str]]]:
    """data_files entries that install config/ under share/<package>/config, keeping sub-folders."""
    entries: dict[str, list[str]] = {}
    for path in sorted(glob("config/**/*", recursive=True)):
        if not path.endswith("/") and "." in path.rsplit("/", 1)[-1]:
            folder = path.rsplit("/", 1)[0]
            entries.setdefault(f"share/{PACKAGE}/{folder}", []).append(path)
    return sorted(entries.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/hook", ["resource/hook/venv.sh"]),  # named in colcon.pkg
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
        *config_files(),
    ],
    package_data={PACKAGE: ["py.typed"],
                  f"{PACKAGE}.bench": ["data/top/*.md", "data/top/*.csv", "data/top/instances/*.txt"],
                  f"{PACKAGE}.web": ["static/*"]},  # the operator page (served by web_view)
    install_requires=["setuptools"],
    extras_require={"bench": ["ortools>=9.10", "pyvrp>=0.14"]},
    zip_safe=True,
    maintainer="uav_fleet_planner maintainers",
    maintainer_email="maintainers@uav-fleet-planner.dev",
    description="Multi-UAV sensor-network data collection planner (ROS 2 Jazzy).",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            f"planner = {PACKAGE}.nodes.entry:planner",
            f"uav_proxy = {PACKAGE}.nodes.entry:uav_proxy",
            f"coordinator = {PACKAGE}.nodes.entry:coordinator",
            f"sim_clock = {PACKAGE}.nodes.entry:sim_clock",
            f"recorder = {PACKAGE}.nodes.entry:recorder",
            f"fleet = {PACKAGE}.fleet.runner:main",
            f"web_view = {PACKAGE}.nodes.entry:web_view",
            f"uav-fleet = {PACKAGE}.cli:main",
        ],
    },
)
