"""The env's observation layouts (``detections``, ``state``) and the global state layout.

Observations are in the robot's own terms so one policy can play either colour: robot-frame
detections in ``detections`` mode; in ``state`` mode the field is seen from the agent's team,
which always attacks +x (blue's coordinates are rotated by 180 degrees). The ``belief`` layout is
the robot's own and lives in :mod:`cmdash_team.belief`.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from cmdash_team.game import GAME_STATES
from cmdash_team.layout import MAX_DIST, MAX_SCORE, Block, Layout, game_blocks


def box(layout: Layout) -> spaces.Box:
    """The gymnasium Box of a layout."""
    return spaces.Box(low=layout.low.copy(), high=layout.high.copy(), dtype=np.float32)


def detections_layout(n_robots: int, n_landmarks: int, n_line_points: int, comm: int) -> Layout:
    """Layout of ``obs_mode="detections"``: this frame's camera detections and own sensors.

    Args:
        n_robots: Robot slots (all other robots plus one for a false positive).
        n_landmarks: Landmark slots, one per landmark id of the field map.
        n_line_points: Field-line point slots.
        comm: Received learned-message floats (teammates x comm_dim).
    """
    blocks = game_blocks() + [
        Block("ball", (3,), -math.pi, MAX_DIST, "seen (0/1), distance (m), bearing (rad) of the ball"),
        Block("robots", (n_robots, 5), -math.pi, MAX_DIST,
              "per slot, nearest first: present, distance (m), bearing (rad), same colour as me, other colour"),
        Block("landmarks", (n_landmarks, 3), -math.pi, MAX_DIST,
              "per landmark id (field.landmarks): seen, distance (m), bearing (rad)"),
        Block("lines", (n_line_points, 3), -MAX_DIST, MAX_DIST, "field-line points: present, x, y (m, robot frame)"),
    ]
    if comm:
        blocks.append(Block("comm", (comm,), -1, 1, "latest learned messages from teammates, in teammate order"))
    return Layout(blocks)


def pixels_layout(comm: int) -> Layout:
    """The vector part of ``obs_mode="pixels"``: game state and own sensors (the image is separate)."""
    blocks = game_blocks()
    if comm:
        blocks.append(Block("comm", (comm,), -1, 1, "latest learned messages from teammates, in teammate order"))
    return Layout(blocks)


def state_layout(team_size: int, comm: int) -> Layout:
    """Layout of ``obs_mode="state"``: normalized ground truth from the agent's team's side."""
    robot_doc = "x/3, y/2, cos, sin of heading, vx, vy (m/s), omega/4 (rad/s), penalized"
    blocks = game_blocks() + [
        Block("self", (8,), -2, 2, "own " + robot_doc),
        Block("teammates", (max(team_size - 1, 0), 8), -2, 2, "teammates' " + robot_doc),
        Block("opponents", (team_size, 8), -2, 2, "opponents' " + robot_doc),
        Block("ball_state", (4,), -5, 5, "ball x/3, y/2, vx, vy (m/s)"),
    ]
    if comm:
        blocks.append(Block("comm", (comm,), -1, 1, "latest learned messages from teammates, in teammate order"))
    return Layout(blocks)


def global_state_layout(n_robots: int) -> Layout:
    """Layout of ``env.state()``: ground truth in the field frame for centralized critics."""
    return Layout([
        Block("robots", (n_robots, 8), -2, 2, "per agent: x/3, y/2, cos, sin, vx, vy, omega/4, penalized"),
        Block("ball_state", (4,), -5, 5, "ball x/3, y/2, vx, vy (m/s)"),
        Block("game_state", (len(GAME_STATES),), 0, 1, "one-hot: " + ", ".join(GAME_STATES)),
        Block("score", (2,), 0, MAX_SCORE, "red goals, blue goals"),
        Block("clock", (), 0, 1, "seconds of play left in the half / half duration"),
        Block("kickoff_red", (), 0, 1, "1 if red has the kick-off"),
    ])
