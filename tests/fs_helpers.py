"""Helpers of the tests that need a read-only folder or an install without the checkout."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What a wheel installs (pyproject.toml's packages): no docs/, no pyproject.toml.
PACKAGES = ("envs", "controllers", "bees", "experiments", "assets")


@contextlib.contextmanager
def read_only(folder: Path):
    """A folder no one can create files in, root included (``chattr +i``), or skip."""
    if os.geteuid() != 0:
        folder.chmod(0o555)
        try:
            yield
        finally:
            folder.chmod(0o755)
        return
    if shutil.which("chattr") is None:
        pytest.skip("root ignores permissions and chattr is not there")
    done = subprocess.run(["chattr", "+i", str(folder)], capture_output=True, check=False)
    if done.returncode != 0:
        pytest.skip(f"root ignores permissions and chattr +i failed: {done.stderr!r}")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(folder)], check=True)


def install_packages(site: Path) -> Path:
    """Copies the packages as a wheel would install them into ``site``; returns ``site``."""
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, site / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    return site


#: The bad ``--out`` cases every CLI refuses with a usage error.
BAD_OUT_CASES = ("file", "under a file", "read-only")


def bad_out(case: str, tmp_path: Path) -> tuple[Path, contextlib.AbstractContextManager]:
    """(``--out`` path, context to run the CLI in) for one of ``BAD_OUT_CASES``: a file, a
    path under a file (tmp_path/FILE), or a read-only folder (tmp_path/ro)."""
    if case == "read-only":
        folder = tmp_path / "ro"
        folder.mkdir()
        return folder, read_only(folder)
    file = tmp_path / "FILE"
    file.write_text("not a folder")
    return {"file": file, "under a file": file / "sub"}[case], contextlib.nullcontext()


def run_installed(code: str, site: Path, cwd: Path, env: dict[str, str]) -> str:
    """stdout of ``python -c code`` importing the packages from ``site`` (not the checkout)."""
    import sys

    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        env={**env, "PYTHONPATH": str(site)},
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return done.stdout


#: The environment that picks a library's CPU code path (glibc's libm, numpy's loops, OpenBLAS's
#: kernels): a subprocess given a bare environment keeps these, or it computes on another
#: emulated CPU than this process and its last bits may differ (docs/reproducibility.md).
CPU_DISPATCH_VARS = (
    "GLIBC_TUNABLES",
    "NPY_DISABLE_CPU_FEATURES",
    "OPENBLAS_CORETYPE",
    "OPENBLAS_L2_SIZE",
)


def cpu_dispatch_env() -> dict[str, str]:
    """This process's ``CPU_DISPATCH_VARS`` that are set, for a subprocess's bare environment."""
    return {k: os.environ[k] for k in CPU_DISPATCH_VARS if k in os.environ}


def sigint_as_a_terminal_sends_it() -> None:
    """``preexec_fn`` of a child that a test interrupts with SIGINT: the default disposition.

    A signal the parent ignores stays ignored across ``exec``, and Python then installs no
    KeyboardInterrupt handler. A test run started in the background by a non-interactive shell
    (``pytest ... &``) has SIGINT ignored (POSIX), so without this its children would never see
    the test's SIGINT and run to the end (seen: the masked-libm suite run so timed out here).
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
