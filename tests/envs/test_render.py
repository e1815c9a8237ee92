"""Tests of the top-down renderer (envs/soccer/render.py) and GIF recording (envs/soccer/recording.py)."""

from __future__ import annotations

import math
import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cmdash_team.field import FIELD, N_COLOURS, Colour
from cmdash_team.robot import ERS7
from cmdash_team.vision.percepts import TEAM_BLUE, Percepts
from envs.soccer.recording import GifRecorder, write_gif
from envs.soccer.render import COLOUR_RGB, PARTICLE_RGB, TEAM_RGB, Renderer, format_clock, panel_to_rgb
from envs.soccer.truth import Truth

AGENTS = ("red_0", "red_1", "blue_0", "blue_1")
REPO = Path(__file__).resolve().parents[2]


def make_truth(
    poses: np.ndarray | None = None,
    ball: tuple[float, float] = (0.0, 0.0),
    penalized: dict[str, float] | None = None,
    holder: str | None = None,
) -> Truth:
    """A hand-built snapshot: two robots a team, everyone facing the opponent goal."""
    if poses is None:
        poses = np.array([[-2.4, 0.0, 0.0], [-1.0, 1.0, 0.3], [2.4, 0.0, np.pi], [1.0, -1.0, 2.8]])
    penalized = penalized or {}
    return Truth(
        agents=AGENTS,
        poses=np.asarray(poses, dtype=np.float64),
        velocities=np.zeros((len(AGENTS), 3)),
        head_pans=np.array([0.0, 0.4, 0.0, -0.3]),
        ball=np.asarray(ball, dtype=np.float64),
        ball_velocity=np.zeros(2),
        ball_holder=holder,
        penalized=penalized,
        penalty_reasons={a: "ball_holding" for a in penalized},
        score={"red": 1, "blue": 0},
        game_state="playing",
        kickoff_team="red",
        half=1,
        clock=583.7,
        time=16.3,
        cycle=489,
    )


@pytest.fixture(scope="module")
def renderer() -> Iterator[Renderer]:
    r = Renderer(FIELD, ERS7, "rgb_array", scale_px_per_m=100)
    yield r
    r.close()


def window(frame: np.ndarray, col: int, row: int, half: int) -> np.ndarray:
    """Pixels of a square window around (col, row), as an (N, 3) int array."""
    return frame[row - half : row + half + 1, col - half : col + half + 1].reshape(-1, 3).astype(int)


def near(pixels: np.ndarray, rgb: tuple[int, int, int], tol: int = 12) -> np.ndarray:
    return np.all(np.abs(pixels - np.asarray(rgb)) <= tol, axis=1)


def test_rgb_array_frame_has_documented_size(renderer: Renderer) -> None:
    frame = renderer.draw(make_truth(), None, camera_range=3.0)
    assert frame.dtype == np.uint8
    assert frame.shape == renderer.frame_shape() == (renderer.height, renderer.width, 3)
    # The documented layout at 100 px/m: (6.0 + 0.2) m x (4.0 + 0.2) m, a 40 px header, a 60 px bench.
    assert frame.shape == (520, 620, 3)
    assert frame.flags["C_CONTIGUOUS"]


def test_robots_drawn_in_team_colour_at_their_pose(renderer: Renderer) -> None:
    truth = make_truth()
    frame = renderer.draw(truth, None, camera_range=0.0)
    for agent, team, other in (("red_1", "red", "blue"), ("blue_1", "blue", "red")):
        x, y, _ = truth.pose(agent)
        col, row = renderer.world_to_px(x, y)
        px = window(frame, col, row, 5)
        assert near(px, TEAM_RGB[team]).mean() > 0.4, agent
        assert not near(px, TEAM_RGB[other]).any(), agent
    # The carpet between robots stays green, and the halfway line is white.
    col, row = renderer.world_to_px(0.5, 1.4)
    assert near(window(frame, col, row, 2), tuple(COLOUR_RGB[Colour.GREEN])).all()
    col, row = renderer.world_to_px(0.0, 1.4)
    assert near(frame[row, col - 1 : col + 2].astype(int), (245, 245, 245)).any()


def test_ball_is_orange_at_its_pixel(renderer: Renderer) -> None:
    truth = make_truth(ball=(0.7, -0.9))
    frame = renderer.draw(truth, None, camera_range=3.0)
    col, row = renderer.world_to_px(0.7, -0.9)
    assert near(window(frame, col, row, 1), tuple(COLOUR_RGB[Colour.ORANGE])).all()


def test_penalized_robot_greyed_in_bench_not_on_field(renderer: Renderer) -> None:
    poses = np.array([[-2.4, 0.0, 0.0], [-1.0, 1.0, 0.3], [2.4, 0.0, np.pi], [1.0, -1.0, 2.8]])
    truth = make_truth(poses=poses, penalized={"red_1": 17.2})
    frame = renderer.draw(truth, None, camera_range=3.0)
    # Not at its pose on the field: no red there, only carpet.
    col, row = renderer.world_to_px(-1.0, 1.0)
    px = window(frame, col, row, 5)
    assert not near(px, TEAM_RGB["red"], tol=40).any()
    assert near(px, tuple(COLOUR_RGB[Colour.GREEN]), tol=40).mean() > 0.9
    # In the bench strip, greyed.
    bcol, brow = renderer.bench_position("red_1", truth.agents)
    assert renderer.header_px + renderer.field_px_h < brow < renderer.height
    bench = window(frame, bcol, brow, 5)
    grey = (bench.max(axis=1) - bench.min(axis=1) < 20) & (bench.mean(axis=1) > 100)
    assert grey.mean() > 0.4
    assert not near(bench, TEAM_RGB["red"], tol=40).any()
    # The active robots' bench slots stay empty.
    ecol, erow = renderer.bench_position("red_0", truth.agents)
    empty = window(frame, ecol, erow, 5)
    assert (empty.max(axis=0) - empty.min(axis=0)).max() < 30


def test_draw_does_not_mutate_truth(renderer: Renderer) -> None:
    truth = make_truth(penalized={"blue_1": 3.0}, holder="red_1")
    before = {name: np.array(getattr(truth, name), copy=True)
              for name in ("poses", "velocities", "head_pans", "ball", "ball_velocity")}
    for name in before:
        getattr(truth, name).setflags(write=False)
    percepts = {"red_1": Percepts(ball=(1.2, 0.1), robots=np.array([[1.5, -0.2, TEAM_BLUE]]),
                                  landmarks=np.array([[2.0, 2.3, 0.5]]), line_points=np.array([[0.4, 0.0]]))}
    renderer.draw(truth, percepts, camera_range=3.0)
    for name, arr in before.items():
        np.testing.assert_array_equal(getattr(truth, name), arr)
    assert truth.penalized == {"blue_1": 3.0}
    assert truth.score == {"red": 1, "blue": 0}


def test_percepts_and_cones_are_drawn(renderer: Renderer) -> None:
    truth = make_truth()
    bare = renderer.draw(truth, None, camera_range=0.0)
    cones = renderer.draw(truth, None, camera_range=3.0)
    # A point 1 m straight ahead of red_0's camera lies inside its cone.
    col, row = renderer.world_to_px(-1.4, 0.0)
    assert not np.array_equal(bare[row, col], cones[row, col])
    # The ball detection of red_0, 1 m ahead, puts a ring around (-1.4, 0) and a line to it.
    seen = renderer.draw(truth, {"red_0": Percepts(ball=(1.0, 0.0))}, camera_range=0.0)
    assert (seen != bare).any(axis=2).sum() > 20
    col, row = renderer.world_to_px(-1.9, 0.0)
    assert not np.array_equal(seen[row, col], bare[row, col])


def test_extra_panel_makes_image_wider(renderer: Renderer) -> None:
    truth = make_truth()
    plain = renderer.draw(truth, None, camera_range=3.0)
    seg = np.full((160, 208), Colour.GREEN, dtype=np.uint8)
    seg[60:100, 90:120] = Colour.ORANGE
    rgb = np.zeros((160, 208, 3), dtype=np.uint8)
    wide = renderer.draw(truth, None, camera_range=3.0, extra_panels={"red_0 camera": seg, "rgb": rgb})
    assert wide.shape == renderer.frame_shape(2)
    assert wide.shape[0] == plain.shape[0] and wide.shape[1] > plain.shape[1]
    panel = wide[:, renderer.width :].reshape(-1, 3).astype(int)
    assert near(panel, tuple(COLOUR_RGB[Colour.ORANGE]), tol=0).sum() > 100
    assert near(panel, tuple(COLOUR_RGB[Colour.GREEN]), tol=0).sum() > 1000
    # The field part is the same drawing as without panels.
    np.testing.assert_array_equal(wide[:, : renderer.width][renderer.header_px :], plain[renderer.header_px :])


def test_panel_validation_and_palette() -> None:
    assert COLOUR_RGB.shape == (N_COLOURS, 3) and COLOUR_RGB.dtype == np.uint8
    assert len({tuple(c) for c in COLOUR_RGB}) == N_COLOURS
    assert panel_to_rgb(np.array([[Colour.PINK]], dtype=np.uint8)).tolist() == [[COLOUR_RGB[Colour.PINK].tolist()]]
    with pytest.raises(ValueError):
        panel_to_rgb(np.full((2, 2), N_COLOURS, dtype=np.uint8))
    with pytest.raises(ValueError):
        panel_to_rgb(np.zeros((2, 2, 4), dtype=np.uint8))
    with pytest.raises(ValueError):
        Renderer(FIELD, ERS7, "ansi")
    assert format_clock(583.7) == "09:43" and format_clock(-1.0) == "00:00"


def test_human_mode_shows_window_and_returns_frame() -> None:
    r = Renderer(FIELD, ERS7, "human", scale_px_per_m=50)
    try:
        frame = r.draw(make_truth(), None, camera_range=2.0)
        assert frame.shape == r.frame_shape()
        import pygame

        assert pygame.display.get_surface() is not None
    finally:
        r.close()
    r.close()
    with pytest.raises(RuntimeError):
        r.draw(make_truth(), None, camera_range=2.0)


def test_ball_holder_is_ringed(renderer: Renderer) -> None:
    free = renderer.draw(make_truth(), None, camera_range=0.0)
    held = renderer.draw(make_truth(holder="red_1"), None, camera_range=0.0)
    col, row = renderer.world_to_px(-1.0, 1.0)
    ring = (255, 255, 0)
    assert near(window(held, col, row, 20), ring, tol=30).sum() > 20
    assert not near(window(free, col, row, 20), ring, tol=30).any()


_HEADLESS_SCRIPT = """
import os, warnings
from cmdash_team.field import FIELD
from cmdash_team.robot import ERS7
from envs.soccer.render import Renderer
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    r = Renderer(FIELD, ERS7, "human", scale_px_per_m=20)
print(os.environ.get("SDL_VIDEODRIVER"), len(caught))
r.close()
"""


@pytest.mark.parametrize("preset", [None, "offscreen"])
def test_human_mode_driver_fallback_respects_user_setting(preset: str | None) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("SDL_VIDEODRIVER", "DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(REPO)
    if preset:
        env["SDL_VIDEODRIVER"] = preset
    out = subprocess.run([sys.executable, "-c", _HEADLESS_SCRIPT], check=True, cwd=REPO, env=env,
                         capture_output=True, text=True).stdout.split()
    if sys.platform.startswith("linux"):
        assert out == (["offscreen", "0"] if preset else ["dummy", "1"])


def test_importing_render_does_not_import_pygame() -> None:
    code = "import sys, envs.soccer.render, envs.soccer.recording; assert 'pygame' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO,
                   env={**os.environ, "PYTHONPATH": str(REPO)})


def test_write_gif_reads_back_with_all_frames(renderer: Renderer, tmp_path: Path) -> None:
    frames = [renderer.draw(make_truth(ball=(0.3 * k - 1.0, 0.0)), None, camera_range=2.0) for k in range(5)]
    path = write_gif(frames, tmp_path / "sub" / "match.gif", fps=10)
    assert path == tmp_path / "sub" / "match.gif"
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == 5
        assert im.size == (frames[0].shape[1], frames[0].shape[0])
        assert im.info["duration"] == 100
        im.seek(4)
        last = np.asarray(im.convert("RGB"))
    col, row = renderer.world_to_px(0.2, 0.0)
    assert near(window(last, col, row, 1), tuple(COLOUR_RGB[Colour.ORANGE]), tol=40).all()


def test_write_gif_subsamples_fast_frames(tmp_path: Path) -> None:
    frames = [np.full((8, 10, 3), 40 * k, dtype=np.uint8) for k in range(6)]
    path = write_gif(frames, tmp_path / "fast.gif", fps=30, max_fps=10)
    with Image.open(path) as im:
        assert im.n_frames == 2
        assert im.info["duration"] == 100
    with pytest.raises(ValueError):
        write_gif([], tmp_path / "none.gif", fps=30)
    with pytest.raises(ValueError):
        write_gif([np.zeros((4, 4), dtype=np.uint8)], tmp_path / "bad.gif", fps=30)


def test_gif_recorder_streams_frames(tmp_path: Path) -> None:
    rec = GifRecorder(tmp_path / "rec.gif", fps=30, max_fps=15)
    assert rec.stride == 2 and rec.duration_ms == 67
    kept = []
    for k in range(11):
        kept.append(rec.wants())
        # A smaller frame is padded to the first frame's size.
        rec.add(np.full((12, 16, 3) if k else (12, 20, 3), 20 * k, dtype=np.uint8))
    assert kept == [k % 2 == 0 for k in range(11)] and len(rec) == 6
    rec.add(np.zeros((99, 99, 3), dtype=np.uint8))  # dropped by the stride, so never checked
    with pytest.raises(ValueError):
        rec.add(np.zeros((13, 20, 3), dtype=np.uint8))
    assert len(rec) == 6 and rec.wants()
    path = rec.close()
    with Image.open(path) as im:
        assert im.n_frames == 6 and im.size == (20, 12)
        im.seek(5)
        assert np.asarray(im.convert("RGB"))[0, 0].tolist() == [200, 200, 200]
    with pytest.raises(ValueError):
        GifRecorder(tmp_path / "empty.gif", fps=30).close()


def test_particles_and_ghost_pose_overlay(renderer: Renderer) -> None:
    truth = make_truth()
    rng = np.random.default_rng(0)
    # A tight cloud on a patch of plain carpet, away from every line and robot.
    particles = np.column_stack([1.5 + 0.01 * rng.standard_normal(50), -1.2 + 0.01 * rng.standard_normal(50),
                                 np.zeros(50)])
    ghost = np.array([0.8, -0.6, 0.5])
    plain = renderer.draw(truth, None, camera_range=0.0)
    frame = renderer.draw(truth, None, camera_range=0.0,
                          overlays={"red_1": {"particles": particles, "pose": ghost}})
    col, row = renderer.world_to_px(1.5, -1.2)
    assert near(window(frame, col, row, 2), PARTICLE_RGB, tol=30).sum() >= 5
    assert not near(window(plain, col, row, 2), PARTICLE_RGB, tol=30).any()
    # The ghost outline changes pixels around the estimated pose; far from both, nothing changes.
    col, row = renderer.world_to_px(0.8, -0.6)
    assert (window(frame, col, row, 14) != window(plain, col, row, 14)).any(axis=1).sum() > 20
    col, row = renderer.world_to_px(-2.0, -1.5)
    assert np.array_equal(window(frame, col, row, 10), window(plain, col, row, 10))
    # The true robot is still drawn in team colour under the overlay.
    col, row = renderer.world_to_px(-1.0, 1.0)
    assert near(window(frame, col, row, 3), TEAM_RGB["red"], tol=40).sum() > 10
    # A penalized robot gets no overlay; malformed overlays are refused.
    benched = renderer.draw(make_truth(penalized={"red_1": 12.0}), None, camera_range=0.0,
                            overlays={"red_1": {"particles": particles, "pose": ghost}})
    col, row = renderer.world_to_px(1.5, -1.2)
    assert not near(window(benched, col, row, 2), PARTICLE_RGB, tol=30).any()
    with pytest.raises(ValueError, match="unknown agent"):
        renderer.draw(truth, overlays={"nobody": {"pose": ghost}})
    with pytest.raises(ValueError, match="particles"):
        renderer.draw(truth, overlays={"red_1": {"particles": np.zeros((4, 5))}})
    with pytest.raises(ValueError, match="pose"):
        renderer.draw(truth, overlays={"red_1": {"pose": (0.0, math.nan, 0.0)}})
