"""The build of the snow contact's MuJoCo engine plugin (``snowcontact/plugin/wong.c``).

Compiled with the system C compiler against the headers of the MuJoCo the build environment holds (the
build requirement, pinned to the runtime's minor version in ``pyproject.toml``) and linked to its library by
soname, as MuJoCo's own plugins are. Everything else of the build is in ``pyproject.toml``.
"""

import glob
import importlib.util
import os
import shutil

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

# Found, not imported: `import mujoco` runs the `mujoco.plugins` entry points, ours among them where snowcontact
# is installed already, which would load the very library this build is about to overwrite.
MUJOCO_DIR = importlib.util.find_spec("mujoco").submodule_search_locations[0]
PLUGIN = "snowcontact.libsnowcontact_wong"


class BuildPlugin(build_ext):
    """The plugin (a plain shared library, no Python module), with a one-line error without a C compiler."""

    def build_extension(self, ext) -> None:
        if not any(shutil.which(name) for name in (os.environ.get("CC", "cc").split()[0], "gcc", "clang")):
            raise SystemExit(
                "snowcontact: building its MuJoCo plugin needs a C compiler: install gcc or clang "
                "(Debian/Ubuntu: apt install gcc; macOS: xcode-select --install)"
            )
        super().build_extension(ext)


def _mujoco_library() -> str:
    found = sorted(glob.glob(os.path.join(MUJOCO_DIR, "libmujoco.so.*")))
    if not found:
        raise SystemExit(f"snowcontact: MuJoCo's library (libmujoco.so.*) is not in {MUJOCO_DIR}")
    return os.path.basename(found[0])


# -O3 and no errno from libm (sqrt inline): 9 % fewer instructions a default half-car step than -O2, whose bits
# it matched (GCC 12). No fused multiply-adds and no fast-math reordering, whatever CFLAGS say (these come after
# them; -fno-fast-math first, as it turns libm's errno back on): numpy rounds every operation as written, and the
# tests hold the plugin to its Python reference.
COMPILE_ARGS = ["-O3", "-std=c11", "-fno-fast-math", "-fno-math-errno", "-ffp-contract=off", "-fvisibility=default"]

setup(
    ext_modules=[
        Extension(
            PLUGIN,
            sources=["snowcontact/plugin/wong.c", "snowcontact/plugin/config.c"],
            depends=["snowcontact/plugin/wong.h"],
            include_dirs=[os.path.join(MUJOCO_DIR, "include")],
            extra_compile_args=COMPILE_ARGS,
            extra_link_args=[f"-L{MUJOCO_DIR}", f"-l:{_mujoco_library()}", "-lm"],
        )
    ],
    cmdclass={"build_ext": BuildPlugin},
)
