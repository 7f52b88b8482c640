"""The 'inverse dynamics' torque tau_ff of the paper's Fig. 2, in four documented modes.

The paper adds Eq. 6 to J^T F but never says at which state Eq. 6 is evaluated, and the answer
decides whether the gains matter. Every mode is computed by MuJoCo, never by a hand-written Eq. 6:

- ``"gravity"`` (default): g(q) at the actual state. The arm's inertia is left to the impedance,
  so tracking before contact is 20-80 mm and the gains matter, as in the paper's Fig. 9.
- ``"bias"``: c(q, qdot) + g(q) at the actual state (``qfrc_bias``).
- ``"computed_torque"``: M(q) qddot_d + c(q, qdot) + g(q) at the actual state. With an exact model
  this cancels the dynamics: tracking is ~0.02 mm whatever the gains.
- ``"desired"``: inverse dynamics along the desired joint path, open loop (``mj_inverse``).
  Warning: at the paper's gains this diverges after ~4 s: the folded arm is gravitationally
  unstable and k = 25 N/m cannot hold it.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from controllers.exceptions import UnknownNameError
from controllers.reference import Reference

FEEDFORWARD_MODES: tuple[str, ...] = ("gravity", "bias", "computed_torque", "desired")


def check_feedforward(mode: str) -> str:
    """Returns ``mode`` if it is a known feedforward mode, else raises ``UnknownNameError``."""
    if mode not in FEEDFORWARD_MODES:
        raise UnknownNameError("feedforward mode", str(mode), FEEDFORWARD_MODES)
    return mode


def mass_times(model: mujoco.MjModel, mass: np.ndarray, v: np.ndarray) -> np.ndarray:
    """M(q) v from MuJoCo's sparse lower-triangular mass matrix ``mjData.M``.

    Works on a leading batch axis too (``mass`` (..., nM), ``v`` (..., nv)); the reference
    controller and the batched fallback share it so that both sum in the same order.
    """
    out = np.zeros((*np.broadcast_shapes(mass.shape[:-1], v.shape[:-1]), model.nv))
    for i in range(model.nv):
        for adr in range(model.M_rowadr[i], model.M_rowadr[i] + model.M_rownnz[i]):
            j = model.M_colind[adr]
            out[..., i] += mass[..., adr] * v[..., j]
            if j != i:
                out[..., j] += mass[..., adr] * v[..., i]
    return out


def desired_torques(model: mujoco.MjModel, reference: Reference) -> np.ndarray:
    """Inverse dynamics along the desired joint path with contacts disabled, shape (N, nv).

    Contacts are disabled because ``mj_inverse`` at a state touching the wall would include the
    contact force in the torque. ``model`` must not use body ``gravcomp`` (it would be subtracted
    as a passive force): pass the model of ``envs.make_model`` (joint motors only).
    """
    m = _contact_free_copy(model)
    d = mujoco.MjData(m)
    out = np.empty((reference.n, m.nv))
    for k in range(reference.n):
        d.qpos[:] = reference.q[k]
        d.qvel[:] = reference.qdot[k]
        d.qacc[:] = reference.qddot[k]
        mujoco.mj_inverse(m, d)
        out[k] = d.qfrc_inverse
    return out


def _contact_free_copy(model: mujoco.MjModel) -> mujoco.MjModel:
    m = copy.copy(model)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    return m
