"""Rotations of the exact platform model: quaternions (w, x, y, z; Hamilton product) and the
z-y-x angles used for output (alpha_z about up, then alpha_y, then alpha_x), NumPy, vectorised.

R maps platform to reference-trihedron coordinates; R = Rz(alpha_z) Ry(alpha_y) Rx(alpha_x), so
for small angles R = I + [alpha x] with alpha = (alpha_x, alpha_y, alpha_z) the platform angles of
docs/model.md.
"""
from __future__ import annotations

import numpy as np


def quat_mul(a, b):
    """Hamilton product a b of quaternions (..., 4)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + bw * ax + ay * bz - az * by,
                     aw * by + bw * ay + az * bx - ax * bz,
                     aw * bz + bw * az + ax * by - ay * bx], -1)


def quat_axis(axis: int, angle):
    """The quaternion of a rotation by ``angle`` [rad] about coordinate axis 0, 1 or 2."""
    angle = np.asarray(angle, dtype=float)
    q = np.zeros(angle.shape + (4,))
    q[..., 0] = np.cos(0.5 * angle)
    q[..., 1 + axis] = np.sin(0.5 * angle)
    return q


def quat_from_zyx(ax, ay, az):
    """q = qz(alpha_z) qy(alpha_y) qx(alpha_x)."""
    return quat_mul(quat_mul(quat_axis(2, az), quat_axis(1, ay)), quat_axis(0, ax))


def quat_to_matrix(q):
    """Rotation matrix (..., 3, 3) of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = np.moveaxis(q, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def euler_zyx(R):
    """alpha_x, alpha_y, alpha_z [rad] of R = Rz(alpha_z) Ry(alpha_y) Rx(alpha_x) (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    return (np.arctan2(R[..., 2, 1], R[..., 2, 2]), -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0)),
            np.arctan2(R[..., 1, 0], R[..., 0, 0]))


def matrix_zyx(ax, ay, az):
    """R = Rz(az) Ry(ay) Rx(ax) (broadcast, (..., 3, 3)), from the elementary matrices."""
    ax, ay, az = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (ax, ay, az)))
    one, zero = np.ones(ax.shape), np.zeros(ax.shape)

    def m(rows):
        return np.stack([np.stack(r, -1) for r in rows], -2)

    c, s = np.cos(ax), np.sin(ax)
    rx = m([[one, zero, zero], [zero, c, -s], [zero, s, c]])
    c, s = np.cos(ay), np.sin(ay)
    ry = m([[c, zero, s], [zero, one, zero], [-s, zero, c]])
    c, s = np.cos(az), np.sin(az)
    rz = m([[c, -s, zero], [s, c, zero], [zero, zero, one]])
    return rz @ ry @ rx
