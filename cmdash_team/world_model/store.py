"""The state of a batch of world models in arrays, one row per world model.

A :class:`WorldArrays` holds, for every world model of a batch (one robot's, or all robots' of a
match), its robot-model table with position histories, its ball filter, its counters and the
parameters taken from its configuration, laid out as the compiled kernels
(:mod:`cmdash_team.world_model.kernels`) read them. One kernel call per frame then updates every
world model of the batch.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

import numpy as np

from cmdash_team.world_model import kernels as K
from cmdash_team.world_model.config import WorldModelConfig

#: Robot models a table holds before it grows (count; it doubles when a frame could overflow it).
INITIAL_MODEL_CAPACITY = 16
#: Teammates' messages a table holds before it grows (count of senders).
INITIAL_MATE_CAPACITY = 4


def config_params(cfg: WorldModelConfig) -> np.ndarray:
    """``(N_PARAMS,)`` the parameters the kernels read, from one configuration."""
    p = np.zeros(K.N_PARAMS)
    p[K.P_TTL] = cfg.ttl_frames
    p[K.P_TIMEOUT] = cfg.model_timeout
    p[K.P_MATCH2] = cfg.match_distance ** 2
    p[K.P_TOL] = cfg.match_distance_tolerance
    p[K.P_GAIN] = cfg.position_gain
    p[K.P_OFFSET] = cfg.robot_distance_offset
    p[K.P_HISTORY] = cfg.history_capacity
    p[K.P_GAP] = cfg.history_reset_gap
    p[K.P_MIN_SAMPLES] = cfg.min_velocity_samples
    p[K.P_APEX] = cfg.view_apex_forward
    p[K.P_TAN_HALF] = math.tan(cfg.fov_horizontal / 2 - cfg.fov_margin)
    p[K.P_RANGE_MIN] = cfg.view_range_min
    p[K.P_RANGE] = cfg.view_range
    p[K.P_BALL_RANGE] = cfg.ball_view_range
    p[K.P_BALL_LOST] = cfg.ball_lost_frames
    p[K.P_BALL_TIMEOUT] = cfg.ball_memory_timeout
    p[K.P_DECELERATION] = cfg.ball_deceleration
    p[K.P_Q] = cfg.ball_accel_noise ** 2
    p[K.P_MEAS_SIGMA] = cfg.ball_meas_sigma
    p[K.P_MEAS_SIGMA_PER_M] = cfg.ball_meas_sigma_per_m
    p[K.P_INITIAL_VV] = cfg.ball_initial_speed_sigma ** 2
    p[K.P_GATE2] = cfg.ball_gate_sigma ** 2
    p[K.P_POSE_SIGMA] = cfg.pose_sigma_at_zero_confidence
    p[K.P_RADIUS2] = cfg.modelled_radius ** 2
    p[K.P_SIMPLE] = 1.0 if cfg.robot_model_mode == "simple" else 0.0
    p[K.P_TWO] = 2.0
    p[K.P_RECENT] = cfg.vision_recent_age
    p[K.P_MATE_MAX_AGE] = cfg.teammate_max_age
    p[K.P_REPORT_GROWTH] = cfg.report_sigma_growth
    return p


class WorldArrays:
    """The state arrays of ``len(configs)`` world models, one row per world model.

    Attributes:
        params: ``(n, N_PARAMS)`` each row's parameters (:func:`config_params`).
        models: ``(n, capacity, N_MODEL_FIELDS)`` robot-model tables; a row's first
            ``counts[k, C_COUNT]`` models are live, in creation order.
        hist: ``(n, capacity, history, 3)`` each model's history ring buffer of ``t, x, y``.
        counts: ``(n, N_COUNTERS)`` live models, frames run, the next model id and teammates heard.
        balls: ``(n, N_BALL_FIELDS)`` ball filters.
        frames: ``(n, N_FRAME_FIELDS)`` each row's latest frame (time, pose, confidence, percepts).
        mates: ``(n, senders, N_MESSAGE_FIELDS)`` each teammate's latest message, in the order
            the senders were first heard (``counts[k, C_MATES]`` of them).
    """

    def __init__(self, configs: Sequence[WorldModelConfig]) -> None:
        n = len(configs)
        self.configs = list(configs)
        self.params = np.array([config_params(c) for c in configs]).reshape(n, K.N_PARAMS)
        self._history = max(c.history_capacity for c in configs)
        self.models = np.zeros((n, INITIAL_MODEL_CAPACITY, K.N_MODEL_FIELDS))
        self.hist = np.zeros((n, INITIAL_MODEL_CAPACITY, self._history, 3))
        self.counts = np.zeros((n, K.N_COUNTERS), np.int64)
        self.balls = np.zeros((n, K.N_BALL_FIELDS))
        self.frames = np.zeros((n, K.N_FRAME_FIELDS))
        self.mates = np.zeros((n, INITIAL_MATE_CAPACITY, K.N_MESSAGE_FIELDS))
        self._mate_capacity = INITIAL_MATE_CAPACITY  # self.mates.shape[1], read per message
        self._mates_bytes = memoryview(self.mates).cast("B")
        self._inputs = np.zeros((n, K.N_INPUT_FIELDS))
        self._inputs_bytes = memoryview(self._inputs).cast("B")
        for k in range(n):
            self.reset(k)

    def __len__(self) -> int:
        return len(self.counts)

    def reset(self, k: int) -> None:
        """Forget row ``k``'s robot models, ball, frame and messages."""
        self.counts[k] = 0
        self.frames[k] = 0.0
        b = self.balls[k]
        b[:] = 0.0
        b[K.B_LAST_SEEN] = -math.inf

    def make_room(self, extra: int) -> None:
        """Grow the model tables so every row can take ``extra`` more models."""
        cap = self.models.shape[1]
        need = int(self.counts[:, K.C_COUNT].max()) + extra
        if need <= cap:
            return
        while cap < need:
            cap *= 2
        n = len(self)
        models = np.zeros((n, cap, K.N_MODEL_FIELDS))
        hist = np.zeros((n, cap, self._history, 3))
        old = self.models.shape[1]
        models[:, :old] = self.models
        hist[:, :old] = self.hist
        self.models, self.hist = models, hist

    def add_mate(self, k: int) -> int:
        """A new row of row ``k``'s message table (the next one), for a teammate heard first."""
        i = int(self.counts[k, K.C_MATES])
        self.counts[k, K.C_MATES] = i + 1
        return i

    def write_message(self, k: int, i: int, fields: Sequence[float]) -> None:
        """Write ``N_MESSAGE_FIELDS`` values into row ``k``'s message row ``i`` (the table grows to hold it)."""
        cap = self._mate_capacity
        if i >= cap:
            self._mate_capacity = cap = max(2 * cap, i + 1)
            mates = np.zeros((len(self), cap, K.N_MESSAGE_FIELDS))
            mates[:, : self.mates.shape[1]] = self.mates
            self.mates = mates
            self._mates_bytes = memoryview(mates).cast("B")
        # struct writes Python floats into the array's memory about twice as fast as numpy converts them.
        _MESSAGE_ROW.pack_into(self._mates_bytes, (k * cap + i) * _MESSAGE_ROW.size, *fields)

    def update(self, inputs: Sequence[float], count: int, time: float, poses: np.ndarray, confidences: np.ndarray,
               detections: np.ndarray) -> None:
        """Run one frame at ``time`` (s) for ``count`` rows: ``inputs`` holds one ``N_INPUT_FIELDS``
        row of values per row to update (which row, its detections, its row of ``poses`` (``(n, 3)``)
        and ``confidences`` (``(n,)``), and the rest of its frame), one after another.

        See :func:`.kernels.update_world_models` for the fields and the detections.

        Raises:
            ValueError: The frame is older than a row's latest, or a pose estimate is not finite
                (nothing changes).
        """
        _input_rows_format(count).pack_into(self._inputs_bytes, 0, *inputs)
        inputs = self._inputs[:count]
        done = 0
        while True:
            stopped = K.update_world_models(inputs[done:], time, poses, confidences, detections, self.params,
                                            self.frames, self.models, self.hist, self.counts, self.balls)
            if stopped == K.DONE:
                return
            if stopped < K.DONE:
                self._reject(inputs[done:], time, poses, *K.bad_input_of(stopped))
            # A row's table could overflow with this frame's detections: grow the tables, go on from it.
            done += stopped
            self.make_room(int(inputs[done, K.I_DET_STOP] - inputs[done, K.I_DET_START]))

    def _reject(self, inputs: np.ndarray, time: float, poses: np.ndarray, s: int, reason: int) -> None:
        """Raise the error of input ``s``, rejected by the kernel for ``reason``."""
        if reason == K.TIME_BACKWARDS:
            last = self.frames.item(int(inputs[s, K.I_SLOT]), K.F_TIME)
            raise ValueError(f"world model time went backwards ({time} < {last}); call reset() first")
        pose = tuple(poses[int(inputs[s, K.I_POSE])].tolist())
        raise ValueError(f"pose estimate must be finite, got {pose}")


_MESSAGE_ROW = struct.Struct(f"={K.N_MESSAGE_FIELDS}d")  # a message row: native doubles, as numpy's float64
_INPUT_ROWS_FORMATS: dict[int, struct.Struct] = {}


def _input_rows_format(count: int) -> struct.Struct:
    """The packing of ``count`` input rows (native doubles), made once per count: one call packs a frame."""
    fmt = _INPUT_ROWS_FORMATS.get(count)
    if fmt is None:
        fmt = _INPUT_ROWS_FORMATS[count] = struct.Struct(f"={count * K.N_INPUT_FIELDS}d")
    return fmt
