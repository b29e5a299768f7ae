"""Build of the uav_fleet_planner ament_python package (also a plain pip-installable package)."""

import subprocess
from functools import cache
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.develop import develop
from setuptools.command.install_scripts import install_scripts

PACKAGE = "uav_fleet_planner"
#: Executables whose entry point (``nodes/entry.py`` ``guarded``) catches SIGINT/SIGTERM, then unblocks them.
SIGNAL_SAFE = ("planner", "uav_proxy", "coordinator", "sim_clock", "recorder", "web_view", "fleet")
#: Their shebang's launcher: GNU env (coreutils >= 8.31) execs the interpreter with both signals blocked.
BLOCKING_ENV = "/usr/bin/env -S --block-signal=INT --block-signal=TERM"


def config_files() -> list[tuple[str, list[str]]]:
    """data_files entries that install config/ under share/<package>/config, keeping sub-folders."""
    entries: dict[str, list[str]] = {}
    for path in sorted(glob("config/**/*", recursive=True)):
        if not path.endswith("/") and "." in path.rsplit("/", 1)[-1]:
            folder = path.rsplit("/", 1)[0]
            entries.setdefault(f"share/{PACKAGE}/{folder}", []).append(path)
    return sorted(entries.items())


@cache
def env_blocks_signals() -> bool:
    """True where BLOCKING_ENV works (it does on Ubuntu 24.04 and Debian 12)."""
    try:
        return subprocess.run([*BLOCKING_ENV.split(" ", 1), "true"], capture_output=True).returncode == 0
    except OSError:
        return False


class BlockSignalsAtExec:
    """Writes a SIGNAL_SAFE executable's shebang through BLOCKING_ENV: a Ctrl-C or SIGTERM during the
    interpreter's start-up, before the entry point has its handler, stays pending instead of killing
    the process (or being discarded, where SIGINT is ignored) and then ends it with exit code 0."""

    def write_script(self, script_name, contents, *rest) -> None:
        first, _, body = contents.partition("\n")
        blocked = f"#!{BLOCKING_ENV} {first[2:]}"
        if script_name in SIGNAL_SAFE and first.startswith("#!") and len(blocked) < 256 and env_blocks_signals():
            contents = f"{blocked}\n{body}"  # 256: the kernel's shebang limit
        super().write_script(script_name, contents, *rest)


class InstallScripts(BlockSignalsAtExec, install_scripts):
    """``setup.py install`` (``colcon build``) of the executables into lib/<package>."""


class Develop(BlockSignalsAtExec, develop):
    """``setup.py develop`` (``colcon build --symlink-install``) of the executables into lib/<package>."""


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
    cmdclass={"install_scripts": InstallScripts, "develop": Develop},
    entry_points={
        "console_scripts": [
            f"planner = {PACKAGE}.nodes.entry:planner",
            f"uav_proxy = {PACKAGE}.nodes.entry:uav_proxy",
            f"coordinator = {PACKAGE}.nodes.entry:coordinator",
            f"sim_clock = {PACKAGE}.nodes.entry:sim_clock",
            f"recorder = {PACKAGE}.nodes.entry:recorder",
            f"fleet = {PACKAGE}.fleet.runner:run",
            f"web_view = {PACKAGE}.nodes.entry:web_view",
            f"uav-fleet = {PACKAGE}.cli:main",
        ],
    },
)
