"""`pip install .` (not editable) ships every data file the code opens: the wheel, built here."""

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import assets
from experiments.rl import train as train_rl

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())


def _data_files() -> list[Path]:
    """Every file of the packages that is not Python source (what the code reads at run time)."""
    files = []
    for package in CONFIG["tool"]["setuptools"]["packages"]:
        for path in sorted((ROOT / package).rglob("*")):
            if (
                path.is_file()
                and path.suffix not in (".py", ".pyc")
                and "__pycache__" not in str(path)
            ):
                files.append(path.relative_to(ROOT))
    return files


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> set[str]:
    """The file names inside the wheel ``pip wheel`` builds from a copy of the sources."""
    pytest.importorskip("setuptools", minversion="77")  # the build backend, no isolation
    src = tmp_path_factory.mktemp("src")
    packages = {p.split(".")[0] for p in CONFIG["tool"]["setuptools"]["packages"]}
    for name in ("pyproject.toml", "README.md", *sorted(packages)):
        path = ROOT / name
        if path.is_dir():
            subprocess.run(["cp", "-r", str(path), str(src)], check=True)
        else:
            (src / name).write_bytes(path.read_bytes())
    out = src / "dist"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            ".",
            "-w",
            str(out),
        ],
        cwd=src,
        check=True,
        capture_output=True,
    )
    (whl,) = out.glob("impedance2r-*.whl")
    with zipfile.ZipFile(whl) as z:
        return set(z.namelist())


def test_the_wheel_holds_every_data_file_of_the_packages(wheel):
    data = _data_files()
    assert len(data) >= 3  # the MJCF and the two hyperparameter files at least
    missing = [str(p) for p in data if p.as_posix() not in wheel]
    assert not missing, (
        f"not in the wheel (declare them in [tool.setuptools.package-data]): {missing}"
    )


def test_the_files_the_code_opens_are_in_the_wheel(wheel):
    opened = [assets.ARM_XML, *(train_rl.HYPERPARAMS_DIR / f"{a}.yml" for a in train_rl.ALGOS)]
    for path in opened:
        assert path.is_file(), path
        assert path.relative_to(ROOT).as_posix() in wheel, path


def test_the_wheel_holds_every_module(wheel):
    for package in CONFIG["tool"]["setuptools"]["packages"]:
        for path in (ROOT / package).rglob("*.py"):
            assert path.relative_to(ROOT).as_posix() in wheel, path
