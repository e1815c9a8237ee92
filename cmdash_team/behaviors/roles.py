"""Roles for a team: goalie, attacker, supporter, defender; who takes which, and where they stand.

Robot 0 is the goalie (the naming contract). Among the field players, the attacker is the one with
the least estimated time to the ball: walking distance at the fast-walk speed, plus the turn to
face the ball, plus penalties for standing on the wrong side of the ball and for poor localization.
Each robot computes this for itself from its own belief and for each teammate from that teammate's
last report (its pose, confidence and own ball estimate; the report's age is added, since the
teammate has moved since). Ties go to the lower index, so robots that share the same information
agree on exactly one attacker. The robot found to be the attacker in the previous frame gets a small
bonus, so the role does not flicker between two robots at similar distances; the bonus follows the
previous result rather than the robot's own role, so robots sharing information still agree.

Messages get lost, so the assignment degrades instead of failing: a teammate not heard from for
``teammate_max_age`` is assumed at its kick-off spot with a penalty (so a silent defender does not
make everybody an attacker), and a teammate model that the robot's own camera sees, not explained by
any report, competes too (so a silent teammate at the ball still keeps the others off it). The
remaining field players split the supporter and defender roles by least total distance to the
role spots.
"""

from __future__ import annotations

import math
from itertools import permutations
from operator import itemgetter

from cmdash_team.behaviors.areas import OwnArea
from cmdash_team.behaviors.config import RoleConfig
from cmdash_team.behaviors.engine import Frame
from cmdash_team.field import FieldSpec
from cmdash_team.formation import DEFENDING
from cmdash_team.messaging import Role
from cmdash_team.robot import RobotSpec

# Roles as module constants: reading an enum member off its class costs ~60 ns on Python 3.11.
GOALIE, ATTACKER, SUPPORTER, DEFENDER = Role.GOALIE, Role.ATTACKER, Role.SUPPORTER, Role.DEFENDER

#: Tie-break index of a teammate seen by the camera but not identified: it loses ties.
UNIDENTIFIED = 1_000
# The index of an (eta, index, x, y) contender tuple, to order the players by it.
_INDEX = itemgetter(1)
_TWO_PI = 2.0 * math.pi  # rad


def teammate_id(slot: int, own_index: int) -> int:
    """The team index of the teammate in belief slot ``slot`` (slots skip the robot itself)."""
    return slot if slot < own_index else slot + 1


_OTHERS = (SUPPORTER, DEFENDER, DEFENDER)


def other_roles(count: int) -> tuple[Role, ...]:
    """The roles of the ``count`` field players that are not the attacker (a lone one defends)."""
    return (DEFENDER,) if count == 1 else _OTHERS[:count]


# The most field players besides the attacker that share the other roles (a team of five).
_MAX_OTHERS = len(_OTHERS)


def _other_role_table(n: int) -> tuple[tuple[Role, ...], tuple[tuple[bool, int], ...],
                                        tuple[tuple[tuple[int, ...], tuple[int, ...]], ...]]:
    """What :meth:`RoleAssigner._other_role` needs for ``n`` players besides the attacker.

    Their roles; per role whether its spot is the supporter's and which of the role's spots it takes
    (the k-th defender); and every assignment of players to targets (perm[j] = the player at target
    j), with the cells [i * n + j] of the walking distances it adds up, in target order.
    """
    roles = other_roles(n)
    kinds = tuple((role == SUPPORTER, roles[:k].count(role)) for k, role in enumerate(roles))
    assignments = tuple((perm, tuple(i * n + j for j, i in enumerate(perm))) for perm in permutations(range(n)))
    return roles, kinds, assignments


# The tables of _other_role_table() per count of players, built once.
_OTHER_ROLE_TABLES = tuple(_other_role_table(n) for n in range(_MAX_OTHERS + 1))


class RoleSpots:
    """Where each role stands for a given ball (team frame, m).

    Args:
        config: Role constants.
        field: Field map.
        area: The own penalty area (field players' spots stay out of it, the goalie's in it).
    """

    def __init__(self, config: RoleConfig, field: FieldSpec, area: OwnArea) -> None:
        self.config = config
        self.field = field
        self.area = area
        self.supporter_side = 1.0
        # Field measures the spots use, looked up once (FieldSpec computes them on each access).
        self.goal_x = -field.half_length
        self.side_limit = field.half_width - config.side_line_inset

    def goalie(self, ball: tuple[float, float] | None) -> tuple[float, float]:
        """On the line from the goal centre to the ball, ``goalie_radius`` out, inside the area."""
        gx = self.goal_x
        if ball is None:
            return self.area.goalie_target(gx + self.config.goalie_radius, 0.0)
        dx, dy = ball[0] - gx, ball[1]
        d = math.hypot(dx, dy) or 1.0
        r = self.config.goalie_radius
        return self.area.goalie_target(gx + r * (0.0 if 0.0 > dx else dx) / d, r * dy / d)  # max(dx, 0.0)

    def defender(self, ball: tuple[float, float] | None, k: int = 0) -> tuple[float, float]:
        """Between the ball and the own goal, farther out the farther the ball is."""
        c = self.config
        gx = self.goal_x
        bx, by = ball if ball is not None else (0.0, 0.0)
        dx, dy = bx - gx, by
        d = math.hypot(dx, dy) or 1.0
        # clip() written out (here and in supporter()): the spots are worked out in most frames.
        reach = d * c.defender_fraction
        reach = c.defender_distance if reach < c.defender_distance else (d if reach > d else reach)
        lo, hi = c.defender_x_range
        x = gx + reach * dx / d
        x = lo if x < lo else (hi if x > hi else x)
        y, lim = dy * (x - gx) / (1e-3 if 1e-3 > dx else dx), c.defender_y_limit  # max(dx, 1e-3)
        y = -lim if y < -lim else (lim if y > lim else y)
        if k:
            y += c.second_defender_offset if y <= 0.0 else -c.second_defender_offset
        return self.area.field_target(x, y)

    def supporter(self, ball: tuple[float, float] | None, k: int = 0) -> tuple[float, float]:
        """Behind the ball and to the side of it, on the field's other half (hysteresis on the side)."""
        c = self.config
        bx, by = ball if ball is not None else (0.0, 0.0)
        if by > c.supporter_switch:
            self.supporter_side = -1.0
        elif by < -c.supporter_switch:
            self.supporter_side = 1.0
        side = self.supporter_side if k == 0 else -self.supporter_side
        limit = self.side_limit
        lo, hi = c.supporter_x_range
        x = bx - c.supporter_back
        x = lo if x < lo else (hi if x > hi else x)
        y = by + side * c.supporter_side
        y = -limit if y < -limit else (limit if y > limit else y)
        return self.area.field_target(x, y)

    def spot(self, role: Role, ball: tuple[float, float] | None, k: int = 0) -> tuple[float, float]:
        """The spot of ``role`` (the attacker's is the ball)."""
        if role == GOALIE:
            return self.goalie(ball)
        if role == DEFENDER:
            return self.defender(ball, k)
        if role == SUPPORTER:
            return self.supporter(ball, k)
        return ball if ball is not None else (0.0, 0.0)


class RoleAssigner:
    """One robot's view of who plays which role.

    Args:
        config: Role constants.
        robot: Walk limits (for time estimates).
        field: Field map.
        index: The robot's index in its team (0 is the goalie).
        team_size: Robots per team.

    Attributes:
        role: The role chosen in the last :meth:`assign`.
        etas: The last time-to-ball estimates, ``{team index: seconds}`` (``UNIDENTIFIED`` and up
            for unidentified teammates seen by the camera).
    """

    def __init__(self, config: RoleConfig, robot: RobotSpec, field: FieldSpec, index: int, team_size: int) -> None:
        self.config = config
        self.robot = robot
        self.field = field
        self.index = index
        self.team_size = team_size
        self.role = self._static_role()
        self._period = config.update_period  # s; read in every frame, looked up once
        self._players: list[tuple[float, int, float, float]] = []
        self.last_attacker: int | None = None
        self._since = math.inf
        # The other field players' team indices (the goalie never takes a field role).
        self._field_mates = tuple(i for i in range(1, team_size) if i != index)
        home = {i: (float(DEFENDING[i][0]), float(DEFENDING[i][1])) for i in range(min(team_size, len(DEFENDING)))}
        # Per other field player: its index and the kick-off spot it is assumed at when silent.
        self._unheard_spots = tuple((i, *home.get(i, (0.0, 0.0))) for i in self._field_mates)
        # What eta() and _contenders() read, looked up once: they run at every assignment.
        self._eta_constants = (robot.max_forward, robot.max_turn, config.behind_penalty, config.confidence_penalty)
        self._contender_constants = (config.attacker_bonus, config.teammate_max_age, config.unknown_time,
                                     config.no_ball_penalty, config.unheard_penalty, config.seen_teammate_radius ** 2)

    def reset(self) -> None:
        """Back to the role by index."""
        self.role = self._static_role()
        self._players = []
        self.last_attacker = None
        self._since = math.inf

    @property
    def etas(self) -> dict[int, float]:
        """The last time-to-ball estimates, ``{team index: seconds}`` (see the class attributes)."""
        return {p[1]: p[0] for p in self._players}

    def _static_role(self) -> Role:
        if self.team_size == 1:
            return ATTACKER
        if self.index == 0:
            return GOALIE
        if self.index == 1:
            return ATTACKER
        return other_roles(self.team_size - 2)[self.index - 2]

    def eta(self, x: float, y: float, theta: float | None, confidence: float, bx: float, by: float) -> float:
        """Estimated time for a robot at ``(x, y, theta)`` to reach the ball at ``(bx, by)`` (s)."""
        speed, turn_rate, behind_penalty, confidence_penalty = self._eta_constants
        dx, dy = bx - x, by - y
        t = math.hypot(dx, dy) / speed
        if theta is not None:
            # wrap() and clip() written out: eta runs for every contender at every assignment.
            t += abs(math.remainder(math.atan2(dy, dx) - theta, _TWO_PI)) / turn_rate
        if x > bx:
            t += behind_penalty
        trust = 0.0 if confidence < 0.0 else (1.0 if confidence > 1.0 else confidence)
        return t + (1.0 - trust) * confidence_penalty

    def assign(self, f: Frame, spots: RoleSpots, dt: float | None = None) -> Role:
        """Choose the role from the belief (and the teammates' reports in it).

        Args:
            f: This frame's belief.
            spots: The role spots (supporter and defender split by distance to them).
            dt: Time since the last call (s). Roles are re-assigned every ``update_period`` (the
                reports they rest on arrive a few times a second); in between the last role stands.
                ``None`` re-assigns now.
        """
        if dt is not None:
            self._since += dt
            if self._since + 1e-9 < self._period:
                return self.role
        self._since = 0.0
        if self.team_size == 1:
            self.role = ATTACKER
            return self.role
        if self.index == 0:
            self.role = GOALIE
            return self.role
        players = self._players = self._contenders(f)
        # The least (eta, index): indices are unique, so the whole tuples order as their first two items.
        attacker = min(players)[1]
        self.last_attacker = attacker
        if attacker == self.index:
            self.role = ATTACKER
        else:
            self.role = self._other_role(players, attacker, spots, (f.bx, f.by) if f.ball_valid else None)
        return self.role

    def _contenders(self, f: Frame) -> list[tuple[float, int, float, float]]:
        """``(eta, index, x, y)`` of every field player that may take a role, the attacker bonus applied.

        Hysteresis: the bonus goes to whoever this robot found to be the attacker last frame, not to
        itself, so robots with the same information give it to the same robot and still agree.
        """
        eta = self.eta
        bonus, max_age, unknown_time, no_ball_penalty, unheard_penalty, r2 = self._contender_constants
        valid, bx, by = f.ball_valid, f.bx, f.by
        me, last = self.index, self.last_attacker
        e = eta(f.x, f.y, f.theta, f.confidence, bx, by) if valid else unknown_time
        players = [(e - bonus if me == last else e, me, f.x, f.y)]
        append = players.append
        for slot, tx, ty, tth, confidence, age, _, mate_ball in f.teammates:
            tid = slot if slot < me else slot + 1  # teammate_id(), written out
            if tid == 0 or age > max_age:
                continue
            if mate_ball is not None:
                e = eta(tx, ty, tth, confidence, mate_ball[0], mate_ball[1])
            elif valid:
                e = eta(tx, ty, tth, confidence, bx, by) + no_ball_penalty
            else:
                e = unknown_time
            e += age
            append((e - bonus if tid == last else e, tid, tx, ty))
        # players[1:heard] are the teammates heard from.
        heard = len(players)
        if heard <= len(self._field_mates):  # a field player was not heard from
            heard_ids = [p[1] for p in players]
            for tid, hx, hy in self._unheard_spots:
                if tid in heard_ids:
                    continue
                e = eta(hx, hy, None, 1.0, bx, by) + unheard_penalty if valid else unknown_time
                append((e - bonus if tid == last else e, tid, hx, hy))
        if valid and f.mates_seen:
            # Teammates the camera sees that no report explains: silent teammates, wherever they are.
            reports = players[1:heard]
            for k, (mx, my) in enumerate(f.mates_seen):
                for _, _, hx, hy in reports:
                    if (mx - hx) ** 2 + (my - hy) ** 2 < r2:
                        break
                else:
                    e = eta(mx, my, None, 1.0, bx, by)
                    tid = UNIDENTIFIED + k
                    append((e - bonus if tid == last else e, tid, mx, my))
        return players

    def _other_role(self, players: list[tuple[float, int, float, float]], attacker: int, spots: RoleSpots,
                    ball: tuple[float, float] | None) -> Role:
        """This robot's role when another one attacks.

        The players other than the attacker split the remaining roles by least total walking
        distance to their spots.
        """
        # Plain loops, not comprehensions: for a handful of items they cost less on Python 3.11.
        rest = []
        for p in players:
            if p[1] != attacker and p[1] < UNIDENTIFIED:
                rest.append(p)
        rest.sort(key=_INDEX)
        del rest[self.team_size - 2:]
        n = len(rest)
        roles, kinds, assignments = _OTHER_ROLE_TABLES[n]
        # Walking distance of player i to target j, once, at [i * n + j] (filled target by target);
        # each assignment adds its players' distances up in target order.
        hypot = math.hypot
        walk = [0.0] * (n * n)
        for j, (is_supporter, k) in enumerate(kinds):
            tx, ty = spots.supporter(ball, k) if is_supporter else spots.defender(ball, k)
            cell = j
            for _, _, px, py in rest:
                walk[cell] = hypot(px - tx, py - ty)
                cell += n
        best, best_cost = None, math.inf
        for perm, cells in assignments:
            cost = 0.0
            for cell in cells:
                cost += walk[cell]
            if cost < best_cost - 1e-9:
                best, best_cost = perm, cost
        for j, i in enumerate(best or ()):
            if rest[i][1] == self.index:
                return roles[j]
        return roles[-1] if roles else DEFENDER
