"""Recording rendered frames: animated GIFs written with Pillow.

Frames come from :meth:`envs.soccer.render.Renderer.draw` (``(H, W, 3)`` uint8). A GIF holds at
most 256 colours per frame and browsers slow down frames shorter than 20 ms, so :func:`write_gif`
quantizes every frame to one shared palette (the top-down view has few colours, and a shared
palette stops colours flickering between frames) and drops frames above ``max_fps``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def write_gif(
    frames: list[np.ndarray],
    path: str | Path,
    fps: float,
    *,
    max_fps: float = 25.0,
    colours: int = 64,
    loop: int = 0,
) -> Path:
    """Write frames as an animated GIF.

    Args:
        frames: ``(H, W, 3)`` uint8 RGB frames, in order. Frames of different sizes are padded
            with black at the bottom and right to the largest size.
        path: Output file; missing parent directories are created.
        fps: Frames per second of ``frames`` (the rate they were captured at).
        max_fps: The GIF shows at most this many frames per second: above it, every k-th frame is
            kept (k = ``ceil(fps / max_fps)``) and each shown frame lasts k / fps seconds, so the
            playback speed stays real time.
        colours: Size of the shared palette (2..256); fewer colours make smaller files.
        loop: Times to loop; 0 loops forever.

    Returns:
        The path written.

    Raises:
        ValueError: If there are no frames, a frame is not ``(H, W, 3)`` uint8, or ``fps``,
            ``max_fps`` or ``colours`` are out of range.
    """
    from PIL import Image

    if not frames:
        raise ValueError("write_gif needs at least one frame")
    if not (fps > 0 and math.isfinite(fps)):
        raise ValueError(f"fps must be positive and finite, got {fps}")
    if not (max_fps > 0 and math.isfinite(max_fps)):
        raise ValueError(f"max_fps must be positive and finite, got {max_fps}")
    if not 2 <= colours <= 256:
        raise ValueError(f"colours must be in 2..256, got {colours}")
    for i, f in enumerate(frames):
        a = np.asarray(f)
        if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
            raise ValueError(f"frame {i} must be (H, W, 3) uint8, got {a.shape} {a.dtype}")

    stride = max(1, math.ceil(fps / max_fps - 1e-9))
    kept = [np.asarray(f) for f in frames[::stride]]
    h = max(f.shape[0] for f in kept)
    w = max(f.shape[1] for f in kept)
    if any(f.shape[:2] != (h, w) for f in kept):
        padded = []
        for f in kept:
            p = np.zeros((h, w, 3), dtype=np.uint8)
            p[: f.shape[0], : f.shape[1]] = f
            padded.append(p)
        kept = padded

    # One palette from a sample of frames side by side, so rare colours (the ball, a marker)
    # that appear in only some frames still get a palette entry.
    sample_idx = np.unique(np.linspace(0, len(kept) - 1, num=min(len(kept), 8)).round().astype(int))
    sample = np.concatenate([kept[i][::2, ::2] for i in sample_idx], axis=1)
    palette_img = Image.fromarray(np.ascontiguousarray(sample)).quantize(
        colors=colours, method=Image.Quantize.MEDIANCUT
    )
    images = [
        Image.fromarray(np.ascontiguousarray(f)).quantize(palette=palette_img, dither=Image.Dither.NONE)
        for f in kept
    ]
    duration_ms = max(20, round(1000.0 * stride / fps))

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(
        out,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=duration_ms,
        loop=loop,
        optimize=False,
        disposal=1,
    )
    return out
