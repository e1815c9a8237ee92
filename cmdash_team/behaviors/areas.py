"""Where a robot may stand: the own penalty area (team frame) for goalie and field players.

The illegal-defender rule removes a field player inside its own penalty area, so every target a
field player walks to is pushed out of the area grown by a margin, and a path that would cut
through the area is routed via the area's corner. The goalie is the opposite case: all its
targets are kept inside its area (shrunk by an inset), so it never wanders off.
"""

from __future__ import annotations

from cmdash_team.field import FieldSpec


class OwnArea:
    """The own penalty area in the team frame (the own goal line at ``x = -half_length``).

    Args:
        field: The field map.
        margin: Field players' targets stay this far outside the area (m).
        inset: The goalie's targets stay this far inside it (m).
        clear_margin: The goalie walks onto a ball up to this far outside the area to clear it (m).
        corner_clearance: A path around the area passes its grown corner this far out (m).
    """

    __slots__ = ("clear_margin", "corner", "front_x", "goal_x", "half_width", "inset", "margin", "out_x", "out_y")

    def __init__(self, field: FieldSpec, margin: float, inset: float, clear_margin: float = 0.0,
                 corner_clearance: float = 0.1) -> None:
        self.goal_x = -field.half_length
        self.front_x = -field.half_length + field.penalty_area_depth
        self.half_width = field.penalty_area_width / 2
        self.margin = margin
        self.inset = inset
        self.clear_margin = clear_margin
        self.corner = corner_clearance
        self.out_x = self.front_x + margin
        self.out_y = self.half_width + margin

    def inside(self, x: float, y: float, grow: float = 0.0) -> bool:
        """Whether ``(x, y)`` lies in the area grown by ``grow`` on its field sides (m)."""
        return x < self.front_x + grow and abs(y) < self.half_width + grow

    def field_target(self, x: float, y: float) -> tuple[float, float]:
        """``(x, y)`` pushed out of the grown area to its nearest edge (unchanged if outside)."""
        if not (x < self.out_x and abs(y) < self.out_y):
            return x, y
        to_front = self.out_x - x
        to_side = self.out_y - abs(y)
        if to_front <= to_side:
            return self.out_x, y
        return x, (self.out_y if y >= 0.0 else -self.out_y)

    def field_waypoint(self, px: float, py: float, tx: float, ty: float) -> tuple[float, float]:
        """Where a field player at ``(px, py)`` heading for ``(tx, ty)`` should walk now.

        Straight to the target, unless the robot stands in the grown area (then out by the
        nearest edge) or the straight path crosses it (then via the nearer front corner).
        """
        if px < self.out_x and abs(py) < self.out_y:
            return self.field_target(px, py)
        if not _segment_hits_box(px, py, tx, ty, self.out_x, self.out_y):
            return tx, ty
        # Go round the corner on the robot's side (the target's side if the robot is in front).
        side = py if abs(py) >= self.out_y else ty
        return self.out_x + self.corner, (self.out_y + self.corner) * (1.0 if side >= 0.0 else -1.0)

    def goalie_target(self, x: float, y: float) -> tuple[float, float]:
        """``(x, y)`` clamped into the goalie's area shrunk by the inset."""
        i = self.inset
        lo, hi = self.goal_x + i, self.front_x - i
        x = lo if x < lo else (hi if x > hi else x)  # clip(), written out: the goalie's spot needs it every frame
        lo, hi = -self.half_width + i, self.half_width - i
        return x, (lo if y < lo else (hi if y > hi else y))

    def goalie_clear_target(self, x: float, y: float) -> tuple[float, float]:
        """A ball the goalie may walk onto: itself if within ``clear_margin`` of the area, else clamped in."""
        if self.inside(x, y, self.clear_margin) and x > self.goal_x:
            return x, y
        return self.goalie_target(x, y)


def _segment_hits_box(x0: float, y0: float, x1: float, y1: float, xmax: float, ymax: float) -> bool:
    """Whether the segment crosses the box ``x < xmax, |y| < ymax`` (Liang-Barsky clipping)."""
    if x0 >= xmax and x1 >= xmax:
        # Wholly on the open side of the front edge: the clipping below would find no overlap.
        return False
    t0, t1 = 0.0, 1.0
    dx, dy = x1 - x0, y1 - y0
    for p, q in ((dx, xmax - x0), (dy, ymax - y0), (-dy, ymax + y0)):
        if p == 0.0:
            if q <= 0.0:
                return False
            continue
        t = q / p
        # Each constraint reads p * t < q: a negative p bounds t from below. (Conditionals, not
        # max/min: the same choice, ties and NaN included, at a fraction of the call.)
        if p < 0.0:
            t0 = t if t > t0 else t0
        else:
            t1 = t if t < t1 else t1
        if t0 > t1:
            return False
    return t0 < t1
