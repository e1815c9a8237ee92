"""Replays: a recorded match re-simulates bit-exactly, a changed action is caught, and the
command line renders a replay with one robot highlighted."""

import numpy as np
import pytest
from PIL import Image

import policies
from policies.arena import play_match
from policies.arena.match import truth_hash
from policies.arena.replay import Replay, ReplayError, render_replay, resimulate
from policies.arena.tournament import tournament
from policies.cli import main


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "m.npz"
    res = play_match(["chaser", "random"], "chaser", seed=4, half_duration_s=2.0, team_size=2, kickoff="blue",
                     record=path)
    return res, Replay.load(path)


def test_replay_reproduces_the_final_state_exactly(recorded):
    res, rep = recorded
    assert res.replay and rep.final_hash == res.final_hash and rep.kickoff == "blue"
    assert rep.actions.dtype == np.float32 and rep.actions.shape == (res.cycles, 4, 7)
    out = resimulate(rep)
    assert out.matches and truth_hash(out.truth) == res.final_hash
    assert out.truth.score == res.score and out.truth.cycle == res.cycles


def test_a_changed_action_is_detected(recorded):
    _, rep = recorded
    actions = rep.actions.copy()
    actions[:, 1, 0] = 1.0  # red_1 walks forward all game
    actions[:, 1, 2] = 0.5  # and turns
    bad = Replay(rep.seed, rep.kickoff, rep.env_kwargs, rep.agents, actions, rep.final_hash, rep.meta)
    with pytest.raises(ReplayError, match="diverged"):
        resimulate(bad)
    assert not resimulate(bad, check=False).matches


def test_pickled_configs_need_trust(tmp_path):
    from envs.soccer.config import RefereeConfig

    res = play_match("still", "still", seed=1, half_duration_s=1.0, halves=1, team_size=1,
                     referee=RefereeConfig(), record=tmp_path / "p.npz")
    with pytest.raises(ReplayError, match="trust"):
        Replay.load(res.replay)
    assert resimulate(Replay.load(res.replay, trust_pickle=True)).matches


def test_not_a_replay_is_a_clear_error(tmp_path):
    (tmp_path / "x.npz").write_bytes(b"nonsense")
    with pytest.raises(ReplayError, match="not a replay"):
        Replay.load(tmp_path / "x.npz")
    with pytest.raises(ReplayError, match="not found"):
        Replay.load(tmp_path / "missing.npz")


def test_cli_replay_renders_a_gif_with_a_highlighted_robot(recorded, tmp_path, capsys):
    res, _ = recorded
    gif = tmp_path / "r.gif"
    assert main(["replay", res.replay, "--gif", str(gif), "--robot", "red_1", "--gif-fps", "5"]) == 0
    assert "final state matches" in capsys.readouterr().out
    im = Image.open(gif)
    assert im.n_frames >= 10
    plain = tmp_path / "plain.gif"
    render_replay(Replay.load(res.replay), plain, fps=5, camera=False)
    assert Image.open(plain).size[0] < im.size[0]  # the highlighted robot adds a panel column
    assert main(["replay", res.replay, "--gif", str(gif), "--robot", "red_9"]) == 2
    assert "unknown robot" in capsys.readouterr().err


@pytest.mark.skipif("cmdash" not in policies.names(), reason="the cmdash policy is not registered")
def test_replay_of_a_belief_team_shows_its_beliefs(tmp_path):
    res = play_match("cmdash", "still", seed=0, half_duration_s=1.0, halves=1, team_size=2, record=tmp_path / "b.npz")
    out = render_replay(Replay.load(res.replay), tmp_path / "b.gif", robot="red_1", fps=3, camera=False)
    assert out.matches and Image.open(tmp_path / "b.gif").n_frames >= 3


def test_tournament_replays_reproduce_their_matches(tmp_path):
    res = tournament(["still", "random"], 1, tmp_path / "t", replays=True, bootstrap=10, progress=False,
                     half_duration_s=1.0, halves=1, team_size=1)
    files = sorted((tmp_path / "t" / "replays").glob("*.npz"))
    assert len(files) == 2
    for rec in res.records:
        rep = Replay.load(rec["result"]["replay"])
        assert resimulate(rep).final_hash == rec["result"]["final_hash"]


def test_cli_replay_writes_an_mp4(recorded, tmp_path, capsys):
    imageio = pytest.importorskip("imageio.v2")
    pytest.importorskip("imageio_ffmpeg")
    res, _ = recorded
    mp4 = tmp_path / "m.mp4"
    assert main(["replay", res.replay, "--mp4", str(mp4), "--gif-fps", "5", "--no-camera"]) == 0
    reader = imageio.get_reader(mp4)
    frames = [f for f in reader]
    assert len(frames) >= 3 and frames[0].ndim == 3 and frames[0].dtype == np.uint8
    assert main(["replay", res.replay, "--gif", str(tmp_path / "a.gif"), "--mp4", str(mp4)]) == 2
    with pytest.raises(ReplayError, match=r"\.gif or \.mp4"):
        render_replay(Replay.load(res.replay), tmp_path / "x.avi")
