"""The force-control laws as a MuJoCo engine plugin (``laws.c`` beside this file).

``pip install`` compiles ``laws.c`` (``setup.py``) into ``libimpedance2r_laws.so`` here, with a
manifest of the MuJoCo version it was built against, its size and SHA-256 and the SHA-256 of
``laws.c``. ``library()`` checks them before loading it (a stale or corrupt file, or a
``laws.c`` edited since, raises ``NativeLibraryError`` naming the file and the fix, never a
crash); loading registers the plugin ``impedance2r.laws`` with MuJoCo. Nothing
here ever runs a compiler, and no ``mjcb_*`` callback is set.

A model runs the laws with one instance of the plugin (``add_plugin``); each simulation keeps its
law's row (header, parameters per phase, state; the offsets below) in its ``plugin_state``
(``state_slice``), so ``mujoco.batch``, ``mj_getState`` and ``mjSTATE_INTEGRATION`` carry it. A
row without the magic number in ``U_MAGIC`` is inert; a reset writes the instance's config
``state`` (none: zeros), so a model exported with its row runs its law wherever the plugin is
loaded (``mujoco.mj_loadPluginLibrary(library_path())``).
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import threading
from pathlib import Path

import mujoco
import numpy as np

from controllers.exceptions import Impedance2RError
from controllers.validation import check_seed

SOURCE = Path(__file__).with_name("laws.c")
#: The env's per-step arithmetic (``envs.core``), compiled into the same library.
ENV_SOURCE = Path(__file__).with_name("env_step.c")
#: The plugin library ``setup.py`` builds at install, and its manifest.
LIBRARY = Path(__file__).with_name("libimpedance2r_laws.so")
MANIFEST = LIBRARY.with_suffix(".json")
#: The plugin's registered name, and the name of its instance in the models of this project.
PLUGIN = "impedance2r.laws"
INSTANCE = "impedance2r_law"
#: The fix for every problem with the library.
REBUILD = "pip install --force-reinstall --no-deps . (or -e .) from the project's checkout"

# Header offsets of a simulation's row (must match laws.c; the sizes are checked at load).
U_MAGIC, U_LAW, U_NPARAM, U_NPHASE, U_DEC, U_LAST, U_SEED, U_MEASURED = range(8)
U_QUANTUM, U_VALPHA, U_TNOISE = 8, 9, 10
U_FT_NOISE, U_FT_BIAS, U_FT_ALPHA, U_FT_LAT, U_FT_RANGE = 11, 12, 13, 14, 15
U_L1, U_L2, U_M1, U_M2, U_G, U_NX, U_NY, U_T1, U_T2 = range(16, 25)
U_FADR, U_REFADR, U_NREF, U_CTRL0, U_CTRL1 = 25, 26, 27, 28, 29
U_MODE, U_OFFX, U_OFFY, U_EXTRA0, U_EXTRA1, U_PAYLOAD_MODEL, U_FF = 30, 31, 32, 33, 34, 35, 36
#: The seed's high 32 bits (U_SEED holds the low 32): two exact doubles carry all 64 bits.
U_SEED_HI = 37
#: An env's frame_skip: the plugin computes the tip's kinematics after each frame (S_KIN).
U_FRAME = 38
# State offsets.
S_TAU0, S_TAU1, S_QPREV0, S_QPREV1, S_HAVEPREV, S_V0, S_V1 = range(40, 47)
S_INT0, S_INT1, S_FINT, S_FFILT, S_FMEAS, S_XC, S_VC, S_FTHEAD, S_STEP, S_FTRUE = range(47, 57)
S_G0, S_G1, S_TN0, S_TN1, S_QHAT0, S_QHAT1 = range(57, 63)
#: The physics step whose kinematics the plugin computed last (``laws.c``'s laws_advance).
S_KIN = 63
S_FTBUF = 64
#: The state block: everything from S_TAU0 up to the parameters (zeroed on reset).
STATE = slice(S_TAU0, 128)
#: Modes of U_MODE: the law; the law with a shifted x_d (the env's offset mode); no law.
MODE_LAW, MODE_OFFSET, MODE_TORQUE = 0, 1, 2

_lock = threading.Lock()
_lib: ctypes.CDLL | None = None


class NativeLibraryError(Impedance2RError):
    """The compiled laws are missing, corrupt, or built for another MuJoCo: reinstall."""


def _fail(problem: str) -> NativeLibraryError:
    return NativeLibraryError(f"{problem}; rebuild it: {REBUILD}")


def _check_elf(blob: bytes) -> None:
    """Raises unless ``blob`` is a whole 64-bit little-endian ELF (segments inside the file).

    A truncated library passes ``dlopen`` and faults on first touch (SIGBUS), so its size is
    checked against every loadable segment before anything maps it.
    """
    if len(blob) < 64 or blob[:4] != b"\x7fELF" or blob[4] != 2 or blob[5] != 1:
        raise _fail(f"{LIBRARY} is not a 64-bit ELF shared library")
    phoff = int.from_bytes(blob[32:40], "little")
    shoff = int.from_bytes(blob[40:48], "little")
    phentsize, phnum = (int.from_bytes(blob[i : i + 2], "little") for i in (54, 56))
    shentsize, shnum = (int.from_bytes(blob[i : i + 2], "little") for i in (58, 60))
    if phoff + phentsize * phnum > len(blob) or shoff + shentsize * shnum > len(blob):
        raise _fail(f"{LIBRARY} is truncated ({len(blob)} bytes)")
    for k in range(phnum):
        ph = blob[phoff + k * phentsize : phoff + (k + 1) * phentsize]
        offset, filesz = (int.from_bytes(ph[i : i + 8], "little") for i in (8, 32))
        if offset + filesz > len(blob):
            raise _fail(f"{LIBRARY} is truncated ({len(blob)} bytes)")


def _check_file() -> None:
    """The library exists, matches its manifest and was built for the MuJoCo imported."""
    if not LIBRARY.is_file() or not MANIFEST.is_file():
        missing = LIBRARY if not LIBRARY.is_file() else MANIFEST
        raise _fail(f"{missing} is missing (the laws are compiled when the package is installed)")
    try:
        manifest = json.loads(MANIFEST.read_text())
        built, size, digest = manifest["mujoco"], int(manifest["size"]), str(manifest["sha256"])
    except (ValueError, KeyError, TypeError) as exc:
        raise _fail(f"{MANIFEST} is unreadable ({exc})") from None
    if built != mujoco.__version__:
        raise _fail(
            f"{LIBRARY} was built for MuJoCo {built}, but MuJoCo {mujoco.__version__} is imported"
        )
    blob = LIBRARY.read_bytes()
    _check_elf(blob)
    if len(blob) != size or hashlib.sha256(blob).hexdigest() != digest:
        raise _fail(f"{LIBRARY} does not match {MANIFEST.name} (size or SHA-256): it is corrupt")
    source = manifest.get("source_sha256")
    sources = (SOURCE, ENV_SOURCE)
    if all(p.is_file() for p in sources):
        digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()
        if source != digest:
            raise _fail(f"{SOURCE} or {ENV_SOURCE} has changed since {LIBRARY} was built from it")


def library() -> ctypes.CDLL:
    """The plugin library, checked and loaded once (which registers ``impedance2r.laws``).

    Raises:
        NativeLibraryError: the library is missing, corrupt or built for another MuJoCo (the
            message names the file and the command that rebuilds it).
    """
    global _lib
    with _lock:
        if _lib is None:
            _check_file()
            try:
                lib = ctypes.CDLL(str(LIBRARY))
            except OSError as exc:
                raise _fail(f"{LIBRARY} does not load ({exc})") from None
            lib.impedance2r_layout.restype = ctypes.c_int
            lib.impedance2r_layout.argtypes = [ctypes.c_int]
            lib.impedance2r_magic.restype = ctypes.c_double
            lib.impedance2r_normal.restype = ctypes.c_double
            lib.impedance2r_normal.argtypes = [ctypes.c_uint64, ctypes.c_double, ctypes.c_int]
            for name in ("sin", "cos", "log"):
                fn = getattr(lib, f"impedance2r_{name}")
                fn.restype, fn.argtypes = ctypes.c_double, [ctypes.c_double]
            _declare_env_step(lib)
            lib.impedance2r_mujoco_version.restype = ctypes.c_int
            lib.impedance2r_plugin_name.restype = ctypes.c_char_p
            if lib.impedance2r_plugin_name().decode() != PLUGIN:
                raise _fail(f"{LIBRARY} registers {lib.impedance2r_plugin_name()!r}, not {PLUGIN}")
            if lib.impedance2r_mujoco_version() != mujoco.mj_version():
                raise _fail(
                    f"{LIBRARY} was compiled against MuJoCo {lib.impedance2r_mujoco_version()}'s "
                    f"headers, but MuJoCo {mujoco.mj_version()} is loaded"
                )
            layout = [lib.impedance2r_layout(j) for j in range(5)]
            if layout != [USERDATA_SIZE, P_BASE, NPARAM_MAX, FTBUF_LEN, REF_COLS]:
                raise _fail(f"{LIBRARY} and {SOURCE.parent} disagree on the state layout")
            _lib = lib
        return _lib


class EnvLayout(ctypes.Structure):
    """``env_layout`` of ``env_step.c``, field for field: what ``envs.core.EnvCore``'s arrays
    are and where (pointers as integers, strides in doubles)."""

    _fields_ = [
        *(
            (name, ctypes.c_int64)
            for name in (
                "nmax", "fs", "nsd", "c_col", "p_col", "nq", "nv", "check_every",
                "episode_window", "has_limit", "terminate_on_limit", "site", "root", "nchain",
            )
        ),
        ("chain", ctypes.c_int64 * 8),
        ("s_fmeas", ctypes.c_int64),
        ("s_int0", ctypes.c_int64),
        ("s_kin", ctypes.c_int64),
        ("nwarn", ctypes.c_int64),
        ("warn_mask", ctypes.c_int64),
        *((name, ctypes.c_double) for name in ("dt", "max_speed", "force_limit", "limit_scale")),
        *(
            (name, ctypes.c_void_p)
            for name in (
                "step", "n_steps", "contact", "ref_row", "phase_steps",
                "fs_value", "alpha", "weight", "fn_last", "fn_sensor_last", "tip", "jac",
                "ideal", "found_last", "pos_pending", "ref", "obs_ref", "rec_fn", "rec_x",
                "rec_contact",
                "time", "qpos", "qvel", "law", "site_xpos", "subtree_com", "cdof",
            )
        ),
        *(
            (name, ctypes.c_int64)
            for name in (
                "time_s", "qpos_s", "qvel_s", "law_s", "site_xpos_s", "subtree_com_s", "cdof_s",
                "nenv",
            )
        ),
        ("warning", ctypes.c_void_p),
        *((name, ctypes.c_int64) for name in ("act_mode", "act_dim", "act_col")),
        ("act_scale", ctypes.c_double),
        ("act_lo", ctypes.c_void_p),
        ("act_span", ctypes.c_void_p),
    ]  # fmt: skip


def _declare_env_step(lib: ctypes.CDLL) -> None:
    """The signatures of ``env_step.c``'s functions (pointers passed as integers)."""
    layout = ctypes.POINTER(EnvLayout)
    ptr, i64 = ctypes.c_void_p, ctypes.c_int64
    lib.impedance2r_env_frame.restype = None
    lib.impedance2r_env_frame.argtypes = [layout, i64, *(ptr,) * 7]
    lib.impedance2r_env_act.restype = None
    lib.impedance2r_env_act.argtypes = [layout, i64, ptr, ptr]
    lib.impedance2r_env_info.restype = None
    lib.impedance2r_env_info.argtypes = [layout, i64, *(ptr,) * 3]
    lib.impedance2r_env_kinematics.restype = None
    lib.impedance2r_env_kinematics.argtypes = [layout, i64, ptr]
    lib.impedance2r_env_observe.restype = None
    lib.impedance2r_env_observe.argtypes = [layout, ptr]
    lib.impedance2r_env_warn_save.restype = None
    lib.impedance2r_env_warn_save.argtypes = [layout, i64, ptr, ptr, ptr]
    lib.impedance2r_env_warn_changed.restype = i64
    lib.impedance2r_env_warn_changed.argtypes = [layout, i64, ptr, ptr]
    lib.impedance2r_quiet_enter.restype = lib.impedance2r_quiet_exit.restype = None
    lib.impedance2r_quiet_enter.argtypes = lib.impedance2r_quiet_exit.argtypes = []


def library_path() -> Path:
    """The checked plugin library, for ``mujoco.mj_loadPluginLibrary`` in another process."""
    library()
    return LIBRARY


def add_plugin(spec: mujoco.MjSpec, state: np.ndarray | None = None) -> mujoco.MjsPlugin:
    """Adds the laws' plugin instance to ``spec`` (after loading the library).

    Args:
        spec: the model's spec.
        state: the row every reset writes (exported models: header and parameters); None:
            zeros, the law inert until the caller writes the row.
    """
    library()
    spec.activate_plugin(PLUGIN)  # what <extension><plugin plugin=...> does in MJCF
    plugin = spec.add_plugin(name=INSTANCE, plugin_name=PLUGIN)
    if state is not None:
        plugin.config = {"state": " ".join(repr(float(v)) for v in np.asarray(state))}
    return plugin


def state_slice(model: mujoco.MjModel) -> slice:
    """The law's row in ``plugin_state`` (of an ``MjData``, or the columns of a batch's)."""
    instance = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, INSTANCE)
    if instance < 0:
        raise NativeLibraryError(
            f"the model has no plugin instance {INSTANCE!r} (build it with envs.engine's "
            "make_native_spec, or controllers.native.add_plugin)"
        )
    start = int(model.plugin_stateadr[instance])
    return slice(start, start + USERDATA_SIZE)


def state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The law's row of ``data`` (a view: writes are the simulation's next law state)."""
    return data.plugin_state[state_slice(model)]


#: Constants fixed by laws.c (checked against the library when it loads).
P_BASE = 128
NPARAM_MAX = 16
NPHASE_MAX = 3
FTBUF_LEN = 64
S_PY = P_BASE + NPARAM_MAX * NPHASE_MAX
#: The length of a law's row (the plugin's nstate; the name is from when it was userdata).
USERDATA_SIZE = S_PY + 8
REF_COLS = 9
#: tau_ff of U_FF, by ``controllers.FEEDFORWARD_MODES`` name.
FEEDFORWARD_IDS = {"gravity": 0, "bias": 1, "computed_torque": 2, "desired": 3}


def magic() -> float:
    """The marker in a row's ``U_MAGIC`` that makes the plugin act on a simulation."""
    return float(library().impedance2r_magic())


def seed_words(seed: int) -> tuple[float, float]:
    """A seed in [0, 2**64) as the (U_SEED, U_SEED_HI) pair of exact doubles: low, high 32 bits.

    A seed below 2**32 is (seed, 0.0), so every seed below 2**53 keeps the noise it had when the
    header held it as one double.

    Raises:
        InvalidParameterError: naming ``seed`` and the range.
    """
    s = check_seed(seed, required=True)
    return float(s & 0xFFFFFFFF), float(s >> 32)


def set_seed(rows: np.ndarray, seeds: object) -> None:
    """Writes seeds (one, or one per row) into userdata rows (nsim, size), all 64 bits."""
    s = np.asarray(seeds, dtype=np.uint64)
    rows[:, U_SEED] = s & np.uint64(0xFFFFFFFF)
    rows[:, U_SEED_HI] = s >> np.uint64(32)


def normal(seed: int, period: int, channel: int) -> float:
    """The plugin's standard normal for (seed, control period, channel): 0, 1 torque, 2 force.

    Raises:
        InvalidParameterError: for a seed outside [0, 2**64).
    """
    s = check_seed(seed, required=True)
    return float(library().impedance2r_normal(s, float(period), int(channel)))


def det_math(name: str, x: float) -> float:
    """The laws' own ``sin``, ``cos`` or ``log`` of ``x`` (libm-free: the same bits on any CPU)."""
    if name not in ("sin", "cos", "log"):
        raise ValueError(f"det_math: name must be 'sin', 'cos' or 'log', got {name!r}")
    return float(getattr(library(), f"impedance2r_{name}")(float(x)))
