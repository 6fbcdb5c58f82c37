"""The authors' per-tick maths, replicated operation by operation (benchmark support).

Facts from WUR-ABE/DualLQR ``traj_executor_reactive.py`` and the pbdlib fork it imports
(WUR-ABE/lfd-apple-pear); the code is this project's. Used by bench_authors_tick.py,
which checks it against the library before timing it.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from drake_duallqr.poses import matrix_to_rpy, rpy_to_matrix
from drake_duallqr.protocol import CONTROL_RATE_HZ

DT = 1.0 / CONTROL_RATE_HZ
RHO = 0.0
A_SYS, B_SYS = np.eye(6), DT * np.eye(6)
R_CTRL = 10.0**RHO * np.eye(6)
TOOL_QUAT = (0.0, 0.0, 0.707, -0.707)  # their tool_ik_transform, (w, x, y, z)


def quat2mat(q):
    """Rotation matrix of a quaternion (w, x, y, z), normalised as transforms3d does."""
    w, x, y, z = q
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n
    X, Y, Z = x * s, y * s, z * s
    wX, wY, wZ, xX, xY, xZ, yY, yZ, zZ = w * X, w * Y, w * Z, x * X, x * Y, x * Z, y * Y, y * Z, z * Z
    return np.array(
        [[1.0 - (yY + zZ), xY - wZ, xZ + wY], [xY + wZ, 1.0 - (xX + zZ), yZ - wX], [xZ - wY, yZ + wX, 1.0 - (xX + yY)]]
    )


def tf_pose_array(tf):
    """Their tf_pose_array_getter: translation + quaternion -> [x, y, z, roll, pitch, yaw]
    (transforms3d's quat2euler is quat2mat then the sxyz angles, as here)."""
    p, q = tf
    return np.asarray((p[0], p[1], p[2], *matrix_to_rpy(quat2mat(q)).tolist()))


def tf_to_matrix(tf):
    m = np.eye(4)
    m[0:3, 0:3] = quat2mat(tf[1])
    m[0:3, 3] = tf[0]
    return m


def array_to_matrix(x, tf_frame):
    """Their array_to_matrix(..., tool_ik_transform=True): the goal matrix sent to IK."""
    m_frame = tf_to_matrix(tf_frame)
    m_x = np.eye(4)
    m_x[0:3, 0:3] = rpy_to_matrix(x[3:6])
    m_x[0:3, 3] = x[0:3]
    tool = np.eye(4)
    tool[0:3, 0:3] = quat2mat(TOOL_QUAT)
    return np.dot(np.dot(m_frame, m_x), np.linalg.inv(tool))


def transform_control(u, tf):
    R = quat2mat(tf[1])
    return np.vstack((np.dot(R, u[0:3].reshape((3, 1))), np.dot(R, u[3:6].reshape((3, 1))))).flatten()


def _rot4(angle, axis):
    """Their 4x4 Rx, Ry or Rz (axis 0, 1, 2)."""
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    i, j = ((1, 2), (2, 0), (0, 1))[axis]
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def inv_for_lintrans7(pose):
    """Their 7-D (A, b): inv of Rz Ry Rx (4x4) in the position block, b = [0, pose]."""
    rot = np.dot(_rot4(pose[5], 2), np.dot(_rot4(pose[4], 1), _rot4(pose[3], 0)))
    A = np.identity(7)
    A[1:4, 1:4] = np.linalg.inv(rot)[0:3, 0:3]
    b = np.zeros(7)
    b[1:7] = pose
    return A, b


def marginal_lintrans(priors, mu, sigma, dims, A, b):
    """pbdlib's marginal_array(dims).lintrans(A, b): the precision is recomputed."""
    m, s = mu[:, dims], sigma[:, dims[:, None], dims]
    lmbda = np.linalg.inv(s)
    return np.einsum("ij,aj->ai", A, m) + b, np.einsum("aij,kj->aik", np.einsum("ij,ajk->aik", A, lmbda), A)


def product(mu1, lmbda1, mu2, lmbda2):
    """pbdlib's GMM * GMM (component by component): mean and covariance."""
    eta = np.einsum("aij,aj->ai", lmbda1, mu1) + np.einsum("aij,aj->ai", lmbda2, mu2)
    sigma = np.linalg.inv(lmbda1 + lmbda2)
    return np.einsum("aij,aj->ai", sigma, eta), sigma


def condition(priors, mu, sigma, t):
    """pbdlib's condition(t[:, None], dim_in=slice(0, 1), dim_out=slice(0, 7)) with its
    per-state loops, the 1x1 inversions and moment matching."""
    K = len(priors)
    h = np.zeros((K, t.size))
    for i in range(K):
        dx = mu[i, 0:1] - t[:, None]
        lam = np.linalg.inv(sigma[i, 0:1, 0:1])
        h[i] = -0.5 * np.einsum("...j,...j", dx, np.einsum("...jk,...j->...k", lam, dx)) - 0.5 * (
            np.log(2 * np.pi) + np.linalg.slogdet(sigma[i, 0:1, 0:1])[1]
        )
    h += np.log(priors)[:, None]
    h = np.exp(h).T
    h /= np.sum(h, axis=1, keepdims=True) + np.finfo(np.float64).tiny
    mu_est, sigma_est = [], []
    for i in range(K):
        inv_in = np.linalg.inv(sigma[i, 0:1, 0:1])
        out_in = sigma[i, 0:1, 0:7].T.dot(inv_in)
        mu_est.append(mu[i, 0:7] + np.einsum("ij,aj->ai", out_in, t[:, None] - mu[i, 0:1]))
        sigma_est.append(sigma[i, 0:7, 0:7] - out_in.dot(sigma[i, 0:1, 0:7]))
    mu_est, sigma_est = np.asarray(mu_est), np.asarray(sigma_est)
    m = np.einsum("ak,kai->ai", h, mu_est)
    d = mu_est - m[None]
    return m, np.einsum("ak,kij->aij", h, sigma_est) + np.einsum("ak,akij->aij", h, np.einsum("kai,kaj->akij", d, d))


def time_index(t_s, horizon):
    """Their time index: int(fraction * (horizon - 2)), clipped to horizon - 2."""
    k = int((t_s / (horizon / CONTROL_RATE_HZ)) * (horizon - 2))
    return horizon - 2 if k > horizon - 2 else k


DIM1, DIM2 = np.array([0, 1, 2, 3, 4, 5, 6]), np.array([0, 7, 8, 9, 10, 11, 12])


def inf_product(model, pose_n, initial_pose=(0.0,) * 6):
    """Both marginals moved by their inv_for_lintrans and multiplied: mean, covariance."""
    A0, b0 = inv_for_lintrans7(initial_pose)
    An, bn = inv_for_lintrans7(pose_n)
    m1, l1 = marginal_lintrans(model.priors, model.means, model.covariances, DIM1, A0, b0)
    m2, l2 = marginal_lintrans(model.priors, model.means, model.covariances, DIM2, An, bn)
    return product(m1, l1, m2, l2)


def inf_gain(mu_t, sigma_t, pose_i):
    """Q = inv(Sigma_t), scipy's DARE, L = inv(B'PB + R) B'PA, u = L (mu_t - x)."""
    Q = np.linalg.inv(sigma_t)
    P = scipy.linalg.solve_discrete_are(A_SYS, B_SYS, Q, R_CTRL)
    L = np.linalg.inv(B_SYS.T @ P @ B_SYS + R_CTRL) @ B_SYS.T @ P @ A_SYS
    return L @ (mu_t - pose_i)


def inf_tick(model, initial_pose, time_axis, t_s, tf_SE, tf_ST, tf_MS, tf_WS, log):
    """One InfLQR tick. Returns (goal matrix, u, (mu_t, sigma_t))."""
    k = time_index(t_s, time_axis.size)
    pose_i = tf_pose_array(tf_SE)
    pose_n = tf_pose_array(tf_ST)
    mp, sp = inf_product(model, pose_n, initial_pose)
    mu, sigma = condition(model.priors, mp, sp, time_axis)
    mu_x, sigma_x = mu[:, 1:], sigma[:, 1:, 1:]
    log.append([mu_x[k], sigma_x[k]])
    u = inf_gain(mu_x[k], sigma_x[k], pose_i)
    transform_control(u, tf_MS)
    goal = np.append(A_SYS.dot(pose_i) + B_SYS.dot(u), t_s)
    return array_to_matrix(goal[:-1], tf_WS), u, (mu_x[k], sigma_x[k])


def dual_tick(lqr, t_s, tf_ME, tf_SE, tf_MS, tf_WM):
    """One DualLQR tick. ``lqr`` holds their arrays: K, Kv, v, sigma per frame."""
    K_S, Kv_S, v_S, sig_S, K_M, Kv_M, v_M, sig_M = lqr
    k = time_index(t_s, len(sig_S))
    pose_i = tf_pose_array(tf_ME)
    pose_i_start = tf_pose_array(tf_SE)
    u_start = -K_S[k].dot(pose_i_start) + Kv_S[k].dot(v_S[k + 1])
    u_end = -K_M[k].dot(pose_i) + Kv_M[k].dot(v_M[k + 1])
    u_start_M = transform_control(u_start, tf_MS)
    lam_S, lam_M = np.linalg.inv(sig_S[k]), np.linalg.inv(sig_M[k])
    lam_S, lam_M = np.diag(np.diag(lam_S)), np.diag(np.diag(lam_M))
    u = np.linalg.inv(lam_S + lam_M).dot(lam_S.dot(u_start_M) + lam_M.dot(u_end))
    goal = np.append(A_SYS.dot(pose_i) + B_SYS.dot(u), t_s)
    return array_to_matrix(goal[:-1], tf_WM), u


def dual_arrays(lqr_S, lqr_M):
    """Their pbdlib LQR arrays from the project's finite-horizon gains: K[t] = Kp[t],
    Kv[t] = (R + B'S[t+1]B)^-1 B', v, and the GMR covariances."""
    out = []
    for lqr in (lqr_S, lqr_M):
        Kv = np.stack([np.linalg.inv(R_CTRL + B_SYS.T @ S1 @ B_SYS) @ B_SYS.T for S1 in lqr.S[1:]])
        out += [lqr.Kp[:-1], Kv, lqr.v, np.linalg.inv(lqr.Q)]
    return out
