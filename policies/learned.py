"""A saved stable-baselines3 model as a :class:`~policies.base.Policy` (registry name ``sb3:PATH``).

Training (:mod:`policies.training.train`) saves models as SB3 ``.zip`` files and adds one member,
``cmdash_team.json``, that says how the model was trained: algorithm, observation and action
modes, ``comm_dim`` and team size. The policy reads it so a match can build the env the model
needs before loading any weights; SB3 ignores the extra member when it loads the file.

``make("sb3:/path/model.zip")`` returns an :class:`SB3Policy`; one instance drives a whole team
(the model is shared, as in training).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from cmdash_team.layout import Layout
from policies.base import BasePolicy

#: Name of the zip member that holds the training metadata.
META_MEMBER = "cmdash_team.json"
#: Registry prefix of saved models.
PREFIX = "sb3:"


def write_metadata(path: str | Path, meta: dict[str, Any]) -> None:
    """Add (or replace) the training metadata member of a saved SB3 model."""
    path = Path(path)
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist() if n != META_MEMBER}
    # Rewrite the archive rather than append, so a replaced member does not leave a duplicate.
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for n, data in members.items():
            zf.writestr(n, data)
        zf.writestr(META_MEMBER, json.dumps(meta, indent=1, sort_keys=True))


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The training metadata of a saved model.

    Raises:
        ValueError: If the file is missing, not a zip, or has no metadata member.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no saved model at {path}")
    try:
        with zipfile.ZipFile(path) as zf:
            if META_MEMBER not in zf.namelist():
                raise ValueError(f"{path} has no {META_MEMBER}: it was not saved by cmdash-team train")
            return json.loads(zf.read(META_MEMBER))
    except zipfile.BadZipFile:
        raise ValueError(f"{path} is not a stable-baselines3 model file (not a zip)") from None


def _algorithm(name: str) -> type:
    import stable_baselines3 as sb3

    classes = {"ppo": sb3.PPO, "a2c": sb3.A2C, "sac": sb3.SAC}
    try:
        return classes[name.lower()]
    except KeyError:
        raise ValueError(f"unknown algorithm {name!r} in model metadata; known: {sorted(classes)}") from None


class SB3Policy(BasePolicy):
    """Drives robots with a saved stable-baselines3 model.

    Args:
        path: The model's ``.zip`` file (saved by ``cmdash-team train``).
        deterministic: Use the mean (or most likely) action rather than sampling. Sampling draws
            from torch's generator, which :meth:`reset` seeds.
    """

    def __init__(self, path: str | Path, deterministic: bool = True) -> None:
        super().__init__()
        self.path = Path(path)
        self.meta = read_metadata(self.path)
        self.name = f"{PREFIX}{self.path}"
        self.obs_mode = str(self.meta["obs_mode"])
        self.action_mode = str(self.meta["action_mode"])
        self.comm_dim = int(self.meta.get("comm_dim", 0))
        self.deterministic = bool(deterministic)
        # One torch thread: matches run many policies side by side on few cores.
        import torch

        torch.set_num_threads(1)
        self.model = _algorithm(self.meta["algo"]).load(str(self.path), device="cpu")
        self._discrete = isinstance(self.model.action_space, spaces.Discrete)

    def bind(self, layouts: dict[str, Layout], action_spaces: dict[str, spaces.Space]) -> None:
        """Check that the env gives the spaces the model was trained on, then remember them.

        Raises:
            ValueError: If an agent's observation or action space differs from the model's (for
                example a match built with another ``comm_dim``).
        """
        mo, ma = self.model.observation_space, self.model.action_space
        for agent, layout in layouts.items():
            if (layout.size,) != mo.shape:
                raise ValueError(f"{self.name}: {agent} observes {layout.size} values, the model expects {mo.shape[0]} "
                                 f"(obs_mode {self.obs_mode!r}, comm_dim {self.comm_dim})")
        for agent, sp in action_spaces.items():
            if type(sp) is not type(ma) or sp.shape != ma.shape or getattr(sp, "n", None) != getattr(ma, "n", None):
                raise ValueError(f"{self.name}: {agent} has action space {sp}, the model was trained on {ma} "
                                 f"(action_mode {self.action_mode!r}, comm_dim {self.comm_dim})")
        super().bind(layouts, action_spaces)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        if not self.deterministic:
            import torch

            # SB3 samples with torch's default generator; seed it so a seeded match replays.
            torch.manual_seed(int(self.rng.integers(2**31)))

    def act(self, agent: str, observation: np.ndarray) -> np.ndarray | int:
        """The model's action for one robot."""
        self._space(agent)
        import torch

        # The policy network directly, not model.predict(): predict's per-call checks and
        # conversions cost several times the forward pass of a small MLP, and a match makes one
        # call per robot per frame.
        with torch.no_grad():
            obs = torch.as_tensor(np.asarray(observation, dtype=np.float32)).unsqueeze(0)
            action = self.model.policy._predict(obs, deterministic=self.deterministic).numpy()[0]
        if self._discrete:
            return int(np.asarray(action).reshape(-1)[0])
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)


def make_sb3(name: str, **kwargs: Any) -> SB3Policy:
    """The policy for a registry name ``sb3:PATH``."""
    if not name.startswith(PREFIX) or len(name) == len(PREFIX):
        raise ValueError(f"a saved-model policy name is {PREFIX}PATH, got {name!r}")
    return SB3Policy(name[len(PREFIX):], **kwargs)
