"""Matches between policies: play one, record and replay it, run round-robin tournaments, rate.

- :func:`play_match` plays one match (:class:`MatchResult`: score, events, possession, shots,
  collisions, per-robot stats); ``record=PATH`` also writes a :class:`Replay`.
- :func:`resimulate` and :func:`render_replay` re-run a replay bit-exactly and draw it.
- :func:`tournament` runs a resumable round-robin on worker processes or Ray and writes the
  table, Elo-scale ratings with 95 % intervals and plots.
"""

from policies.arena.match import MatchResult, MatchStats, TeamSpec, play_match, resolve_team, truth_hash
from policies.arena.replay import Replay, ReplayError, render_replay, resimulate
from policies.arena.tournament import TournamentError, TournamentResult, tournament

__all__ = [
           "MatchResult",
           "MatchStats",
           "Replay",
           "ReplayError",
           "TeamSpec",
           "TournamentError",
           "TournamentResult",
           "play_match",
           "render_replay",
           "resimulate",
           "resolve_team",
           "tournament",
           "truth_hash",
]
