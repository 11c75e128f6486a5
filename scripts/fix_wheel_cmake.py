"""Rewrite the build machine's include paths in the ROS wheels' CMake export files.

Why this exists: the ros-jazzy-* wheels on PyPI were built in a manylinux container whose Python
lived under /opt/python/cp3XX-cp3XX. Their exported CMake targets (share/*/cmake/*.cmake) still
name that interpreter's include directory and numpy's include directory, and CMake refuses an
imported target whose include path does not exist ("includes non-existent path"). This script
points those strings at the include directories of the venv's own Python and numpy.

It only touches files under the given prefix (the project's own venv) and is idempotent: a second
run finds nothing to rewrite.
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

import numpy

_PY_INCLUDE = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")
_NP_INCLUDE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/(?:_core|core)/include"
)


def main(prefix: str) -> int:
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for path in Path(prefix, "share").glob("*/cmake/*.cmake"):
        text = path.read_text()
        new = _NP_INCLUDE.sub(np_include, text)
        new = _PY_INCLUDE.sub(py_include, new)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"fix_wheel_cmake: rewrote {changed} CMake export file(s) under {prefix}/share")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else sys.prefix))
