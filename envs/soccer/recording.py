"""Recording rendered frames: animated GIFs written with Pillow.

Frames come from :meth:`envs.soccer.render.Renderer.draw` (``(H, W, 3)`` uint8). A GIF holds at
most 256 colours per frame and browsers slow down frames shorter than 20 ms, so frames are
quantized to one shared palette (the top-down view has few colours, and a shared palette stops
colours flickering between frames) and frames above ``max_fps`` are dropped.

:func:`write_gif` takes a list of frames; :class:`GifRecorder` takes them one at a time and keeps
only the 1-byte-per-pixel quantized frames it will write, so a long match does not hold every RGB
frame in memory.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

#: Frames sampled (spread over the first ones kept) to build the shared palette.
PALETTE_SAMPLE_FRAMES = 8


def _check_frame(frame: np.ndarray, i: int) -> np.ndarray:
    a = np.asarray(frame)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ValueError(f"frame {i} must be (H, W, 3) uint8, got {a.shape} {a.dtype}")
    return a


class GifRecorder:
    """Collects frames one at a time and writes them as an animated GIF on :meth:`close`.

    Args:
        path: Output file; missing parent directories are created.
        fps: Frames per second of the frames passed to :meth:`add` (the rate they are captured at).
        max_fps: The GIF shows at most this many frames per second: above it, only every k-th
            added frame is kept (k = ``ceil(fps / max_fps)``) and each shown frame lasts k / fps
            seconds, so playback stays real time. :attr:`stride` is k, so a caller can skip
            drawing frames that would be dropped (:meth:`wants`).
        colours: Size of the shared palette (2..256); fewer colours make smaller files.
        loop: Times to loop; 0 loops forever.

    Raises:
        ValueError: If ``fps``, ``max_fps`` or ``colours`` are out of range.
    """

    def __init__(self, path: str | Path, fps: float, *, max_fps: float = 25.0, colours: int = 64,
                 loop: int = 0) -> None:
        if not (fps > 0 and math.isfinite(fps)):
            raise ValueError(f"fps must be positive and finite, got {fps}")
        if not (max_fps > 0 and math.isfinite(max_fps)):
            raise ValueError(f"max_fps must be positive and finite, got {max_fps}")
        if not 2 <= colours <= 256:
            raise ValueError(f"colours must be in 2..256, got {colours}")
        self.path = Path(path)
        self.fps = float(fps)
        self.colours = int(colours)
        self.loop = int(loop)
        #: Only every ``stride``-th added frame is kept.
        self.stride = max(1, math.ceil(self.fps / max_fps - 1e-9))
        #: How long each kept frame shows (ms); GIF timing has 10 ms steps, at least 20 ms.
        self.duration_ms = max(20, round(1000.0 * self.stride / self.fps))
        self._added = 0
        self._pending: list[np.ndarray] = []  # RGB frames kept before the palette exists
        self._images: list[Any] = []  # quantized frames
        self._palette: Any = None
        self._size: tuple[int, int] | None = None  # (H, W) of the frames

    def __len__(self) -> int:
        """Number of frames the GIF will hold so far."""
        return len(self._images) + len(self._pending)

    def wants(self) -> bool:
        """Whether the next :meth:`add` keeps its frame (so the caller need not draw it otherwise)."""
        return self._added % self.stride == 0

    def skip(self) -> None:
        """Count a captured frame that the caller did not draw because :meth:`wants` was False."""
        if self.wants():
            raise ValueError("skip() called for a frame the GIF keeps; draw it and add() it instead")
        self._added += 1

    def add(self, frame: np.ndarray) -> None:
        """Add the next captured frame (kept or dropped by the stride).

        Raises:
            ValueError: If the frame is not ``(H, W, 3)`` uint8 or is larger than the first frame
                (smaller ones are padded with black at the bottom and right).
        """
        a = _check_frame(frame, self._added)
        if not self.wants():
            self._added += 1
            return
        if self._size is None:
            self._size = (a.shape[0], a.shape[1])
        a = self._fit(a)  # raises before anything changes
        self._added += 1
        if self._palette is None:
            self._pending.append(a.copy())
            if len(self._pending) >= PALETTE_SAMPLE_FRAMES:
                self._flush_pending()
        else:
            self._images.append(self._quantize(a))

    def close(self) -> Path:
        """Write the GIF and return its path.

        Raises:
            ValueError: If no frame was kept.
        """
        if self._pending:
            self._flush_pending()
        if not self._images:
            raise ValueError("a GIF needs at least one frame")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._images[0].save(
            self.path,
            format="GIF",
            save_all=True,
            append_images=self._images[1:],
            duration=self.duration_ms,
            loop=self.loop,
            disposal=1,
        )
        self._images = []
        return self.path

    def _fit(self, a: np.ndarray) -> np.ndarray:
        h, w = self._size  # type: ignore[misc]
        if a.shape[:2] == (h, w):
            return a
        if a.shape[0] > h or a.shape[1] > w:
            raise ValueError(f"frame of {a.shape[:2]} is larger than the first frame's {(h, w)}")
        p = np.zeros((h, w, 3), dtype=np.uint8)
        p[: a.shape[0], : a.shape[1]] = a
        return p

    def _build_palette(self, frames: list[np.ndarray]) -> None:
        from PIL import Image

        # The palette comes from several frames side by side (half resolution is plenty), so
        # colours that show only now and then (the ball, a marker) still get an entry.
        sample = np.concatenate([self._fit(f)[::2, ::2] for f in frames], axis=1)
        self._palette = Image.fromarray(np.ascontiguousarray(sample)).quantize(
            colors=self.colours, method=Image.Quantize.MEDIANCUT
        )

    def _flush_pending(self) -> None:
        self._build_palette(self._pending)
        self._images.extend(self._quantize(f) for f in self._pending)
        self._pending = []

    def _quantize(self, a: np.ndarray) -> Any:
        from PIL import Image

        return Image.fromarray(np.ascontiguousarray(a)).quantize(palette=self._palette, dither=Image.Dither.NONE)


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
    if not frames:
        raise ValueError("write_gif needs at least one frame")
    arrays = [_check_frame(f, i) for i, f in enumerate(frames)]
    rec = GifRecorder(path, fps, max_fps=max_fps, colours=colours, loop=loop)
    kept = arrays[:: rec.stride]
    rec._size = (max(f.shape[0] for f in kept), max(f.shape[1] for f in kept))
    # With every frame at hand, spread the palette sample over the whole clip.
    order = np.unique(np.linspace(0, len(kept) - 1, num=min(len(kept), PALETTE_SAMPLE_FRAMES)).round().astype(int))
    rec._build_palette([kept[i] for i in order])
    for f in arrays:
        rec.add(f)
    return rec.close()


class Mp4Recorder:
    """Writes frames as an H.264 MP4 video as they come (needs the ``video`` extra: imageio-ffmpeg).

    Same interface as :class:`GifRecorder`: :meth:`wants`, :meth:`skip`, :meth:`add`, :meth:`close`.
    Frames are padded with black to even sizes, as the codec needs, and must all have one size.

    Args:
        path: Output file; missing parent directories are created.
        fps: Frames per second of the frames passed to :meth:`add`.
        max_fps: The video keeps at most this many frames per second (every k-th added frame).
        quality: imageio's quality setting, 0 (worst) to 10 (best).

    Raises:
        ValueError: If ``fps`` or ``max_fps`` is not positive.
        RuntimeError: If imageio-ffmpeg is not installed.
    """

    def __init__(self, path: str | Path, fps: float, *, max_fps: float = 30.0, quality: float = 7.0) -> None:
        if not (fps > 0 and math.isfinite(fps)) or not (max_fps > 0 and math.isfinite(max_fps)):
            raise ValueError(f"fps and max_fps must be positive and finite, got {fps} and {max_fps}")
        try:
            import imageio.v2 as imageio
            import imageio_ffmpeg  # noqa: F401 - the ffmpeg binary ships in this package
        except ImportError as exc:
            raise RuntimeError("MP4 output needs the video extra: pip install -e '.[video]'") from exc
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.stride = max(1, math.ceil(fps / max_fps - 1e-9))
        self._writer = imageio.get_writer(self.path, fps=fps / self.stride, codec="libx264", quality=quality,
                                          macro_block_size=1, pixelformat="yuv420p")
        self._added = 0
        self._size: tuple[int, int] | None = None
        self.frames = 0

    def wants(self) -> bool:
        """Whether the next :meth:`add` keeps its frame."""
        return self._added % self.stride == 0

    def skip(self) -> None:
        """Count a captured frame that was not drawn because :meth:`wants` was False."""
        if self.wants():
            raise ValueError("skip() called for a frame the video keeps; draw it and add() it instead")
        self._added += 1

    def add(self, frame: np.ndarray) -> None:
        """Add the next captured frame (kept or dropped by the stride)."""
        a = _check_frame(frame, self._added)
        keep = self.wants()
        self._added += 1
        if not keep:
            return
        h, w = a.shape[0] + a.shape[0] % 2, a.shape[1] + a.shape[1] % 2
        if self._size is None:
            self._size = (h, w)
        if (h, w) != self._size:
            raise ValueError(f"frame {self._added - 1} is {a.shape[:2]}, the video's frames are {self._size}")
        if (h, w) != a.shape[:2]:
            padded = np.zeros((h, w, 3), np.uint8)
            padded[: a.shape[0], : a.shape[1]] = a
            a = padded
        self._writer.append_data(a)
        self.frames += 1

    def close(self) -> Path:
        """Finish the file; returns its path."""
        self._writer.close()
        return self.path


def recorder_for(path: str | Path, fps: float, max_fps: float) -> GifRecorder | Mp4Recorder:
    """A GIF or MP4 recorder, chosen by the file's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".mp4":
        return Mp4Recorder(path, fps, max_fps=max_fps)
    if suffix == ".gif":
        return GifRecorder(path, fps, max_fps=max_fps)
    raise ValueError(f"unknown video format {suffix!r} for {path}; use .gif or .mp4")
