"""An independent (plain numpy, quaternion) statement of the equations of motion, for checks."""

import numpy as np


def quat_to_R(q):
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def R_to_quat(R):
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, w >= 0 branch)."""
    w = 0.5 * np.sqrt(max(0.0, 1 + np.trace(R)))
    x = (R[2, 1] - R[1, 2]) / (4 * w)
    y = (R[0, 2] - R[2, 0]) / (4 * w)
    z = (R[1, 0] - R[0, 1]) / (4 * w)
    return np.array([w, x, y, z])


def quaternion_rhs(params, force, torque):
    """Right-hand side of docs/model.md's equations on (b, q, nu, Omega), written independently of the
    package (quaternion kinematics q' = q (0, Omega) / 2)."""
    M, J = params.M, params.J
    Dn, Do = params.D_nu, params.D_Omega
    W, B, rcb = params.weight, params.buoyancy, params.r_cb_vector

    def rhs(t, y):
        q, nu, Om = y[3:7], y[7:10], y[10:13]
        R = quat_to_R(q)
        g = R.T @ np.array([0.0, 0.0, 1.0])
        dnu = np.linalg.solve(M, np.cross(M @ nu, Om) + Dn * np.abs(nu) * nu + (W - B) * g + force)
        dOm = np.linalg.solve(
            J, np.cross(J @ Om, Om) + np.cross(M @ nu, nu) + Do * np.abs(Om) * Om - np.cross(rcb, B * g) + torque
        )
        w, x, yq, z = q
        ox, oy, oz = Om
        dq = 0.5 * np.array(
            [-x * ox - yq * oy - z * oz, w * ox + yq * oz - z * oy, w * oy + z * ox - x * oz, w * oz + x * oy - yq * ox]
        )
        return np.concatenate([R @ nu, dq, dnu, dOm])

    return rhs
