"""Vision: from a camera frame to percepts (ball, robots, landmarks, field-line points).

``percepts`` defines what every vision source produces; the simulator's geometric camera and
the pixel pipeline both yield :class:`~cmdash_team.vision.percepts.Percepts`.

The pixel pipeline (CMDash'07's vision): :mod:`~cmdash_team.vision.grid` (the reduced image),
:mod:`~cmdash_team.vision.cmvision` (runs and regions), :mod:`~cmdash_team.vision.robots` (the
report's robot detector), :mod:`~cmdash_team.vision.objects` (ball, goals, beacons, lines),
:mod:`~cmdash_team.vision.detector` (``perceive`` and ``VisionDetector``),
:mod:`~cmdash_team.vision.colour_table` (YUV -> class) and :mod:`~cmdash_team.vision.figures`.
Those names are loaded on first use, so importing ``Percepts`` stays cheap.
"""

from cmdash_team.vision.percepts import TEAM_BLUE, TEAM_RED, TEAM_UNKNOWN, Percepts

__all__ = ["TEAM_BLUE", "TEAM_RED", "TEAM_UNKNOWN", "Percepts", "VisionConfig", "VisionDetector", "perceive"]


def __getattr__(name: str):
    # Lazy: the pipeline pulls in numba, which the many users of Percepts do not need.
    if name in ("perceive", "VisionDetector", "VisionConfig"):
        from cmdash_team.vision import detector

        return getattr(detector, name)
    raise AttributeError(f"module 'cmdash_team.vision' has no attribute {name!r}")
