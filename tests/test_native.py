"""The laws' engine plugin (controllers/native): a checked library, no global callback.

The issue's failure modes of the compiled-on-first-use callback: a truncated library killed the
interpreter (SIGBUS in ctypes.CDLL); removing or replacing mjcb_control silently ran the envs
without their law. Each is a test here.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import envs
from controllers import Impedance2RError, native
from envs import ENV_ID, simulate
from tests.fs_helpers import cpu_dispatch_env

ROOT = Path(__file__).resolve().parents[1]

#: Loads the library from a copy (paths given) in a fresh interpreter: the error, or "loaded".
LOAD = """
import sys
from pathlib import Path
from controllers import native
native.LIBRARY, native.MANIFEST = Path(sys.argv[1]), Path(sys.argv[2])
try:
    native.library()
except native.NativeLibraryError as exc:
    print(type(exc).__name__, exc)
    sys.exit(3)
print("loaded")
"""


def _load(lib: Path, manifest: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", LOAD, str(lib), str(manifest)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


@pytest.fixture
def copy(tmp_path) -> tuple[Path, Path]:
    """A copy of the installed library and its manifest."""
    lib, manifest = tmp_path / native.LIBRARY.name, tmp_path / native.MANIFEST.name
    shutil.copy(native.LIBRARY, lib)
    shutil.copy(native.MANIFEST, manifest)
    return lib, manifest


def _assert_clear(out: subprocess.CompletedProcess, path: Path, words: str) -> None:
    assert out.returncode == 3, (out.returncode, out.stdout, out.stderr)  # not 135 (SIGBUS)
    assert out.stdout.startswith("NativeLibraryError"), out.stdout
    assert str(path) in out.stdout and words in out.stdout
    assert "pip install --force-reinstall --no-deps ." in out.stdout  # the fix


def test_the_installed_library_loads_from_a_copy(copy):
    assert _load(*copy).stdout.strip() == "loaded"


def test_a_truncated_library_is_a_clear_error_not_a_crash(copy):
    lib, manifest = copy
    lib.write_bytes(lib.read_bytes()[:4096])  # the issue's `head -c 4096`
    _assert_clear(_load(lib, manifest), lib, "truncated")


def test_a_corrupt_library_of_the_right_size_is_a_clear_error(copy):
    lib, manifest = copy
    blob = bytearray(lib.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    lib.write_bytes(bytes(blob))
    _assert_clear(_load(lib, manifest), lib, "corrupt")


def test_a_file_that_is_not_a_library_is_a_clear_error(copy):
    lib, manifest = copy
    lib.write_text("not a library")
    _assert_clear(_load(lib, manifest), lib, "not a 64-bit ELF")


def test_a_missing_library_or_manifest_is_a_clear_error(copy):
    lib, manifest = copy
    lib.unlink()
    _assert_clear(_load(lib, manifest), lib, "missing")
    shutil.copy(native.LIBRARY, lib)
    manifest.unlink()
    _assert_clear(_load(lib, manifest), manifest, "missing")


def test_a_library_built_for_another_mujoco_is_a_clear_error(copy):
    lib, manifest = copy
    data = json.loads(manifest.read_text())
    manifest.write_text(json.dumps({**data, "mujoco": "4.0.0"}))
    out = _load(lib, manifest)
    _assert_clear(out, lib, "built for MuJoCo 4.0.0")
    assert mujoco.__version__ in out.stdout


def test_a_library_older_than_its_source_is_a_clear_error(copy, monkeypatch, tmp_path):
    lib, manifest = copy
    source = tmp_path / "laws.c"
    source.write_text(native.SOURCE.read_text() + "// edited\n")
    code = LOAD.replace(
        "native.LIBRARY, native.MANIFEST =",
        f"native.SOURCE = Path({str(source)!r})\nnative.LIBRARY, native.MANIFEST =",
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(lib), str(manifest)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    _assert_clear(out, source, "has changed since")


def test_the_library_embeds_the_mujoco_version_it_was_compiled_against():
    assert native.library().impedance2r_mujoco_version() == mujoco.mj_version()
    assert json.loads(native.MANIFEST.read_text())["mujoco"] == mujoco.__version__


def test_the_library_links_libmujoco_by_soname_without_a_path():
    out = subprocess.run(["readelf", "-d", str(native.LIBRARY)], capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip("no readelf")
    needed = [line for line in out.stdout.splitlines() if "NEEDED" in line]
    assert any("[libmujoco.so." in line for line in needed), needed
    assert "RPATH" not in out.stdout and "RUNPATH" not in out.stdout


def test_the_plugin_is_inert_for_other_models_and_for_a_zero_row():
    native.library()
    motor = '<actuator><motor joint="j"/></actuator>'
    body = '<worldbody><body><joint name="j"/><geom size=".1"/></body></worldbody>'
    extension = (
        f'<extension><plugin plugin="{native.PLUGIN}"><instance name="{native.INSTANCE}"/>'
        "</plugin></extension>"
    )
    for xml in (f"<mujoco>{body}{motor}</mujoco>", f"<mujoco>{extension}{body}{motor}</mujoco>"):
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        d.ctrl[0] = 0.25
        mujoco.mj_step(m, d, nstep=10)
        assert d.ctrl[0] == 0.25  # not ours, or a row without the magic: untouched
    assert m.npluginstate == native.USERDATA_SIZE
    assert not d.plugin_state.any()


@pytest.mark.parametrize("state", ["1 2 abc", "1 nan", " ".join(["1"] * 185)])
def test_a_malformed_state_config_is_refused_naming_the_attribute(state):
    native.library()
    spec = mujoco.MjSpec()
    spec.worldbody.add_body().add_geom(size=[0.1, 0, 0])
    native.add_plugin(spec).config = {"state": state}
    with pytest.raises(ValueError, match="config 'state' must be at most 184 finite numbers"):
        spec.compile()


def test_mj_get_state_and_set_state_carry_the_law():
    """mjSTATE_INTEGRATION holds plugin_state: a saved state continues the law exactly."""
    from envs import Scenario, engine, get_task

    task = get_task("realistic@admittance")
    scenario = task.scenario
    model = engine.native_model(scenario)
    row = engine.header(model, scenario, task.law, seed=5)[None]
    engine.set_params(row, task.law, task.initial_params()[None], scenario.control_period)
    assert isinstance(scenario, Scenario)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    assert spec & mujoco.mjtState.mjSTATE_PLUGIN
    d = mujoco.MjData(model)
    mujoco.mj_resetData(model, d)
    d.qpos[:] = scenario.initial_qpos()
    mujoco.mj_forward(model, d)
    native.state(model, d)[:] = row[0]
    mujoco.mj_step(model, d, 5200)  # into the contact
    saved = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, d, saved, spec)
    mujoco.mj_step(model, d, 500)
    d2 = mujoco.MjData(model)
    mujoco.mj_setState(model, d2, saved, spec)
    assert native.state(model, d2)[native.U_MAGIC] == native.magic()
    mujoco.mj_step(model, d2, 500)
    np.testing.assert_array_equal(d2.qpos, d.qpos)
    np.testing.assert_array_equal(d2.plugin_state, d.plugin_state)


def _rewards(env: gym.Env | gym.vector.VectorEnv, steps: int = 30) -> np.ndarray:
    env.reset(seed=2)
    a = np.zeros(env.action_space.shape, np.float32)
    return np.array([env.step(a)[1] for _ in range(steps)])


def test_no_callback_is_set_and_other_callbacks_change_nothing():
    """The issue: set_mjcb_control(None) made the vector env run without its law (-63635
    instead of -24.51), and a foreign callback did the same to a single env."""
    gym.register_envs(envs)
    kwargs = {"task": "realistic", "action_mode": "offset", "frame_skip": 20}
    assert mujoco.get_mjcb_control() is None
    tr = simulate((25, 3, 0))
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    env = gym.make(ENV_ID, **kwargs)
    vec_before, env_before = _rewards(vec), _rewards(env)
    assert mujoco.get_mjcb_control() is None  # simulate, the env and the vector env set none
    mujoco.set_mjcb_control(None)
    np.testing.assert_array_equal(_rewards(vec), vec_before)
    try:
        # Another library's Python callback: both envs step on mujoco.batch, which refuses one
        # with an error naming it (the law never needs it), rather than running it silently.
        mujoco.set_mjcb_control(lambda m, d: None)
        for e in (env, vec):
            with pytest.raises(ValueError, match="mjcb_control is a Python function"):
                _rewards(e)
    finally:
        mujoco.set_mjcb_control(None)
    np.testing.assert_array_equal(_rewards(env), env_before)
    assert simulate((25, 3, 0)).f_obj == tr.f_obj
    vec.close()
    env.close()


def test_no_compiler_and_no_writable_home_are_needed(tmp_path):
    """Nothing is compiled or cached at run time: no compiler on PATH, CC failing, HOME
    read-only (the old cache's failures)."""
    code = "from envs import simulate; print(simulate((25, 3, 0)).f_obj)"
    env = {
        "PATH": str(tmp_path),  # empty: no cc, gcc, ld
        "CC": "/bin/false",
        "HOME": "/proc",  # read-only
        "MUJOCO_GL": "egl",
        "PYTHONPATH": os.environ.get("PYTHONPATH", ""),
        **cpu_dispatch_env(),
    }
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert float(out.stdout) == simulate((25, 3, 0)).f_obj


def test_no_mjcb_is_set_anywhere_in_the_project():
    offenders = []
    for package in ("envs", "controllers", "bees", "experiments", "assets", "benchmarks"):
        for path in (ROOT / package).rglob("*.py"):
            if "set_mjcb_" in path.read_text():
                offenders.append(str(path))
    assert not offenders
    assert "IMPEDANCE2R_CACHE" not in (ROOT / "controllers/native/__init__.py").read_text()


def test_the_native_error_is_the_projects():
    assert issubclass(native.NativeLibraryError, Impedance2RError)
