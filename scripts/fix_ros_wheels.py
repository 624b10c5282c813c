"""Point the ROS wheels' exported CMake files at this interpreter's include dirs.

The ROS 2 wheels were built in a manylinux image, and their generated
``*__rosidl_generator_pyExport.cmake`` files hard-code that image's Python and
numpy include directories. CMake then refuses to import the targets
("includes non-existent path"), so building any message package fails. We
rewrite those two paths inside the venv, to this interpreter's. Idempotent:
running it again changes nothing. See ../shared/TOOLCHAIN.md.
"""

from __future__ import annotations

import pathlib
import sys
import sysconfig

import numpy

MANYLINUX_PY_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
MANYLINUX_NUMPY_INCLUDE = (
    "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"
)


def main() -> int:
    prefix = pathlib.Path(sys.prefix)
    replacements = {
        MANYLINUX_NUMPY_INCLUDE: numpy.get_include(),
        MANYLINUX_PY_INCLUDE: sysconfig.get_paths()["include"],
    }
    changed = 0
    for path in sorted((prefix / "share").glob("*/cmake/*Export*.cmake")):
        text = path.read_text()
        new = text
        # numpy's path first: it contains the Python prefix as a substring.
        for old, repl in replacements.items():
            new = new.replace(old, repl)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"fix_ros_wheels: {changed} CMake export file(s) updated under {prefix}/share")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
