"""Vision: from a camera frame to percepts (ball, robots, landmarks, field-line points).

``percepts`` defines what every vision source produces; the simulator's geometric camera and
the pixel pipeline both yield :class:`~cmdash_team.vision.percepts.Percepts`.
"""

from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, TEAM_UNKNOWN, Percepts

__all__ = ["Percepts", "TEAM_RED", "TEAM_BLUE", "TEAM_UNKNOWN"]
