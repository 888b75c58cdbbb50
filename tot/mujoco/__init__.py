"""The MuJoCo bridge (issue 25): tot spec -> MJCF (:mod:`.export`), MJCF -> tot spec
(:mod:`.importer`), and replaying a plan in MuJoCo (:mod:`.replay`). docs/mujoco.md.

Nothing here imports ``mujoco`` at module level; :func:`require` does, with a one-line error
naming the extra (``pip install "tot[mujoco]"``) when it is missing.
"""
from __future__ import annotations

from ..errors import TotError

MISSING = 'the MuJoCo bridge needs the mujoco package: pip install "tot[mujoco]"'


def require():
    """The ``mujoco`` module, or TotError(MISSING)."""
    try:
        import mujoco
    except ImportError:
        raise TotError(MISSING) from None
    return mujoco


def available() -> bool:
    try:
        require()
    except TotError:
        return False
    return True


def dynamics(model, qpos, qvel):
    """MuJoCo's (M, qfrc_bias, ten_J) of an MjModel at (qpos, qvel): mj_fullM of the mass
    matrix, C(q, qdot) qdot + g, and the tendon Jacobian dL/dqpos (ntendon x nv)."""
    import numpy as np

    mujoco = require()
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # mujoco >= 4
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)
    ten_J = np.zeros((model.ntendon, model.nv))
    if data.ten_J.size == ten_J.size:  # dense (mujoco < 4)
        ten_J[:] = np.asarray(data.ten_J).reshape(ten_J.shape)
    elif model.ntendon:  # mujoco >= 4: sparse, its structure in the model
        mujoco.mju_sparse2dense(ten_J, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr, model.ten_J_colind)
    return M, np.array(data.qfrc_bias), ten_J
