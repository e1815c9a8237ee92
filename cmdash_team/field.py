"""The 2007 Four-Legged League field map, as every robot knows it.

All values are SI (metres, radians) in the field frame: origin at the centre spot, +x towards the
sky-blue goal (defended by the blue team), +y to the left when looking along +x. The red team
defends the yellow goal at -x and attacks +x. Sources for every number are in ``shared/FACTS.md``.

The map is pure data: the simulator (``envs``) builds its walls, goals and beacons from it, and the
robot's stack (localization, vision) uses the same map as its prior knowledge of the world.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from numba import njit


class Colour(IntEnum):
    """Symbolic colour classes of the segmented image (CMVision's output), one byte per pixel."""

    UNKNOWN = 0
    GREEN = 1
    WHITE = 2
    ORANGE = 3
    YELLOW = 4
    SKYBLUE = 5
    PINK = 6
    RED = 7
    BLUE = 8  # dark blue uniform; most of it classifies as BLACK, as the report says
    BLACK = 9


N_COLOURS = len(Colour)

def _display_palette() -> np.ndarray:
    colours = {
        Colour.UNKNOWN: (96, 96, 96),
        Colour.GREEN: (40, 140, 60),
        Colour.WHITE: (245, 245, 245),
        Colour.ORANGE: (255, 140, 0),
        Colour.YELLOW: (240, 215, 0),
        Colour.SKYBLUE: (90, 185, 245),
        Colour.PINK: (255, 105, 180),
        Colour.RED: (220, 30, 30),
        Colour.BLUE: (30, 70, 220),
        Colour.BLACK: (20, 20, 20),
    }
    pal = np.zeros((len(Colour), 3), dtype=np.uint8)
    for c, rgb in colours.items():
        pal[int(c)] = rgb
    pal.setflags(write=False)
    return pal


#: Display RGB of each symbolic class, indexed by ``int(Colour)``: ``(N_COLOURS, 3)`` uint8, read-only.
#: ``COLOUR_RGB[class_map]`` turns an ``(h, w)`` segmented image into an ``(h, w, 3)`` picture.
COLOUR_RGB: np.ndarray = _display_palette()

# The same classes as plain ints: per-frame code compares many pixels, and IntEnum attribute
# lookups and comparisons are slow there.
UNKNOWN, GREEN, WHITE, ORANGE, YELLOW, SKYBLUE, PINK, RED, BLUE, BLACK = (int(c) for c in Colour)


class LandmarkKind(IntEnum):
    """What a landmark is; localization weights kinds differently."""

    BEACON = 0
    GOAL = 1
    POST = 2


@dataclass(frozen=True)
class Landmark:
    """A known point feature of the field.

    Attributes:
        id: Index into ``FieldSpec.landmarks``; detections carry this id.
        name: Human-readable name, e.g. ``"beacon_pink_over_yellow"``.
        kind: Beacon, goal centre or goal post.
        x: Field-frame x of the landmark's centre (m).
        y: Field-frame y of the landmark's centre (m).
        radius: Horizontal radius of the physical object (m); 0 for a goal centre.
        top_colour: Upper colour band (beacons) or the goal colour.
        bottom_colour: Lower colour band (beacons) or the goal colour.
    """

    id: int
    name: str
    kind: LandmarkKind
    x: float
    y: float
    radius: float
    top_colour: Colour
    bottom_colour: Colour


@dataclass(frozen=True)
class FieldSpec:
    """Dimensions of the field, goals, beacons and ball (SI units; see FACTS.md).

    Attributes:
        length: Playing area along x, inside the lines (m).
        width: Playing area along y, inside the lines (m).
        carpet_length: Carpet along x: 0.3 m behind each goal line (m).
        carpet_width: Carpet along y: 0.2 m beyond each side line (m).
        line_width: Width of the white lines (m).
        centre_circle_radius: Radius of the centre circle, to the middle of its line (m).
        penalty_area_width: Penalty area extent across the field, along y (m).
        penalty_area_depth: Penalty area extent into the field from the goal line, along x (m).
        goal_width: Goal mouth width between the posts' centres (m).
        goal_depth: Depth of the goal box behind the goal line (m).
        goal_height: Height of the crossbar (m).
        post_radius: Radius of a goal post (m, estimate).
        beacon_x: |x| of the beacons' centres (m).
        beacon_y: |y| of the beacons' centres: 0.15 m outside the side lines (m).
        beacon_radius: Radius of a beacon cylinder (m).
        beacon_white_height: Height of the white base of a beacon (m).
        beacon_band_height: Height of each of the two colour bands (m, estimate).
        ball_radius: Radius of the orange ball (m).
        throw_in_inset: Throw-in lines lie this far inside each side line (m).
        throw_in_end_inset: Throw-in lines end this far from each goal line (m).
    """

    length: float = 5.4
    width: float = 3.6
    carpet_length: float = 6.0
    carpet_width: float = 4.0
    line_width: float = 0.025
    centre_circle_radius: float = 0.18
    penalty_area_width: float = 1.3
    penalty_area_depth: float = 0.65
    goal_width: float = 0.8
    goal_depth: float = 0.3
    goal_height: float = 0.3
    post_radius: float = 0.025
    beacon_x: float = 1.35
    beacon_y: float = 1.95
    beacon_radius: float = 0.05
    beacon_white_height: float = 0.2
    beacon_band_height: float = 0.1
    ball_radius: float = 0.042
    throw_in_inset: float = 0.4
    throw_in_end_inset: float = 1.0
    landmarks: tuple[Landmark, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "landmarks", self._build_landmarks())

    # -- derived geometry -------------------------------------------------------------------------
    @property
    def half_length(self) -> float:
        """x of the goal lines (m)."""
        return self.length / 2

    @property
    def half_width(self) -> float:
        """|y| of the side lines (m)."""
        return self.width / 2

    @property
    def carpet_half_length(self) -> float:
        """|x| of the carpet's ends (m)."""
        return self.carpet_length / 2

    @property
    def carpet_half_width(self) -> float:
        """|y| of the carpet's sides (m)."""
        return self.carpet_width / 2

    @property
    def throw_in_y(self) -> float:
        """|y| of the throw-in lines (m)."""
        return self.half_width - self.throw_in_inset

    @property
    def throw_in_x(self) -> float:
        """|x| of the ends of the throw-in lines (m)."""
        return self.half_length - self.throw_in_end_inset

    def goal_x(self, team: str) -> float:
        """x of the goal line of the goal that ``team`` ("red" or "blue") defends (m)."""
        if team == "red":
            return -self.half_length
        if team == "blue":
            return self.half_length
        raise ValueError(f"unknown team {team!r}; expected 'red' or 'blue'")

    def attack_sign(self, team: str) -> float:
        """+1 if ``team`` attacks towards +x, -1 otherwise."""
        return -1.0 if self.goal_x(team) > 0 else 1.0

    def in_penalty_area(self, team: str, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Whether field points lie inside the penalty area that ``team`` defends.

        ``x`` and ``y`` broadcast against each other; scalars give a numpy bool.
        """
        gx = self.goal_x(team)
        xs, ys, out = _point_arrays(x, y)
        _points_in_penalty_area(xs.ravel(), ys.ravel(), gx, self.penalty_area_depth, self.penalty_area_width / 2,
                                out.ravel())
        return out if out.ndim else out[()]

    def on_carpet(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Whether field points lie on the carpet.

        ``x`` and ``y`` broadcast against each other; scalars give a numpy bool.
        """
        xs, ys, out = _point_arrays(x, y)
        _points_on_carpet(xs.ravel(), ys.ravel(), self.carpet_half_length, self.carpet_half_width, out.ravel())
        return out if out.ndim else out[()]

    def line_segments(self) -> np.ndarray:
        """The painted straight lines as an (N, 4) array of segments ``x0, y0, x1, y1`` (m).

        Side lines, goal lines, the halfway line and both penalty areas. The centre circle is
        not a segment; see ``centre_circle_radius``.
        """
        hl, hw = self.half_length, self.half_width
        pd, pw = self.penalty_area_depth, self.penalty_area_width / 2
        segs = [
            (-hl, -hw, hl, -hw),
            (-hl, hw, hl, hw),
            (-hl, -hw, -hl, hw),
            (hl, -hw, hl, hw),
            (0.0, -hw, 0.0, hw),
        ]
        for s in (-1.0, 1.0):
            gx = s * hl
            fx = s * (hl - pd)
            segs += [(gx, -pw, fx, -pw), (gx, pw, fx, pw), (fx, -pw, fx, pw)]
        return np.array(segs, dtype=np.float64)

    def landmark_positions(self) -> np.ndarray:
        """(L, 2) array of landmark positions, indexed by landmark id (m)."""
        return np.array([(lm.x, lm.y) for lm in self.landmarks], dtype=np.float64)

    def _build_landmarks(self) -> tuple[Landmark, ...]:
        bx, by = self.beacon_x, self.beacon_y
        hl, gw = self.half_length, self.goal_width / 2
        Y, S, P = Colour.YELLOW, Colour.SKYBLUE, Colour.PINK
        items: list[tuple] = [
            # Beacons: goal colour of the nearer goal; pink on top on the +y side.
            ("beacon_pink_over_yellow", LandmarkKind.BEACON, -bx, by, self.beacon_radius, P, Y),
            ("beacon_yellow_over_pink", LandmarkKind.BEACON, -bx, -by, self.beacon_radius, Y, P),
            ("beacon_pink_over_skyblue", LandmarkKind.BEACON, bx, by, self.beacon_radius, P, S),
            ("beacon_skyblue_over_pink", LandmarkKind.BEACON, bx, -by, self.beacon_radius, S, P),
            ("goal_yellow", LandmarkKind.GOAL, -hl, 0.0, 0.0, Y, Y),
            ("goal_skyblue", LandmarkKind.GOAL, hl, 0.0, 0.0, S, S),
            ("post_yellow_left", LandmarkKind.POST, -hl, gw, self.post_radius, Y, Y),
            ("post_yellow_right", LandmarkKind.POST, -hl, -gw, self.post_radius, Y, Y),
            ("post_skyblue_left", LandmarkKind.POST, hl, gw, self.post_radius, S, S),
            ("post_skyblue_right", LandmarkKind.POST, hl, -gw, self.post_radius, S, S),
        ]
        return tuple(Landmark(i, *it) for i, it in enumerate(items))


def _point_arrays(x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Field points' ``x`` and ``y`` as float64 arrays of one broadcast shape, and a bool array of it."""
    xs, ys = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if xs.shape != ys.shape:
        xs, ys = np.broadcast_arrays(xs, ys)
    return xs, ys, np.empty(xs.shape, dtype=np.bool_)


@njit(cache=True)
def point_in_penalty_area(x, y, goal_x, depth, half_width):  # pragma: no cover - compiled
    """Whether the field point ``(x, y)`` lies in the penalty area in front of the goal line at
    ``goal_x``: within ``depth`` of the line on the field side of it, and ``|y| <= half_width`` (m)."""
    side = 1.0 if goal_x > 0 else (-1.0 if goal_x < 0 else 0.0)  # the area lies on the field side only
    return abs(x - goal_x) <= depth and side * (x - goal_x) <= 0 and abs(y) <= half_width


@njit(cache=True)
def point_on_carpet(x, y, half_length, half_width):  # pragma: no cover - compiled
    """Whether the field point ``(x, y)`` lies on a carpet of ``half_length`` by ``half_width`` (m)."""
    return abs(x) <= half_length and abs(y) <= half_width


@njit(cache=True)
def _points_in_penalty_area(x, y, goal_x, depth, half_width, out):  # pragma: no cover - compiled
    """:func:`point_in_penalty_area` of every point of ``x``, ``y`` into ``out``."""
    for i in range(x.shape[0]):
        out[i] = point_in_penalty_area(x[i], y[i], goal_x, depth, half_width)


@njit(cache=True)
def _points_on_carpet(x, y, half_length, half_width, out):  # pragma: no cover - compiled
    """:func:`point_on_carpet` of every point of ``x``, ``y`` into ``out``."""
    for i in range(x.shape[0]):
        out[i] = point_on_carpet(x[i], y[i], half_length, half_width)


#: The default 2007 field. FieldSpec is frozen, so this instance is safe to share.
FIELD = FieldSpec()

#: Number of landmarks in the default map (beacons, goal centres, posts).
N_LANDMARKS = len(FIELD.landmarks)
