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
from numba import njit

from cmdash_team.game import GAME_STATES
from cmdash_team.layout import MAX_DIST, MAX_SCORE, Block, Layout, game_blocks


def box(layout: Layout) -> spaces.Box:
    """The gymnasium Box of a layout."""
    return spaces.Box(low=layout.low.copy(), high=layout.high.copy(), dtype=np.float32)


#: The shared game blocks the env writes per robot, in the order :func:`write_game_rows` takes their columns.
GAME_COLUMNS = ("game_state", "penalized", "penalty_left", "own_kickoff", "score", "clock", "half", "odometry",
                "head_pan", "holding", "kicking", "hold_time")


def game_columns(layout: Layout) -> np.ndarray:
    """First column of each of :data:`GAME_COLUMNS` in ``layout``."""
    return np.array([layout.slices[name].start for name in GAME_COLUMNS], dtype=np.intp)


@njit(cache=True)
def write_game_rows(rows, idx, cols, width, state, penalty_left, inv_removal, team, kickoff_team, score_red, score_blue,
                    clock, half, odometry, head_pan, holder, kick_timer, hold_time):  # pragma: no cover - compiled
    """Write the shared game blocks (the first ``width`` columns, starts ``cols``) of robots ``idx`` into ``rows``.

    Per robot: the one-hot game ``state``, whether it is penalized and its removal left times
    ``inv_removal``, whether its team (0 red, 1 blue) has the kick-off, the score own team first,
    the normalized ``clock`` and ``half``, its odometry and head pan, whether it holds the ball
    (robot ``holder``) or is kicking, and how long the ball has been held.
    """
    for r in range(idx.shape[0]):
        i = idx[r]
        row = rows[r]
        row[:width] = 0.0
        row[cols[0] + state] = 1.0
        row[cols[1]] = 1.0 if penalty_left[i] > 0 else 0.0
        row[cols[2]] = penalty_left[i] * inv_removal
        row[cols[3]] = 1.0 if team[i] == kickoff_team else 0.0
        row[cols[4]] = score_red if team[i] == 0 else score_blue
        row[cols[4] + 1] = score_blue if team[i] == 0 else score_red
        row[cols[5]] = clock
        row[cols[6]] = half
        for k in range(3):
            row[cols[7] + k] = odometry[i, k]
        row[cols[8]] = head_pan[i]
        row[cols[9]] = 1.0 if i == holder else 0.0
        row[cols[10]] = 1.0 if kick_timer[i] > 0 else 0.0
        row[cols[11]] = hold_time[i]


@njit(cache=True)
def clip_rows(rows, low, high):  # pragma: no cover - compiled
    """Clip every row of ``rows`` to ``[low, high]`` per column in place, as ``np.minimum`` then
    ``np.maximum`` do: NaN stays NaN, and a value equal to a bound becomes the bound."""
    for r in range(rows.shape[0]):
        row = rows[r]
        for c in range(row.shape[0]):
            v = row[c]
            if v >= high[c]:
                v = high[c]
            if v <= low[c]:
                v = low[c]
            row[c] = v


#: Features per robot in ``state`` observations and ``env.state()`` (see :func:`state_layout`).
ROBOT_FEATURES = 8


@njit(cache=True)
def write_robot_features(poses, velocities, penalty_left, j, sign, row, col):  # pragma: no cover - compiled
    """Robot ``j``'s :data:`ROBOT_FEATURES` into ``row`` from column ``col``, seen with ``sign``.

    ``x/3, y/2, cos, sin`` of the heading, ``vx, vy, omega/4`` and penalized (1/0); all but the
    penalized flag are zero while the robot is penalized, and a sign of -1 (the blue team's view,
    the field turned by 180 degrees) negates all but ``omega/4`` and the flag.
    """
    if penalty_left[j] > 0.0:
        for c in range(6):
            row[col + c] = 0.0 * sign
        row[col + 6] = 0.0
        row[col + 7] = 1.0
        return
    row[col] = poses[j, 0] / 3.0 * sign
    row[col + 1] = poses[j, 1] / 2.0 * sign
    row[col + 2] = math.cos(poses[j, 2]) * sign
    row[col + 3] = math.sin(poses[j, 2]) * sign
    row[col + 4] = velocities[j, 0] * sign
    row[col + 5] = velocities[j, 1] * sign
    row[col + 6] = velocities[j, 2] / 4.0
    row[col + 7] = 0.0


@njit(cache=True)
def write_state_rows(rows, flip, order, cols, ball_col, poses, velocities, penalty_left, ball,
                     ball_velocity):  # pragma: no cover - compiled
    """Ground-truth rows: row ``r`` gets robot ``order[r, s]``'s features at column ``cols[s]`` and the
    ball (``x/3, y/2, vx, vy``) at ``ball_col``, all negated where ``flip[r]`` (blue's view)."""
    for r in range(rows.shape[0]):
        sign = -1.0 if flip[r] else 1.0
        row = rows[r]
        for s in range(order.shape[1]):
            write_robot_features(poses, velocities, penalty_left, order[r, s], sign, row, cols[s])
        row[ball_col] = ball[0] / 3.0 * sign
        row[ball_col + 1] = ball[1] / 2.0 * sign
        row[ball_col + 2] = ball_velocity[0] * sign
        row[ball_col + 3] = ball_velocity[1] * sign


@njit(cache=True)
def write_detection_rows(rows, idx, team, team_red, ball, robots, landmarks, lines, ball_col, robots_col, landmarks_col,
                         lines_col):  # pragma: no cover - compiled
    """Robots ``idx``'s camera detections into their ``detections`` rows.

    The ball, landmark and line rows are copied; robot detections go nearest first (unseen last,
    ties in slot order) as ``seen, distance, bearing`` plus whether the reported uniform is the
    viewer's team colour or the other (``team_red`` is the red uniform's code; team 0 is red).
    """
    n_slots = robots.shape[1]
    order = np.empty(n_slots, dtype=np.int64)
    keys = np.empty(n_slots)
    for r in range(idx.shape[0]):
        i = idx[r]
        row = rows[r]
        for c in range(3):
            row[ball_col + c] = ball[i, c]
        for s in range(n_slots):  # a stable insertion sort by distance
            key = robots[i, s, 1] if robots[i, s, 0] > 0 else np.inf
            p = s
            while p > 0 and keys[p - 1] > key:
                keys[p] = keys[p - 1]
                order[p] = order[p - 1]
                p -= 1
            keys[p] = key
            order[p] = s
        own_red = team[i] == 0
        for s in range(n_slots):
            det = robots[i, order[s]]
            c = robots_col + 5 * s
            row[c] = det[0]
            row[c + 1] = det[1]
            row[c + 2] = det[2]
            seen = det[0] > 0
            mine = (det[3] == team_red) == own_red
            row[c + 3] = 1.0 if seen and mine else 0.0
            row[c + 4] = 1.0 if seen and not mine else 0.0
        for a in range(landmarks.shape[1]):
            for c in range(3):
                row[landmarks_col + 3 * a + c] = landmarks[i, a, c]
        for a in range(lines.shape[1]):
            for c in range(3):
                row[lines_col + 3 * a + c] = lines[i, a, c]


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
