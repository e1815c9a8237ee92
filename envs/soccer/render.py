"""Top-down rendering of the soccer world with pygame (``human`` window or ``rgb_array`` frames).

The :class:`Renderer` draws one :class:`~envs.soccer.truth.Truth` snapshot, optionally with every
robot's :class:`~cmdash_team.vision.percepts.Percepts` of the same frame, into an image:

* a header with the score, the half, the clock (mm:ss of play left), the game state and the team
  with the kick-off;
* the carpet, the white lines (side, goal and halfway lines, penalty areas, centre circle), the
  yellow goal at -x and the sky-blue goal at +x, and the four beacons drawn as small side views
  showing their two colour bands over the white base;
* each robot's camera cone (yaw = heading + head pan, the horizontal field of view, out to
  ``camera_range``) as a translucent wedge in its team colour;
* each robot's detections, placed in the field frame with the robot's *true* pose, so the gap
  between a marker and the object it stands for is the detection error;
* the robots as rotated rounded boxes in team colour (red / blue) with a heading tick and their
  agent index, the goalie with a white outline, the ball holder ringed, and the orange ball;
* a bench strip under the field in which penalized robots are drawn greyed with the seconds of
  removal left (the truth parks them off the field; their parked pose is not drawn);
* optional side panels (``extra_panels``) to the right of the field, e.g. one robot's segmented
  camera image, coloured with :data:`COLOUR_RGB`;
* optional belief overlays (``overlays``) for chosen robots: the particles of its localization as
  small dots and its estimated pose as a ghost outline, joined to its true pose by a thin line
  (e.g. ``{"red_1": {"particles": stack.particles, "pose": stack.pose_estimate}}`` with
  ``stack = env.unwrapped.stack("red_1")``).

Image layout (pixels, ``s`` = ``scale_px_per_m``): the field area is
``round((carpet_length + 2 * margin_m) * s)`` wide and ``round((carpet_width + 2 * margin_m) * s)``
high, under a header of :attr:`Renderer.header_px` rows and above a bench of
:attr:`Renderer.bench_px` rows. Without panels the frame is ``(Renderer.height, Renderer.width, 3)``;
with panels a column of :attr:`Renderer.panel_column_px` pixels is added on the right. With the
default field and ``s = 100`` that is 520 x 620 (rows x columns), 520 x 900 with panels.

pygame is imported only when a :class:`Renderer` is built, so importing ``envs.soccer`` never
loads it. ``rgb_array`` mode draws on an off-screen surface and needs no display at all; ``human``
mode opens a window and falls back to SDL's dummy video driver only when no display exists and the
user has not chosen a driver.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from typing import Any

import numpy as np

from cmdash_team.field import COLOUR_RGB, N_COLOURS, Colour, FieldSpec, LandmarkKind
from cmdash_team.geometry import polar_to_point, to_field_frame
from cmdash_team.robot import RobotSpec
from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, Percepts
from envs.soccer.truth import Truth

RGB = tuple[int, int, int]



#: Drawing colour of each team's robots.
TEAM_RGB: dict[str, RGB] = {
    "red": tuple(int(v) for v in COLOUR_RGB[Colour.RED]),  # type: ignore[dict-item]
    "blue": tuple(int(v) for v in COLOUR_RGB[Colour.BLUE]),  # type: ignore[dict-item]
}

CARPET_RGB: RGB = tuple(int(v) for v in COLOUR_RGB[Colour.GREEN])  # type: ignore[assignment]
LINE_RGB: RGB = (245, 245, 245)
BALL_RGB: RGB = tuple(int(v) for v in COLOUR_RGB[Colour.ORANGE])  # type: ignore[assignment]
PENALIZED_RGB: RGB = (150, 150, 150)
UNKNOWN_TEAM_RGB: RGB = (200, 200, 200)
BACKGROUND_RGB: RGB = (55, 55, 60)
HEADER_RGB: RGB = (25, 25, 30)
BENCH_RGB: RGB = (40, 40, 45)
PANEL_RGB: RGB = (30, 30, 35)
TEXT_RGB: RGB = (235, 235, 235)
HOLDER_RGB: RGB = (255, 255, 0)
LANDMARK_RAY_RGB: RGB = (255, 250, 170)
LINE_POINT_RGB: RGB = (0, 230, 230)
PARTICLE_RGB: RGB = (255, 240, 120)
ESTIMATE_LINK_RGB: RGB = (255, 240, 120)

#: Alpha (0..255) of the camera cones.
CONE_ALPHA = 45

_GAME_STATE_RGB: dict[str, RGB] = {
    "initial": (180, 180, 180),
    "ready": (90, 185, 245),
    "set": (240, 215, 0),
    "playing": (80, 220, 100),
    "finished": (230, 80, 80),
}


def agent_team(agent: str) -> str | None:
    """Team of an agent from its name (``red_3`` -> ``"red"``), or ``None`` for other names."""
    team = agent.split("_", 1)[0]
    return team if team in TEAM_RGB else None


def agent_index(agent: str) -> str:
    """The index part of an agent name (``blue_2`` -> ``"2"``), or the whole name without one."""
    return agent.rsplit("_", 1)[-1] if "_" in agent else agent


def format_clock(seconds: float) -> str:
    """``mm:ss`` of a non-negative number of seconds (negative values show as ``00:00``)."""
    total = max(0, math.floor(seconds))
    return f"{total // 60:02d}:{total % 60:02d}"


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _lighten(rgb: RGB, amount: float) -> RGB:
    return tuple(round(c + (255 - c) * amount) for c in rgb)  # type: ignore[return-value]


def _darken(rgb: RGB, amount: float) -> RGB:
    return tuple(round(c * (1.0 - amount)) for c in rgb)  # type: ignore[return-value]


def panel_to_rgb(image: np.ndarray) -> np.ndarray:
    """Convert a side-panel image to ``(h, w, 3)`` uint8 RGB.

    Args:
        image: ``(h, w)`` integer class map of :class:`~cmdash_team.field.Colour` values, or an
            ``(h, w, 3)`` uint8 RGB image.

    Returns:
        The RGB image (a new array for class maps, the input for RGB images).

    Raises:
        ValueError: If the shape or dtype is wrong, or a class value is not a ``Colour``.
    """
    a = np.asarray(image)
    if a.ndim == 2:
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"a class-map panel must have an integer dtype, got {a.dtype}")
        if a.size and (a.min() < 0 or a.max() >= N_COLOURS):
            raise ValueError(f"class-map values must be Colour values 0..{N_COLOURS - 1}")
        return COLOUR_RGB[a]
    if a.ndim == 3 and a.shape[2] == 3:
        if a.dtype != np.uint8:
            raise ValueError(f"an RGB panel must be uint8, got {a.dtype}")
        return a
    raise ValueError(f"a panel must be (h, w) class map or (h, w, 3) RGB, got shape {a.shape}")


class Renderer:
    """Draws truth snapshots and percepts of the soccer world; see the module docstring.

    Args:
        field: The field map to draw.
        robot: The robot spec (body footprint, field of view, camera offset).
        mode: ``"rgb_array"`` (off-screen, frames returned) or ``"human"`` (a window, frames
            also returned).
        scale_px_per_m: Pixels per metre on the field.
        margin_m: Border drawn around the carpet, where the walls stand (m).
        panel_width_px: Width to which side panels are scaled (pixels); default ``2.6 * scale``.
        fps: In ``human`` mode, the most frames per second the window shows (``draw`` waits to
            keep to it); ``None`` never waits.

    Raises:
        ValueError: On an unknown mode or a non-positive scale.
    """

    def __init__(
        self,
        field: FieldSpec,
        robot: RobotSpec,
        mode: str = "rgb_array",
        scale_px_per_m: float = 100.0,
        *,
        margin_m: float = 0.1,
        panel_width_px: int | None = None,
        fps: float | None = None,
    ) -> None:
        if mode not in ("human", "rgb_array"):
            raise ValueError(f"render mode must be 'human' or 'rgb_array', got {mode!r}")
        if not (scale_px_per_m > 0 and math.isfinite(scale_px_per_m)):
            raise ValueError(f"scale_px_per_m must be positive, got {scale_px_per_m}")
        self.field = field
        self.robot = robot
        self.mode = mode
        self.scale = float(scale_px_per_m)
        self.margin_m = float(margin_m)
        self.fps = fps
        s = self.scale
        #: Width of the field area (pixels).
        self.field_px_w = round((field.carpet_length + 2 * margin_m) * s)
        #: Height of the field area (pixels).
        self.field_px_h = round((field.carpet_width + 2 * margin_m) * s)
        #: Rows of the header strip at the top.
        self.header_px = max(24, round(0.4 * s))
        #: Rows of the bench strip under the field.
        self.bench_px = max(40, round(0.6 * s))
        #: Frame width without side panels (pixels).
        self.width = self.field_px_w
        #: Frame height (pixels); side panels never change it.
        self.height = self.header_px + self.field_px_h + self.bench_px
        self.panel_width_px = int(panel_width_px) if panel_width_px else max(80, round(2.6 * s))
        self._panel_pad = max(6, round(0.1 * s))
        #: Width of the side-panel column added when ``extra_panels`` is not empty (pixels).
        self.panel_column_px = self.panel_width_px + 2 * self._panel_pad

        self._pg: Any = self._import_pygame()
        pg = self._pg
        pg.font.init()
        self._font_big = pg.font.Font(None, max(14, round(0.28 * s)))
        self._font = pg.font.Font(None, max(12, round(0.2 * s)))
        self._font_small = pg.font.Font(None, max(11, round(0.16 * s)))
        self._text_cache: dict[tuple[str, int, RGB], Any] = {}
        self._window: Any = None
        self._window_closed = False
        self._clock: Any = None
        self._closed = False
        self._canvas: Any = None
        self._background = self._draw_background()
        self._body_outline = self._rounded_box(robot.body_length, robot.body_width)

    # -- setup ------------------------------------------------------------------------------------
    def _import_pygame(self) -> Any:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        if self.mode == "human" and "SDL_VIDEODRIVER" not in os.environ and sys.platform.startswith("linux"):
            if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
                # Headless machine (CI, a server): a window cannot open, but the render loop
                # should still run, so use SDL's dummy driver rather than fail.
                warnings.warn("no display found; human rendering uses SDL's dummy video driver", stacklevel=3)
                os.environ["SDL_VIDEODRIVER"] = "dummy"
        import pygame

        return pygame

    def _rounded_box(self, length: float, width: float) -> np.ndarray:
        """Outline of a rounded box centred on the origin, +x forward: ``(K, 2)`` metres."""
        a, b = length / 2, width / 2
        r = min(0.04, 0.5 * b)
        pts = []
        corners = ((a - r, b - r, 0.0), (-(a - r), b - r, 0.5 * math.pi),
                   (-(a - r), -(b - r), math.pi), (a - r, -(b - r), 1.5 * math.pi))
        for cx, cy, start in corners:
            for k in range(5):
                t = start + k * (0.5 * math.pi) / 4
                pts.append((cx + r * math.cos(t), cy + r * math.sin(t)))
        return np.array(pts, dtype=np.float64)

    # -- coordinates ------------------------------------------------------------------------------
    def _field_px(self, xy: np.ndarray) -> np.ndarray:
        """Field-frame points (..., 2) -> pixel coordinates (..., 2) on the field surface."""
        xy = np.asarray(xy, dtype=np.float64)
        s, m = self.scale, self.margin_m
        px = (xy[..., 0] + self.field.carpet_half_length + m) * s
        py = (self.field.carpet_half_width + m - xy[..., 1]) * s
        return np.stack([px, py], axis=-1)

    def world_to_px(self, x: float, y: float) -> tuple[int, int]:
        """Pixel ``(column, row)`` in the frame of the field point ``(x, y)`` (m)."""
        p = self._field_px(np.array([x, y]))
        return math.floor(p[0]), math.floor(p[1]) + self.header_px

    def bench_position(self, agent: str, agents: tuple[str, ...] | list[str]) -> tuple[int, int]:
        """Pixel ``(column, row)`` in the frame where ``agent`` is drawn when penalized.

        Red robots sit in the left half of the bench strip and blue robots in the right half,
        each in the order of ``agents``; robots of other teams follow the red ones.

        Args:
            agent: The agent.
            agents: All agents, in the order of ``Truth.agents``.
        """
        left = [a for a in agents if agent_team(a) != "blue"]
        right = [a for a in agents if agent_team(a) == "blue"]
        side = right if agent_team(agent) == "blue" else left
        k = side.index(agent)
        slots = max(len(left), len(right), 1)
        half = self.field_px_w / 2
        x0 = half if agent_team(agent) == "blue" else 0.0
        cx = x0 + (k + 0.5) * half / slots
        cy = self.header_px + self.field_px_h + 0.42 * self.bench_px
        return round(cx), round(cy)

    def frame_shape(self, n_panels: int = 0) -> tuple[int, int, int]:
        """Shape ``(H, W, 3)`` of the frames :meth:`draw` returns with ``n_panels`` side panels."""
        return self.height, self.width + (self.panel_column_px if n_panels else 0), 3

    # -- static layer -----------------------------------------------------------------------------
    def _draw_background(self) -> Any:
        pg, f, s = self._pg, self.field, self.scale
        surf = pg.Surface((self.field_px_w, self.field_px_h))
        surf.fill(BACKGROUND_RGB)
        c0 = self._field_px(np.array([-f.carpet_half_length, f.carpet_half_width]))
        c1 = self._field_px(np.array([f.carpet_half_length, -f.carpet_half_width]))
        pg.draw.rect(surf, CARPET_RGB, pg.Rect(*np.round(c0).astype(int), *np.round(c1 - c0).astype(int)))

        lw = max(1, round(f.line_width * s))
        for x0, y0, x1, y1 in f.line_segments():
            p0 = self._field_px(np.array([x0, y0]))
            p1 = self._field_px(np.array([x1, y1]))
            pg.draw.line(surf, LINE_RGB, p0.tolist(), p1.tolist(), lw)
        centre = self._field_px(np.zeros(2))
        pg.draw.circle(surf, LINE_RGB, centre.tolist(), f.centre_circle_radius * s + lw / 2, lw)
        pg.draw.circle(surf, LINE_RGB, centre.tolist(), max(1.5, lw))

        # Goals: the box behind each goal line, in the goal's colour, with darker posts.
        for sign, colour in ((-1.0, Colour.YELLOW), (1.0, Colour.SKYBLUE)):
            rgb = tuple(int(v) for v in COLOUR_RGB[colour])
            gx = sign * f.half_length
            back = gx + sign * f.goal_depth
            a = self._field_px(np.array([min(gx, back), f.goal_width / 2]))
            b = self._field_px(np.array([max(gx, back), -f.goal_width / 2]))
            rect = pg.Rect(*np.round(a).astype(int), *np.maximum(np.round(b - a), 1).astype(int))
            pg.draw.rect(surf, rgb, rect)
            pg.draw.rect(surf, _darken(rgb, 0.45), rect, max(1, lw - 1))
            for py in (f.goal_width / 2, -f.goal_width / 2):
                p = self._field_px(np.array([gx, py]))
                pg.draw.circle(surf, _darken(rgb, 0.45), p.tolist(), max(2.0, f.post_radius * s * 1.5))

        # Beacons: a small side view, top band over bottom band over the white base, centred on
        # the beacon, so the two colours read at any scale.
        w = max(8, round(2 * f.beacon_radius * s) + 2)
        band = max(4, round(0.06 * s))
        for lm in f.landmarks:
            if lm.kind != LandmarkKind.BEACON:
                continue
            cx, cy = self._field_px(np.array([lm.x, lm.y]))
            top = round(cy - 1.5 * band)
            left = round(cx - w / 2)
            for i, colour in enumerate((lm.top_colour, lm.bottom_colour, Colour.WHITE)):
                rgb = tuple(int(v) for v in COLOUR_RGB[colour])
                pg.draw.rect(surf, rgb, pg.Rect(left, top + i * band, w, band))
            pg.draw.rect(surf, (20, 20, 20), pg.Rect(left - 1, top - 1, w + 2, 3 * band + 2), 1)
        return surf

    # -- text -------------------------------------------------------------------------------------
    def _text(self, text: str, font: Any, colour: RGB) -> Any:
        key = (text, id(font), colour)
        surf = self._text_cache.get(key)
        if surf is None:
            if len(self._text_cache) > 512:
                # Clocks and seconds-left change every frame; keep the cache bounded.
                self._text_cache.clear()
            surf = font.render(text, True, colour)
            self._text_cache[key] = surf
        return surf

    def _blit_text(self, target: Any, text: str, font: Any, colour: RGB, pos: tuple[float, float],
                   anchor: str = "center", max_width: int | None = None) -> None:
        surf = self._text(text, font, colour)
        if max_width is not None and surf.get_width() > max_width > 0:
            h = max(1, int(surf.get_height() * max_width / surf.get_width()))
            surf = self._pg.transform.smoothscale(surf, (max_width, h))
        rect = surf.get_rect(**{anchor: (round(pos[0]), round(pos[1]))})
        target.blit(surf, rect)

    # -- drawing ----------------------------------------------------------------------------------
    def draw(
        self,
        truth: Truth,
        percepts: dict[str, Percepts] | None = None,
        camera_range: float = 3.0,
        extra_panels: dict[str, np.ndarray] | None = None,
        overlays: dict[str, dict[str, np.ndarray]] | None = None,
    ) -> np.ndarray:
        """Draw one frame.

        Args:
            truth: The world to draw; it is only read.
            percepts: Agent -> that robot's percepts of this frame (robot frame); agents left out
                and penalized agents get no detections drawn.
            camera_range: How far the camera cones reach (m); ``0`` draws no cones.
            extra_panels: Title -> ``(h, w)`` class map of ``Colour`` values or ``(h, w, 3)`` uint8
                RGB image, drawn top to bottom in a column right of the field, each scaled to
                :attr:`panel_width_px` wide (smaller if the column would overflow the frame).
            overlays: Agent -> what that robot believes, drawn for robots on the field: optional
                ``"particles"`` (``(N, 2)`` or ``(N, 3)`` field-frame poses, drawn as small dots)
                and optional ``"pose"`` (its estimated ``(x, y, theta)``, drawn as a ghost outline
                in its team colour, with a thin line from the true pose to it).

        Returns:
            The frame, ``(H, W, 3)`` uint8 with ``(H, W, 3) == frame_shape(len(extra_panels))``.

        Raises:
            RuntimeError: If the renderer is closed.
            ValueError: If a panel image has the wrong shape or values, or an overlay names an
                unknown agent or holds a malformed array.
        """
        if self._closed:
            raise RuntimeError("draw() on a closed Renderer")
        pg = self._pg
        panels = {k: panel_to_rgb(v) for k, v in (extra_panels or {}).items()}
        beliefs = self._check_overlays(truth, overlays or {})
        h, w, _ = self.frame_shape(len(panels))
        if self._canvas is None or self._canvas.get_size() != (w, h):
            self._canvas = pg.Surface((w, h))
        canvas = self._canvas
        canvas.fill(HEADER_RGB)

        field_surf = self._background.copy()
        poses = np.array(truth.poses, dtype=np.float64, copy=True).reshape(-1, 3)
        pans = np.array(truth.head_pans, dtype=np.float64, copy=True).reshape(-1)
        active = np.array([a not in truth.penalized for a in truth.agents], dtype=bool)
        self._draw_cones(field_surf, truth, poses, pans, active, camera_range)
        if percepts:
            self._draw_percepts(field_surf, truth, poses, active, percepts)
        if beliefs:
            self._draw_particles(field_surf, truth, active, beliefs)
        self._draw_robots(field_surf, truth, poses, active)
        if beliefs:
            # Ghosts go over the robots, so an estimate lying on its robot still shows.
            self._draw_ghosts(field_surf, truth, poses, active, beliefs)
        self._draw_ball(field_surf, truth)
        canvas.blit(field_surf, (0, self.header_px))
        self._draw_header(canvas, truth)
        self._draw_bench(canvas, truth)
        if panels:
            self._draw_panels(canvas, panels)

        frame = np.ascontiguousarray(pg.surfarray.array3d(canvas).transpose(1, 0, 2))
        if self.mode == "human":
            self._show(canvas)
        return frame

    def _draw_cones(self, surf: Any, truth: Truth, poses: np.ndarray, pans: np.ndarray,
                    active: np.ndarray, camera_range: float) -> None:
        if camera_range <= 0 or not active.any():
            return
        pg = self._pg
        half = self.robot.fov_horizontal / 2
        k = 12
        idx = np.flatnonzero(active)
        p = poses[idx]
        # The camera sits on the head, ahead of the body centre along the heading.
        apex = p[:, :2] + self.robot.camera_forward * np.stack([np.cos(p[:, 2]), np.sin(p[:, 2])], axis=-1)
        yaw = p[:, 2] + pans[idx]
        ang = yaw[:, None] + np.linspace(-half, half, k)[None, :]
        arc = apex[:, None, :] + camera_range * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        pts = self._field_px(np.concatenate([apex[:, None, :], arc], axis=1))
        sw, sh = surf.get_size()
        for j, i in enumerate(idx):
            if not np.all(np.isfinite(pts[j])):
                continue
            # Each wedge goes on its own small transparent surface, so overlapping cones blend
            # instead of the last one overwriting the others.
            lo = np.maximum(np.floor(pts[j].min(axis=0)) - 1, 0)
            hi = np.minimum(np.ceil(pts[j].max(axis=0)) + 2, (sw, sh))
            if np.any(hi <= lo):
                continue
            tmp = pg.Surface((int(hi[0] - lo[0]), int(hi[1] - lo[1])), pg.SRCALPHA)
            team = agent_team(truth.agents[i])
            rgb = _lighten(TEAM_RGB.get(team, UNKNOWN_TEAM_RGB), 0.35)
            poly = (pts[j] - lo).tolist()
            pg.draw.polygon(tmp, (*rgb, CONE_ALPHA), poly)
            pg.draw.lines(tmp, (*rgb, 3 * CONE_ALPHA), True, poly, 1)
            surf.blit(tmp, (int(lo[0]), int(lo[1])))

    def _draw_percepts(self, surf: Any, truth: Truth, poses: np.ndarray, active: np.ndarray,
                       percepts: dict[str, Percepts]) -> None:
        pg, s = self._pg, self.scale
        mark = max(3, round(0.05 * s))
        lm_pos_colours = {lm.id: tuple(int(v) for v in COLOUR_RGB[lm.top_colour]) for lm in self.field.landmarks}
        for i, agent in enumerate(truth.agents):
            pc = percepts.get(agent)
            if pc is None or not active[i]:
                continue
            pose = poses[i]
            origin = self._field_px(pose[:2]).tolist()

            lines = np.asarray(pc.line_points, dtype=np.float64).reshape(-1, 2)
            if len(lines):
                lp = self._field_px(to_field_frame(pose, lines))
                for x, y in lp[np.all(np.isfinite(lp), axis=1)]:
                    pg.draw.rect(surf, LINE_POINT_RGB, pg.Rect(int(x) - 1, int(y) - 1, 2, 2))

            lms = np.asarray(pc.landmarks, dtype=np.float64).reshape(-1, 3)
            if len(lms):
                pts = self._field_px(to_field_frame(pose, polar_to_point(lms[:, 1], lms[:, 2])))
                for (lid, _, _), (x, y) in zip(lms, pts):
                    if not (math.isfinite(x) and math.isfinite(y)):
                        continue
                    pg.draw.line(surf, LANDMARK_RAY_RGB, origin, (x, y), 1)
                    diamond = [(x, y - mark), (x + mark, y), (x, y + mark), (x - mark, y)]
                    pg.draw.polygon(surf, lm_pos_colours.get(int(lid), UNKNOWN_TEAM_RGB), diamond)
                    pg.draw.polygon(surf, (20, 20, 20), diamond, 1)

            robs = np.asarray(pc.robots, dtype=np.float64).reshape(-1, 3)
            if len(robs):
                pts = self._field_px(to_field_frame(pose, polar_to_point(robs[:, 0], robs[:, 1])))
                for (_, _, team), (x, y) in zip(robs, pts):
                    if not (math.isfinite(x) and math.isfinite(y)):
                        continue
                    rgb = {TEAM_RED: TEAM_RGB["red"], TEAM_BLUE: TEAM_RGB["blue"]}.get(int(team), UNKNOWN_TEAM_RGB)
                    pg.draw.line(surf, _lighten(rgb, 0.5), origin, (x, y), 1)
                    pg.draw.line(surf, rgb, (x - mark, y - mark), (x + mark, y + mark), 2)
                    pg.draw.line(surf, rgb, (x - mark, y + mark), (x + mark, y - mark), 2)

            if pc.ball is not None:
                d, b = pc.ball
                x, y = self._field_px(to_field_frame(pose, polar_to_point(d, b)))
                if math.isfinite(x) and math.isfinite(y):
                    pg.draw.line(surf, _lighten(BALL_RGB, 0.3), origin, (x, y), 1)
                    pg.draw.circle(surf, BALL_RGB, (x, y), mark + 1, 1)

    @staticmethod
    def _check_overlays(truth: Truth, overlays: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, np.ndarray]]:
        """Validated copies of the overlays (before anything is drawn)."""
        out: dict[str, dict[str, np.ndarray]] = {}
        for agent, layers in overlays.items():
            if agent not in truth.agents:
                raise ValueError(f"overlay for unknown agent {agent!r}; agents are {list(truth.agents)}")
            unknown = set(layers) - {"particles", "pose"}
            if unknown:
                raise ValueError(f"overlay for {agent}: unknown layers {sorted(unknown)}; use 'particles' and 'pose'")
            checked: dict[str, np.ndarray] = {}
            if layers.get("particles") is not None:
                p = np.asarray(layers["particles"], dtype=np.float64)
                if p.ndim != 2 or p.shape[1] not in (2, 3):
                    raise ValueError(f"overlay for {agent}: particles must be (N, 2) or (N, 3), got shape {p.shape}")
                # A NaN particle would be a filter bug; skip it rather than fail the picture.
                checked["particles"] = p[np.all(np.isfinite(p[:, :2]), axis=1), :2]
            if layers.get("pose") is not None:
                q = np.asarray(layers["pose"], dtype=np.float64).reshape(-1)
                if q.shape != (3,) or not np.all(np.isfinite(q)):
                    raise ValueError(f"overlay for {agent}: pose must be three finite numbers, got {layers['pose']!r}")
                checked["pose"] = q
            out[agent] = checked
        return out

    def _draw_particles(self, surf: Any, truth: Truth, active: np.ndarray,
                        beliefs: dict[str, dict[str, np.ndarray]]) -> None:
        pg = self._pg
        r = max(1, round(0.012 * self.scale))
        sw, sh = surf.get_size()
        for agent, layers in beliefs.items():
            p = layers.get("particles")
            if p is None or not active[truth.agents.index(agent)] or not len(p):
                continue
            px = self._field_px(p)
            inside = (px[:, 0] >= 0) & (px[:, 0] < sw) & (px[:, 1] >= 0) & (px[:, 1] < sh)
            for x, y in px[inside]:
                pg.draw.circle(surf, PARTICLE_RGB, (int(x), int(y)), r)

    def _draw_ghosts(self, surf: Any, truth: Truth, poses: np.ndarray, active: np.ndarray,
                     beliefs: dict[str, dict[str, np.ndarray]]) -> None:
        pg, s = self._pg, self.scale
        for agent, layers in beliefs.items():
            i = truth.agents.index(agent)
            est = layers.get("pose")
            if est is None or not active[i]:
                continue
            rgb = _lighten(TEAM_RGB.get(agent_team(agent), UNKNOWN_TEAM_RGB), 0.55)
            pg.draw.line(surf, ESTIMATE_LINK_RGB, self._field_px(poses[i, :2]).tolist(),
                         self._field_px(est[:2]).tolist(), 1)
            outline = self._field_px(to_field_frame(est, self._body_outline))
            pg.draw.polygon(surf, rgb, outline.tolist(), 2)
            centre = self._field_px(est[:2])
            c, sn = math.cos(est[2]), math.sin(est[2])
            nose = centre + np.array([c, -sn]) * (0.5 * self.robot.body_length * s + 3)
            pg.draw.line(surf, rgb, centre.tolist(), nose.tolist(), 2)

    def _draw_robot_body(self, surf: Any, agent: str, pose: np.ndarray, rgb: RGB, holder: bool,
                         offset: tuple[float, float] = (0.0, 0.0)) -> None:
        """One robot body at ``pose`` (field frame) drawn on ``surf`` shifted by ``offset`` pixels."""
        pg, s = self._pg, self.scale
        outline = self._field_px(to_field_frame(pose, self._body_outline)) + np.asarray(offset)
        if not np.all(np.isfinite(outline)):
            return
        centre = self._field_px(pose[:2]) + np.asarray(offset)
        if holder:
            pg.draw.circle(surf, HOLDER_RGB, centre.tolist(), self.robot.physical_radius * s + 3, 2)
        poly = outline.tolist()
        pg.draw.polygon(surf, rgb, poly)
        goalie = agent.endswith("_0")
        # The goalie wears a white outline; field players a dark one.
        pg.draw.polygon(surf, (255, 255, 255) if goalie else (15, 15, 15), poly, 2 if goalie else 1)
        c, sn = math.cos(pose[2]), math.sin(pose[2])
        nose = centre + np.array([c, -sn]) * (0.5 * self.robot.body_length * s + 3)
        neck = centre + np.array([c, -sn]) * (0.22 * self.robot.body_length * s)
        pg.draw.line(surf, (255, 255, 255), neck.tolist(), nose.tolist(), 2)
        # The index sits on the rear half so the heading tick never covers it.
        label = centre - np.array([c, -sn]) * (0.14 * self.robot.body_length * s)
        self._blit_text(surf, agent_index(agent), self._font_small, (255, 255, 255), label.tolist())

    def _draw_robots(self, surf: Any, truth: Truth, poses: np.ndarray, active: np.ndarray) -> None:
        for i, agent in enumerate(truth.agents):
            if not active[i]:
                continue
            rgb = TEAM_RGB.get(agent_team(agent), UNKNOWN_TEAM_RGB)
            self._draw_robot_body(surf, agent, poses[i], rgb, truth.ball_holder == agent)

    def _draw_ball(self, surf: Any, truth: Truth) -> None:
        pg = self._pg
        ball = np.array(truth.ball, dtype=np.float64, copy=True).reshape(-1)[:2]
        if not np.all(np.isfinite(ball)):
            return
        p = self._field_px(ball).tolist()
        r = max(3.0, self.field.ball_radius * self.scale)
        pg.draw.circle(surf, BALL_RGB, p, r)
        pg.draw.circle(surf, (60, 30, 0), p, r + 1, 1)
        if truth.ball_holder is not None:
            pg.draw.circle(surf, HOLDER_RGB, p, r + 3, 1)

    def _draw_header(self, canvas: Any, truth: Truth) -> None:
        pg = self._pg
        w, h = self.width, self.header_px
        pg.draw.rect(canvas, HEADER_RGB, pg.Rect(0, 0, canvas.get_width(), h))
        cy = h / 2
        red, blue = truth.score.get("red", 0), truth.score.get("blue", 0)
        x = 8.0
        for text, colour in ((f"RED {red}", _lighten(TEAM_RGB["red"], 0.25)), (" : ", TEXT_RGB),
                             (f"{blue} BLUE", _lighten(TEAM_RGB["blue"], 0.35))):
            surf = self._text(text, self._font_big, colour)
            canvas.blit(surf, surf.get_rect(midleft=(int(x), int(cy))))
            x += surf.get_width()
        self._blit_text(canvas, f"{_ordinal(truth.half)} half   {format_clock(truth.clock)}", self._font_big, TEXT_RGB,
                        (w / 2, cy))
        state_rgb = _GAME_STATE_RGB.get(truth.game_state, TEXT_RGB)
        kick_rgb = _lighten(TEAM_RGB.get(truth.kickoff_team, UNKNOWN_TEAM_RGB), 0.35)
        kick = self._text(f"kick-off {truth.kickoff_team}", self._font, kick_rgb)
        canvas.blit(kick, kick.get_rect(midright=(w - 8, int(cy))))
        self._blit_text(canvas, truth.game_state.upper(), self._font_big, state_rgb,
                        (w - 16 - kick.get_width(), cy), anchor="midright")

    def _draw_bench(self, canvas: Any, truth: Truth) -> None:
        pg = self._pg
        top = self.header_px + self.field_px_h
        pg.draw.rect(canvas, BENCH_RGB, pg.Rect(0, top, self.width, self.bench_px))
        pg.draw.line(canvas, (90, 90, 95), (self.width // 2, top + 4), (self.width // 2, top + self.bench_px - 4))
        if not truth.penalized:
            self._blit_text(canvas, "bench", self._font_small, (110, 110, 115), (self.width / 2 + 6, top + 4),
                            anchor="topleft")
            return
        slots = max(1, max(sum(agent_team(a) == "blue" for a in truth.agents),
                           sum(agent_team(a) != "blue" for a in truth.agents)))
        slot_w = int(self.width / 2 / slots) - 4
        for agent, seconds in truth.penalized.items():
            if agent not in truth.agents:
                continue
            cx, cy = self.bench_position(agent, truth.agents)
            team = agent_team(agent)
            theta = math.pi if team == "blue" else 0.0
            # Draw the body at the field origin, then shift it into its bench slot.
            origin = self._field_px(np.zeros(2))
            offset = (cx - origin[0], cy - origin[1])
            self._draw_robot_body(canvas, agent, np.array([0.0, 0.0, theta]), PENALIZED_RGB,
                                  holder=False, offset=offset)
            team_rgb = TEAM_RGB.get(team, UNKNOWN_TEAM_RGB)
            label_y = cy + 0.5 * self.robot.body_width * self.scale + 2
            self._blit_text(canvas, f"{seconds:.0f} s", self._font_small, _lighten(team_rgb, 0.4),
                            (cx, label_y), anchor="midtop", max_width=slot_w)
            reason = truth.penalty_reasons.get(agent)
            if reason:
                self._blit_text(canvas, reason.replace("_", " "), self._font_small, (170, 170, 170),
                                (cx, label_y + self._font_small.get_linesize()), anchor="midtop",
                                max_width=slot_w)

    def _draw_panels(self, canvas: Any, panels: dict[str, np.ndarray]) -> None:
        pg = self._pg
        x0 = self.width
        pg.draw.rect(canvas, PANEL_RGB, pg.Rect(x0, 0, self.panel_column_px, self.height))
        pad = self._panel_pad
        title_h = self._font.get_linesize()
        sizes = []
        for img in panels.values():
            ih, iw = img.shape[:2]
            sizes.append((self.panel_width_px, self.panel_width_px * ih / max(iw, 1)))
        avail = self.height - pad - len(panels) * (title_h + pad)
        total = sum(ph for _, ph in sizes)
        shrink = min(1.0, avail / total) if total > 0 else 1.0
        y = pad
        for (title, img), (pw, ph) in zip(panels.items(), sizes):
            self._blit_text(canvas, title, self._font, TEXT_RGB, (x0 + pad, y), anchor="topleft",
                            max_width=self.panel_width_px)
            y += title_h
            tw, th = max(1, int(pw * shrink)), max(1, int(ph * shrink))
            if img.shape[0] and img.shape[1]:
                src = pg.surfarray.make_surface(np.ascontiguousarray(img.transpose(1, 0, 2)))
                canvas.blit(pg.transform.scale(src, (tw, th)), (x0 + pad, y))
            y += th + pad

    # -- window -----------------------------------------------------------------------------------
    def _show(self, canvas: Any) -> None:
        pg = self._pg
        if self._window_closed:
            return
        if not pg.display.get_init():
            pg.display.init()
        size = canvas.get_size()
        if self._window is None or self._window.get_size() != size:
            self._window = pg.display.set_mode(size)
            pg.display.set_caption("cmdash-team soccer")
        for event in pg.event.get():
            if event.type == pg.QUIT:
                # The user closed the window: stop showing frames, keep returning them.
                pg.display.quit()
                self._window = None
                self._window_closed = True
                return
        self._window.blit(canvas, (0, 0))
        pg.display.flip()
        if self.fps:
            if self._clock is None:
                self._clock = pg.time.Clock()
            self._clock.tick(self.fps)

    def close(self) -> None:
        """Close the window (``human`` mode) and release surfaces; safe to call more than once."""
        if self._closed:
            return
        self._closed = True
        if self._window is not None:
            self._pg.display.quit()
            self._window = None
        self._canvas = None
        self._text_cache.clear()
