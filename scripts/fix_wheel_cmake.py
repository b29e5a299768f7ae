"""Rewrite the wheel builder's paths hard-coded in the ROS 2 message wheels' CMake exports.

The PyPI wheels of the Jazzy message packages export CMake targets whose include
directories name ``/opt/python/cp311-cp311/...`` (the machine the wheels were built on).
CMake refuses such targets. This rewrites them, inside the given prefix only, to this
interpreter's include directory and numpy's. Idempotent; prints how many files it changed.
"""

from __future__ import annotations

import pathlib
import sys
import sysconfig

import numpy

BUILDER_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILDER_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def fix(prefix: pathlib.Path) -> int:
    """Rewrite every ``share/*/cmake/*Export*.cmake`` under ``prefix``; return the count changed."""
    replacements = {
        BUILDER_NUMPY_INCLUDE: numpy.get_include(),
        BUILDER_PYTHON_INCLUDE: sysconfig.get_paths()["include"],
    }
    changed = 0
    for path in sorted(prefix.glob("share/*/cmake/*.cmake")):
        text = path.read_text()
        new = text
        for old, replacement in replacements.items():
            new = new.replace(old, replacement)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


if __name__ == "__main__":
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)
    print(f"fix_wheel_cmake: rewrote builder paths in {fix(root)} CMake file(s) under {root}")
