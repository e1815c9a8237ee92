"""Evaluate a policy against fixed opponents over seeded matches: win rate and goal difference.

Every evaluation uses the same seeds (``seeds``) for every model and checkpoint, and the
evaluated team plays red on even-indexed seeds and blue on odd ones, so both attack directions
count equally and two models are compared on the same games.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from policies.arena.match import TeamSpec, play_match
from policies.registry import make

#: Two-sided 97.5 % quantiles of Student's t for 1..30 degrees of freedom (95 % intervals
#: with few seeds; scipy is not a dependency).
T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
        2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
        2.045, 2.042)


def t_quantile(dof: int) -> float:
    """The 97.5 % quantile of Student's t with ``dof`` degrees of freedom (normal beyond 30)."""
    if dof < 1:
        return float("nan")
    return T975[dof - 1] if dof <= len(T975) else 1.96


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """Mean and half-width of its 95 % t-interval (``nan`` half-width for fewer than 2 values)."""
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    m = sum(values) / n
    if n < 2:
        return m, float("nan")
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    return m, t_quantile(n - 1) * sd / math.sqrt(n)


def action_mode_kwargs(mine: str, theirs: str, mine_red: bool) -> dict[str, Any]:
    """The ``action_mode`` argument of a match between teams writing ``mine`` and ``theirs`` actions.

    Nothing for two motion teams (the env's default), the one mode when both agree, and a map of
    team to mode when they differ (a skills model against a motion opponent).
    """
    if mine == theirs:
        return {} if mine == "motion" else {"action_mode": mine}
    red, blue = (mine, theirs) if mine_red else (theirs, mine)
    return {"action_mode": {"red": red, "blue": blue}}


def _action_mode(spec: TeamSpec) -> str:
    if isinstance(spec, str):
        return make(spec).action_mode
    return getattr(spec, "action_mode", "motion")


@dataclass
class EvalResult:
    """Matches of one policy against one opponent.

    Attributes:
        opponent: Opponent policy name.
        matches: Matches played.
        wins: Matches won.
        draws: Matches drawn.
        losses: Matches lost.
        win_rate: Wins / matches (a draw counts as half a win in ``points_rate`` only).
        points_rate: (wins + draws / 2) / matches.
        goals_for: Goals scored in all matches.
        goals_against: Goals conceded in all matches.
        goal_diff: Mean goal difference per match.
        goal_diff_ci: Half-width of the 95 % t-interval of the per-match goal difference.
    """

    opponent: str
    matches: int
    wins: int
    draws: int
    losses: int
    win_rate: float
    points_rate: float
    goals_for: int
    goals_against: int
    goal_diff: float
    goal_diff_ci: float

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def evaluate(policy: TeamSpec, opponent: str, seeds: Sequence[int], **env_kwargs: Any) -> EvalResult:
    """Play ``policy`` against ``opponent`` once per seed, alternating colours.

    Args:
        policy: The evaluated team (a Policy instance, e.g. an :class:`~policies.learned.SB3Policy`,
            or a policy name).
        opponent: The opponent's policy name.
        seeds: Match seeds; the evaluated team is red on even positions, blue on odd ones.
        **env_kwargs: Passed to :func:`~policies.arena.match.play_match` (``half_duration_s``,
            ``halves``, ``comm_dim``, ``team_size``, ...); ``action_mode`` is set from the two
            teams' policies (see :func:`action_mode_kwargs`).
    """
    if not seeds:
        raise ValueError("evaluate needs at least one seed")
    wins = draws = losses = gf = ga = 0
    diffs: list[float] = []
    my_mode, their_mode = _action_mode(policy), _action_mode(opponent)
    for k, seed in enumerate(seeds):
        red_side = k % 2 == 0
        res = play_match(policy if red_side else opponent, opponent if red_side else policy, seed=int(seed),
                         **env_kwargs, **action_mode_kwargs(my_mode, their_mode, red_side))
        mine, theirs = ("red", "blue") if red_side else ("blue", "red")
        f, a = res.score[mine], res.score[theirs]
        gf += f
        ga += a
        diffs.append(float(f - a))
        if f > a:
            wins += 1
        elif f == a:
            draws += 1
        else:
            losses += 1
    n = len(seeds)
    gd, ci = mean_ci(diffs)
    return EvalResult(opponent=opponent, matches=n, wins=wins, draws=draws, losses=losses, win_rate=wins / n,
                      points_rate=(wins + 0.5 * draws) / n, goals_for=gf, goals_against=ga, goal_diff=gd,
                      goal_diff_ci=ci)
