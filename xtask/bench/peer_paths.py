"""Print where the `pin`, `cmeel-eigen` and `mujoco` wheels put their C/C++ headers and
libraries, for `cargo xtask bench` to compile its peer benchmarks against.

Output: one JSON object on stdout with
  pinocchio_prefix   the cmeel prefix (include/, lib/ of Pinocchio, Boost, urdfdom, Eigen),
  pinocchio_defines  the compile definitions Pinocchio's CMake targets carry,
  mujoco_include     the directory holding mujoco/mujoco.h,
  mujoco_lib         the directory holding libmujoco.so*, and its file name,
  versions           of the wheels.
Exits non-zero with a message naming what is missing.
"""

import glob
import importlib.metadata
import json
import os
import re
import sys
import sysconfig


def fail(message):
    print(f"peer_paths.py: {message}", file=sys.stderr)
    sys.exit(1)


def pinocchio_defines(prefix):
    """INTERFACE_COMPILE_DEFINITIONS of the headers and URDF-parser targets, without the
    explicit-instantiation switch (the caller chooses) and generator expressions."""
    targets = os.path.join(prefix, "lib", "cmake", "pinocchio", "pinocchioTargets.cmake")
    try:
        text = open(targets, encoding="utf-8").read()
    except OSError as e:
        fail(f"cannot read {targets}: {e}")
    defines = []
    for target in ("pinocchio_headers", "pinocchio_parsers"):
        block = re.search(
            r"set_target_properties\(pinocchio::" + target + r" PROPERTIES(.*?)\n\)", text, re.S
        )
        if not block:
            fail(f"{targets}: no target pinocchio::{target}")
        found = re.search(r'INTERFACE_COMPILE_DEFINITIONS "([^"]*)"', block.group(1))
        if found:
            for d in found.group(1).split(";"):
                if d and "$<" not in d and d not in defines and d != "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION":
                    defines.append(d)
    return defines


def main():
    site = sysconfig.get_paths()["purelib"]
    prefix = os.path.join(site, "cmeel.prefix")
    if not os.path.isfile(os.path.join(prefix, "include", "pinocchio", "config.hpp")):
        fail(f"no Pinocchio headers under {prefix} (is the `pin` wheel installed?)")
    if not os.path.isdir(os.path.join(prefix, "include", "eigen3")):
        fail(f"no Eigen headers under {prefix}/include/eigen3 (is `cmeel-eigen` installed?)")
    mujoco_dirs = [os.path.join(site, "mujoco")]
    include = next(
        (os.path.join(d, "include") for d in mujoco_dirs
         if os.path.isfile(os.path.join(d, "include", "mujoco", "mujoco.h"))),
        None,
    )
    if include is None:
        fail(f"no mujoco/mujoco.h under {site}/mujoco/include (is the `mujoco` wheel installed?)")
    libs = sorted(glob.glob(os.path.join(site, "mujoco", "libmujoco.so*")))
    if not libs:
        fail(f"no libmujoco.so* in {site}/mujoco")
    versions = {}
    for wheel in ("pin", "mujoco", "cmeel-eigen"):
        try:
            versions[wheel] = importlib.metadata.version(wheel)
        except importlib.metadata.PackageNotFoundError:
            versions[wheel] = "unknown"
    print(json.dumps({
        "pinocchio_prefix": prefix,
        "pinocchio_defines": pinocchio_defines(prefix),
        "mujoco_include": include,
        "mujoco_lib": os.path.dirname(libs[0]),
        "mujoco_lib_file": os.path.basename(libs[0]),
        "versions": versions,
    }))


if __name__ == "__main__":
    main()
