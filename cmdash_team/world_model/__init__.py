"""The world model (CMDash'07 report section 4): robot models, velocities, the ball, teammates.

:class:`WorldModel` is the entry point: one per robot, updated once per camera frame with the pose
estimate, the percepts and the team messages received. Its ``robots`` are the section 4.1 models
(:class:`RobotModel`), its ``ball`` the own ball filter (:class:`BallModel`), and its queries
(:meth:`WorldModel.best_ball`, :meth:`WorldModel.robot_estimates`, ...) walk the prioritized
estimate hierarchy.
"""

from cmdash_team.world_model.ball import BallModel, roll
from cmdash_team.world_model.config import ROBOT_MODEL_MODES, WorldModelConfig
from cmdash_team.world_model.estimates import Estimate, Source, TeammateInfo
from cmdash_team.world_model.robot_models import RobotModel
from cmdash_team.world_model.store import WorldArrays
from cmdash_team.world_model.view import ViewWedge
from cmdash_team.world_model.world_model import WorldModel, update_world_models

__all__ = [
    "ROBOT_MODEL_MODES",
    "BallModel",
    "Estimate",
    "RobotModel",
    "Source",
    "TeammateInfo",
    "ViewWedge",
    "WorldArrays",
    "WorldModel",
    "WorldModelConfig",
    "roll",
    "update_world_models",
]
