"""``source install/setup.bash`` alone gives the whole environment (the colcon hook share/uav_fleet_planner/hook/venv.sh)."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HOOK = ROOT / "install" / "uav_fleet_planner" / "share" / "uav_fleet_planner" / "hook" / "venv.sh"
CHECK = """
import os, shutil
from ament_index_python.packages import get_package_share_directory as share, get_packages_with_prefixes
import rclpy, std_msgs.msg, uav_fleet_msgs.msg
packages = get_packages_with_prefixes()
print("packages", " ".join(sorted(p for p in packages if p in ("rclpy", "std_msgs", "uav_fleet_msgs", "uav_fleet_planner"))))
print("header", os.path.isfile(os.path.join(share("std_msgs"), "msg", "Header.msg")))
print("run", os.access(os.path.join(packages["uav_fleet_planner"], "lib", "uav_fleet_planner", "planner"), os.X_OK))
print("which", shutil.which("uav-fleet") is not None, shutil.which("fleet") is not None)
"""


def _clean_shell(script: str, shell: str = "bash") -> subprocess.CompletedProcess:
    return subprocess.run(["env", "-i", "HOME=/tmp", "PATH=/usr/bin:/bin", shell, "-c", script],
                          capture_output=True, text=True, timeout=120, cwd="/tmp")


def test_sourcing_setup_bash_alone_gives_messages_ros2_run_cli_and_executables() -> None:
    """In a fresh ``env -i`` shell: the venv's ROS packages are on the ament index, the messages
    import, ``ros2 run``'s lib/<pkg>/<exe> is there, and the CLI and ``fleet`` are on PATH."""
    setup = ROOT / "install" / "setup.bash"
    run = _clean_shell(f'source {setup} && python3 -c \'{CHECK}\' && uav-fleet --help >/dev/null && '
                       f'fleet --dry-run >/dev/null && echo "range $ROS_AUTOMATIC_DISCOVERY_RANGE"')
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.splitlines()
    assert "packages rclpy std_msgs uav_fleet_msgs uav_fleet_planner" in lines
    assert {"header True", "run True", "which True True", "range LOCALHOST"} <= set(lines), run.stdout


def test_posix_sh_setup_works_too() -> None:
    run = _clean_shell(f'. {ROOT / "install" / "setup.sh"} && python3 -c "import uav_fleet_msgs.msg" && '
                       'command -v uav-fleet', shell="sh")
    assert run.returncode == 0 and run.stdout.strip().endswith("/uav-fleet"), run.stderr[-2000:]


def test_hook_changes_nothing_when_the_package_was_not_built_by_a_wheels_venv(tmp_path: Path) -> None:
    """A system-ROS build (executables run by /usr/bin/python3, no ROS in that prefix): the
    environment after the hook is the environment before it."""
    exe = tmp_path / "lib" / "uav_fleet_planner" / "planner"
    exe.parent.mkdir(parents=True)
    exe.write_text("#!/usr/bin/python3\n")
    script = f'env | sort > {tmp_path}/before; COLCON_CURRENT_PREFIX={tmp_path}; . {HOOK}; ' \
             f'unset COLCON_CURRENT_PREFIX; env | sort > {tmp_path}/after'
    for shell in ("sh", "bash"):
        run = _clean_shell(script, shell)
        assert run.returncode == 0, run.stderr
        assert (tmp_path / "before").read_text() == (tmp_path / "after").read_text()
