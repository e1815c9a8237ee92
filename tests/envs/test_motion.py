"""The motor side's odometry against its formula written with numpy."""

import numpy as np

from cmdash_team.robot import RobotSpec
from envs.soccer.config import OdometryConfig, PhysicsConfig
from envs.soccer.motion import MotorSystem


def _odometry_formula(walk, active, dt, o, noise):
    bias = 1.0 + np.array([o.systematic_forward, o.systematic_sideways, o.systematic_turn])
    d = walk * dt * bias
    trans = np.hypot(d[:, 0], d[:, 1])
    rot = np.abs(d[:, 2])
    moving = ((trans > 0) | (rot > 0)).astype(float)
    sd = np.stack([o.noise_translation * trans + o.noise_floor_translation * moving] * 2
                  + [o.noise_rotation * rot + o.noise_floor_rotation * moving], axis=1)
    return np.where(active[:, None], d + sd * noise, 0.0)


def test_odometry_is_the_biased_walk_with_the_generators_normals_bit_for_bit():
    robot, odo = RobotSpec(), OdometryConfig()
    motor = MotorSystem(8, robot, PhysicsConfig(), odo)
    rng, twin = np.random.default_rng(3), np.random.default_rng(3)
    draw = np.random.default_rng(4)
    for _ in range(300):
        walk = draw.uniform(-0.4, 0.4, (8, 3))
        walk[draw.random(8) < 0.3] = 0.0
        active = draw.random(8) < 0.8
        motor.walk[:] = walk
        got = motor.update_odometry(active, rng)
        want = _odometry_formula(walk, active, robot.frame_dt, odo, twin.standard_normal((8, 3)))
        assert got.tobytes() == want.tobytes()
    assert rng.bit_generator.state == twin.bit_generator.state
    # A new Generator (a copied env's) is drawn from, not the old one's addresses.
    other, other_twin = np.random.default_rng(9), np.random.default_rng(9)
    got = motor.update_odometry(active, other)
    want = _odometry_formula(walk, active, robot.frame_dt, odo, other_twin.standard_normal((8, 3)))
    assert got.tobytes() == want.tobytes()
    assert rng.bit_generator.state == twin.bit_generator.state


def test_walk_fractions_follow_every_change_of_the_walk():
    robot = RobotSpec()
    motor = MotorSystem(8, robot, PhysicsConfig(), OdometryConfig())
    limits = np.array([robot.max_forward, robot.max_sideways, robot.max_turn])
    draw = np.random.default_rng(5)

    def formula():
        return np.max(np.abs(motor.walk) / limits, axis=1)

    poses = np.zeros((8, 3))
    for _ in range(40):
        motor.command(draw.uniform(-1, 1, (8, 7)), np.ones(8, dtype=bool), -1, poses)
        assert np.array_equal(motor.walk_fractions(), formula())
        motor.stop_removed(draw.random(8) < 0.8)
        assert np.array_equal(motor.walk_fractions(), formula())
    motor.kick_velocity(int(np.argmax(formula())), 0.0, poses[0], draw)
    assert np.array_equal(motor.walk_fractions(), formula())
    motor.reset()
    assert not motor.walk_fractions().any()
