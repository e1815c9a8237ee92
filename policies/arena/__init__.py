"""Matches between policies: play one, record it, summarize it."""

from policies.arena.match import MatchResult, TeamSpec, play_match, resolve_team

__all__ = ["MatchResult", "TeamSpec", "play_match", "resolve_team"]
