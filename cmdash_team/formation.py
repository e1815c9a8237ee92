"""Kick-off formations: where each robot of a team stands before a kick-off.

This is the team's own plan, so the robots know it (their ready-state positioning walks there) and
the referee uses the same spots when it places robots automatically. Poses are in the field frame.
"""

from __future__ import annotations

import math

import numpy as np

# For a team attacking +x; slot 0 is the goalie. Rows: x, y (m). The kicking team's striker stands
# just behind the ball; the defending team stays outside the centre circle.
KICKING = np.array([(-2.45, 0.0), (-0.25, 0.0), (-0.7, 0.9), (-1.5, -0.4), (-0.7, -0.9)])
DEFENDING = np.array([(-2.45, 0.0), (-0.65, 0.0), (-1.1, 0.9), (-1.6, -0.4), (-1.1, -0.9)])


def kickoff_formation(team_size: int, kicking: bool, attack_sign: float) -> np.ndarray:
    """Kick-off poses ``(team_size, 3)`` for one team.

    Args:
        team_size: Robots in the team (1..5).
        kicking: Whether this team has the kick-off.
        attack_sign: +1 if the team attacks +x (red), -1 otherwise.

    With one robot per team the lone robot (the ``*_0`` goalie by the naming contract) takes the
    striker's spot, so one-on-one games start at the ball.
    """
    if not 1 <= team_size <= len(KICKING):
        raise ValueError(f"team_size must be 1..{len(KICKING)}, got {team_size}")
    base = KICKING if kicking else DEFENDING
    slots = base[1:2] if team_size == 1 else base[:team_size]
    poses = np.zeros((team_size, 3))
    poses[:, 0] = slots[:, 0] * attack_sign
    poses[:, 1] = slots[:, 1] * attack_sign
    poses[:, 2] = 0.0 if attack_sign > 0 else math.pi
    return poses
