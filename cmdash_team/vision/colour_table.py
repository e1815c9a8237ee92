"""The colour lookup table that turns YUV pixels into symbolic colours, as CMVision's threshold
table does on the AIBO.

The table is indexed by the top ``bits`` bits of Y, U and V. Each cell holds the class whose
prototype colour is nearest (in a metric that weights brightness less than chroma, because the
lighting changes brightness most), or UNKNOWN when no prototype is within ``max_distance``. The
robot's software owns the table; the simulator's camera produces the YUV pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cmdash_team.field import Colour

#: Nominal surface colours (RGB reflectance, 0..255 under the reference light) of each class.
NOMINAL_RGB: dict[Colour, tuple[int, int, int]] = {
    Colour.GREEN: (40, 150, 50),
    Colour.WHITE: (235, 235, 235),
    Colour.ORANGE: (250, 120, 20),
    Colour.YELLOW: (235, 220, 30),
    Colour.SKYBLUE: (90, 180, 240),
    Colour.PINK: (250, 110, 190),
    Colour.RED: (210, 30, 40),
    Colour.BLUE: (22, 26, 62),  # the dark blue uniform: close to black, as the report found
    Colour.BLACK: (25, 25, 28),
}

#: The prototypes the table was calibrated with: the surfaces as seen under the brightest
#: light. Blue was only classifiable on well-lit uniforms, so its prototype is a brighter blue
#: than the uniform usually shows, and most uniform pixels fall nearer to black.
CALIBRATION_RGB: dict[Colour, tuple[int, int, int]] = {**NOMINAL_RGB, Colour.BLUE: (40, 55, 140)}


def rgb_to_yuv(rgb: np.ndarray) -> np.ndarray:
    """Full-range BT.601 YCbCr (the AIBO's YUV) of RGB values, as float64 ``(..., 3)``."""
    rgb = np.asarray(rgb, dtype=np.float64)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    y = 0.299 * r + 0.587 * g + 0.114 * b
    u = 128.0 - 0.168736 * r - 0.331264 * g + 0.5 * b
    v = 128.0 + 0.5 * r - 0.418688 * g - 0.081312 * b
    return np.stack([y, u, v], axis=-1)


@dataclass(frozen=True)
class ColourTableConfig:
    """How the table is built.

    Attributes:
        bits: Bits of each channel that index the table (6 -> 64^3 cells).
        y_weight: Weight of brightness in the distance, relative to chroma.
        max_distance: Cells farther than this from every prototype are UNKNOWN (YUV units).
        prototypes: Class -> RGB colour the class was calibrated with.
    """

    bits: int = 6
    y_weight: float = 0.35
    max_distance: float = 60.0
    prototypes: dict = field(default_factory=lambda: dict(CALIBRATION_RGB))


class ColourTable:
    """A YUV -> class lookup table.

    Args:
        config: How to build the table.
    """

    def __init__(self, config: ColourTableConfig | None = None) -> None:
        self.config = config or ColourTableConfig()
        cfg = self.config
        n = 1 << cfg.bits
        step = 256 // n
        centres = (np.arange(n) * step + step / 2.0)
        yy, uu, vv = np.meshgrid(centres, centres, centres, indexing="ij")
        cells = np.stack([yy, uu, vv], axis=-1).reshape(-1, 3)
        classes = np.array([int(c) for c in cfg.prototypes], dtype=np.uint8)
        protos = rgb_to_yuv(np.array(list(cfg.prototypes.values()), dtype=np.float64))
        w = np.array([cfg.y_weight, 1.0, 1.0])
        d = np.sqrt((((cells[:, None, :] - protos[None, :, :]) * w) ** 2).sum(axis=-1))
        best = d.argmin(axis=1)
        table = classes[best]
        table[d[np.arange(len(cells)), best] > cfg.max_distance] = Colour.UNKNOWN
        self.table = table.reshape(n, n, n)
        self._shift = 8 - cfg.bits

    def classify(self, yuv: np.ndarray) -> np.ndarray:
        """Classes of ``(..., 3)`` uint8 YUV pixels."""
        yuv = np.asarray(yuv)
        if yuv.dtype != np.uint8 or yuv.shape[-1] != 3:
            raise ValueError(f"YUV pixels must be uint8 with 3 channels, got {yuv.dtype} {yuv.shape}")
        s = self._shift
        return self.table[yuv[..., 0] >> s, yuv[..., 1] >> s, yuv[..., 2] >> s]
