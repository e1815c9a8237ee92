"""soccer_v0: two teams of Sony AIBO ERS-7 robots play the 2007 RoboCup Four-Legged League game.

Env card
========

========================  ==============================================================
Import                    ``from envs import soccer_v0``
Actions                   Continuous (``action_mode="motion"``) or Discrete (``"skills"``)
Parallel API              Yes (native); AEC through ``pettingzoo.utils.parallel_to_aec``
Manual control            No
Agents                    ``red_0 .. red_{k-1}, blue_0 .. blue_{k-1}``; ``*_0`` is the goalie
Number of agents          ``2 * team_size`` (default 8), constant for the whole episode
Action shape              ``(7 + comm_dim,)``
Action values             ``[-1, 1]`` (float32)
Observation shape         depends on ``obs_mode`` (see ``env.layout(agent).describe()``)
Observation values        float32 Box with documented per-block bounds
State shape               ``env.state_space`` (ground truth, field frame)
========================  ==============================================================

The field is 5.4 x 3.6 m inside the lines on a 6.0 x 4.0 m carpet, with walls just beyond it so
nothing leaves the world. The origin is the centre spot and +x points to the sky-blue goal that the
blue team defends; red defends the yellow goal at -x. Every robot sees the game only through its own
camera cone (56.9 x 45.2 deg, head pan +-88 deg), with noise, misses and occlusion by robots.

Arguments (keyword-only; an unknown one raises ``TypeError``)
------------------------------------------------------------
- ``team_size`` (1..5, default 4): robots per team.
- ``obs_mode`` (default ``"belief"``):
  ``"pixels"`` (a ``Dict`` of the 160 x 208 uint8 segmented image, values ``cmdash_team.field.Colour``,
  and the ``vector`` of game state and own sensors), ``"belief"`` (the robot's own stack: Monte Carlo localization from odometry and landmarks, the
  world model of robots and ball, teammates' reports over the radio; in the team frame, see
  :mod:`cmdash_team.belief`), ``"detections"`` (this frame's camera detections in the robot frame,
  own sensors, game state) or ``"state"`` (normalized ground truth seen from the agent's team, which
  always attacks +x). A dict maps team names or agents to modes, e.g. ``{"red": "belief", "blue": "state"}``.
- ``vision`` (default ``"geometric"``): how cameras see. ``"geometric"`` computes detections from the
  scene geometry with a recognition, noise and false-positive model fitted to the pixel pipeline
  (``cmdash-team calibrate-camera``; the committed file ``envs/soccer/data/geometric_camera.json``).
  ``"pixels"`` renders every robot's colour-segmented camera image and runs the CMDash'07 detectors
  on it (``imaging=ImagingConfig(...)``, ``detector=VisionConfig(...)``); in belief mode it measured
  59 % of ``"geometric"``'s speed (``cmdash-team bench``: 1,402 against 2,387 steps/s).
- ``action_mode`` (default ``"motion"``): the motion action below, or ``"skills"``: ``Discrete(7)``, the
  index of a CMDash skill (go_to_ball, dodge_and_shoot, kick_to_goal, pass, go_to_role_position,
  search_ball, block_goal; :mod:`cmdash_team.behaviors.skills`) that the env runs for the frame on
  the robot's own belief. A dict per team or agent mixes the two; skills need ``comm_dim=0``.
- ``comm_dim`` (default 0): learned message floats appended to the action; the radio carries them to
  teammates (same latency, loss and budget as the robots' own messages) and the observation gains
  the latest vector received from each teammate (block ``comm``).
- ``half_duration_s`` (default 600), ``halves`` (default 2): length of the game.
- ``end_on_goal`` (default False): end the episode at the first goal instead of restarting with a kick-off.
- ``max_cycles`` (default: 1.5 x the game's frames + 300): truncate all agents after this many steps.
- ``render_mode``: ``None``, ``"human"`` or ``"rgb_array"``.
- ``field``, ``robot``: the field map and robot spec (``cmdash_team.field``, ``cmdash_team.robot``).
- ``physics``, ``referee``, ``camera``, ``odometry``, ``rewards``: one frozen config dataclass each
  (``envs.soccer.config``); vary them with ``dataclasses.replace``. Every rule can be switched off in
  ``RefereeConfig``. ``radio`` (``envs.soccer.radio.RadioConfig``: 50 ms latency, 10 % loss, 5
  messages/s, 128 bytes), ``localization`` (``cmdash_team.localization.LocalizationConfig``: method
  ``"sensor_resetting"``, ``"mcl"`` or ``"augmented"``) and ``stack`` (``cmdash_team.stack.StackConfig``,
  or a dict per team or agent, e.g. the simple world model for one team).

Motion action (float32, [-1, 1])
--------------------------------
``[forward, sideways, turn, head_pan, kick, kick_type, grab, comm...]``: walk as fractions of the
fast-walk limits (0.41 m/s forward, 0.29 back, 0.20 sideways, 3.7 rad/s), head pan as a fraction of
88 deg, ``kick > 0.5`` fires a kick (``kick_type`` < -1/3 right head kick, > 1/3 left head kick, else
forward), ``grab > 0`` takes and holds the ball under the chin. See :mod:`envs.soccer.actions`.

Rewards
-------
+1 for every robot of the scoring team and -1 for the conceding team, per goal. Optional shaping
terms (``RewardConfig``) are reported, weighted, in ``infos[agent]["reward_terms"]``; the rule
events of the step (goal, kick, grab, ball_out, penalty, reentry, ...) are in ``infos[agent]["events"]``.

Episode end
-----------
All agents terminate together when the game is finished (after the last half, or at the first goal
with ``end_on_goal``), and truncate together at ``max_cycles``. A penalized robot stays an agent:
its actions are ignored and its observation says it is penalized.

Reset options
-------------
``{"positions": {agent: (x, y, theta)}, "ball": (x, y), "ball_velocity": (vx, vy),
"kickoff": "red"|"blue", "game_state": "initial"|"ready"|"set"|"playing"}``. Placing robots or
the ball starts the game in ``"playing"`` unless ``game_state`` says otherwise.

Extras on ``env.unwrapped``: ``state()``, ``truth()``, ``place(agent, pose)``, ``percepts(agent)``,
``show_camera(agent)`` (render that robot's camera image beside the field),
``layout(agent)``, ``stack(agent)`` (for robots in ``belief`` mode: ``pose_estimate``, ``confidence``,
``particles``, ``world_model`` with ``robots`` and ``ball``).

Version history
---------------
- v0: first release: physics, referee, geometric cameras, ``belief``, ``detections`` and ``state``
  observations, the team radio and learned communication.
"""

from __future__ import annotations

from pettingzoo.utils import parallel_to_aec

from envs.soccer.env import SoccerEnv


def parallel_env(**kwargs) -> SoccerEnv:
    """The native parallel env."""
    return SoccerEnv(**kwargs)


def raw_env(**kwargs):
    """The AEC env built from the parallel one (physics still advances once per cycle)."""
    return parallel_to_aec(SoccerEnv(**kwargs))


def env(**kwargs):
    """The AEC env (``parallel_to_aec`` already enforces the call order)."""
    return raw_env(**kwargs)


__all__ = ["SoccerEnv", "env", "parallel_env", "raw_env"]
