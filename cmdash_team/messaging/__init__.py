"""Team messaging: the message each robot broadcasts to its teammates and its binary encoding.

See :mod:`cmdash_team.messaging.message` for the byte layout. The radio that carries the bytes
(latency, loss, rate budget) belongs to the simulator, not to the robot.
"""

from cmdash_team.messaging.message import (
    DEFAULT_MESSAGE_CONFIG,
    VERSION,
    BallReport,
    Intent,
    MessageConfig,
    Received,
    RobotReport,
    Role,
    TeamMessage,
    decode,
    encode,
    encoded_size,
    receive,
)

__all__ = [
    "DEFAULT_MESSAGE_CONFIG",
    "VERSION",
    "BallReport",
    "Intent",
    "MessageConfig",
    "Received",
    "RobotReport",
    "Role",
    "TeamMessage",
    "decode",
    "encode",
    "encoded_size",
    "receive",
]
