"""Builds the force-control laws (``controllers/native/laws.c``) as a MuJoCo engine plugin.

``pip install .`` and ``pip install -e .`` compile it here, at install, against the headers of
the mujoco wheel in the build environment (``[build-system].requires`` pins it to the runtime
version), so no import or first use ever invokes a compiler. The library links libmujoco by
its soname (no rpath): it resolves MuJoCo's symbols from the libmujoco that ``import mujoco``
has already loaded. Beside it goes a manifest (MuJoCo version, size and SHA-256 of the library,
SHA-256 of its sources: ``laws.c`` and ``env_step.c``, the env's per-step arithmetic) that
``controllers.native`` checks before loading the library.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

LIBRARY = "libimpedance2r_laws.so"
MANIFEST = "libimpedance2r_laws.json"
EXT_NAME = "controllers.native._laws"


def _mujoco() -> tuple[Path, Path, str]:
    """The mujoco wheel's headers, its libmujoco and version (imported at build time only)."""
    import mujoco

    root = Path(mujoco.__file__).parent
    libs = sorted(root.glob("libmujoco.so.*"))
    if not libs:
        raise RuntimeError(f"no libmujoco.so.* in {root}: install the mujoco-core wheel")
    return root / "include", libs[0], mujoco.__version__


class BuildPlugin(build_ext):
    """``build_ext`` that names the plugin library and links it without Python's flags."""

    def get_ext_filename(self, fullname: str) -> str:
        # distutils asks for the full name and for its last part alone (get_ext_fullpath)
        parts = fullname.split(".")
        if parts[-1] == EXT_NAME.rsplit(".", 1)[1]:  # a MuJoCo plugin, not a Python module
            return os.path.join(*parts[:-1], LIBRARY)
        return super().get_ext_filename(fullname)

    def get_export_symbols(self, ext: Extension) -> list[str]:
        return []  # no PyInit_: MuJoCo finds the plugin through its constructor

    def build_extension(self, ext: Extension) -> None:
        include, libmujoco, version = _mujoco()
        ext.include_dirs = [str(include)]
        # Link by soname: `-l:libmujoco.so.X` records DT_NEEDED libmujoco.so.X, no path.
        ext.extra_link_args = [f"-L{libmujoco.parent}", f"-l:{libmujoco.name}", "-lm"]
        # Python's LDSHARED carries its own -L and -rpath: link with the bare compiler instead.
        self.compiler.set_executable("linker_so", [*self.compiler.linker_so[:1], "-shared"])
        super().build_extension(ext)
        target = Path(self.get_ext_fullpath(ext.name))
        blob = target.read_bytes()
        manifest = {
            "library": LIBRARY,
            "mujoco": version,
            "size": len(blob),
            "sha256": hashlib.sha256(blob).hexdigest(),
            # of every source in order (laws.c, then env_step.c): a change to either is stale
            "source_sha256": hashlib.sha256(
                b"".join(Path(src).read_bytes() for src in ext.sources)
            ).hexdigest(),
        }
        (target.parent / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")

    def copy_extensions_to_source(self) -> None:
        """Editable installs and ``--inplace``: the manifest goes beside the library too."""
        super().copy_extensions_to_source()
        build_py = self.get_finalized_command("build_py")
        for ext in self.extensions:
            inplace, regular = self._get_inplace_equivalent(build_py, ext)
            self.copy_file(str(Path(regular).with_name(MANIFEST)), str(Path(inplace).parent))

    def get_outputs(self) -> list[str]:
        outputs = super().get_outputs()
        return [*outputs, *(str(Path(p).with_name(MANIFEST)) for p in outputs)]


setup(
    ext_modules=[
        Extension(
            EXT_NAME,
            sources=["controllers/native/laws.c", "controllers/native/env_step.c"],
            # The flags the laws were always compiled with (bit-identical numbers); no FMA
            # contraction, so the arithmetic is the C source's on any compiler.
            extra_compile_args=[
                "-std=c11",
                "-O2",
                "-ffp-contract=off",
                "-fno-fast-math",
                "-fexcess-precision=standard",
            ],
        )
    ],
    cmdclass={"build_ext": BuildPlugin},
)
