"""Motion model: move every particle by the robot's noisy odometry (numpy reference path).

The robot reports, each frame, the robot-frame delta ``(dx, dy, dtheta)`` of its commanded walk.
Each particle applies that delta with its own error drawn from a Gaussian whose spread grows with
the motion and never falls below a floor: the floor is what lets the cloud follow pushes and
slips that the odometry never reports.
"""

from __future__ import annotations

import numpy as np

from cmdash_team.localization.config import LocalizationConfig


def motion_std(odometry: np.ndarray, config: LocalizationConfig) -> tuple[np.ndarray, np.ndarray]:
    """Std of the translation and heading error of each robot's odometry step.

    Args:
        odometry: ``(B, 3)`` robot-frame deltas ``dx, dy, dtheta`` (m, m, rad).
        config: Noise parameters.

    Returns:
        ``(sigma_xy, sigma_theta)``, each ``(B,)``: std per axis of the translation error (m) and
        std of the heading error (rad).
    """
    trans = np.hypot(odometry[:, 0], odometry[:, 1])
    rot = np.abs(odometry[:, 2])
    sigma_xy = (
        config.odom_trans_noise * trans + config.odom_rot_to_trans_noise * rot + config.odom_trans_floor
    )
    sigma_th = config.odom_rot_noise * rot + config.odom_trans_to_rot_noise * trans + config.odom_rot_floor
    return sigma_xy, sigma_th


def apply_motion(
    particles: np.ndarray, odometry: np.ndarray, noise: np.ndarray, config: LocalizationConfig
) -> None:
    """Move particles in place by noisy odometry.

    Args:
        particles: ``(B, N, 3)`` field-frame poses, updated in place.
        odometry: ``(B, 3)`` robot-frame deltas (m, m, rad).
        noise: ``(B, N, 3)`` standard-normal draws, one triple per particle.
        config: Noise parameters.
    """
    sigma_xy, sigma_th = motion_std(odometry, config)
    dx = odometry[:, 0, None] + sigma_xy[:, None] * noise[:, :, 0]
    dy = odometry[:, 1, None] + sigma_xy[:, None] * noise[:, :, 1]
    dth = odometry[:, 2, None] + sigma_th[:, None] * noise[:, :, 2]
    th = particles[:, :, 2]
    c, s = np.cos(th), np.sin(th)
    particles[:, :, 0] += c * dx - s * dy
    particles[:, :, 1] += s * dx + c * dy
    # Same wrapping as geometry.wrap_angle, written out so the numba kernel can match it exactly.
    particles[:, :, 2] = (th + dth + np.pi) % (2.0 * np.pi) - np.pi
