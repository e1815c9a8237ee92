"""``make(name, **kwargs)``: policies by name."""

from __future__ import annotations

from collections.abc import Callable

from policies.base import Policy
from policies.cmdash import CMDASH_POLICIES
from policies.scripted import ChaserPolicy, RandomPolicy, StillPolicy

_REGISTRY: dict[str, Callable[..., Policy]] = {
    "still": StillPolicy,
    "random": RandomPolicy,
    "chaser": ChaserPolicy,
    **CMDASH_POLICIES,
}


def names() -> list[str]:
    """Registered policy names."""
    return sorted(_REGISTRY)


def check_name(name: object) -> None:
    """Raise ``ValueError`` unless ``name`` is a registered policy or an ``sb3:PATH`` to an existing file.

    Cheap: nothing is built or loaded, so callers can check every name before a match starts.
    """
    if isinstance(name, str) and name.startswith("sb3:"):
        from pathlib import Path

        path = Path(name[4:])
        if not (path.is_file() or path.with_suffix(".zip").is_file()):
            raise ValueError(f"policy {name!r}: no saved model at {path}")
        return
    if not isinstance(name, str) or name not in _REGISTRY:
        raise ValueError(f"unknown policy {name!r}; known policies: {', '.join(names())}, or sb3:PATH")


def make(name: str, **kwargs) -> Policy:
    """A new policy instance by registry name, or ``"sb3:PATH"`` for a saved model.

    Raises:
        ValueError: for an unknown name (the message lists the known ones).
    """
    if isinstance(name, str) and name.startswith("sb3:"):
        from policies.learned import make_sb3  # lazy: needs the train extra

        return make_sb3(name, **kwargs)
    check_name(name)
    return _REGISTRY[name](**kwargs)


def register(name: str, factory: Callable[..., Policy]) -> None:
    """Add a policy factory under ``name`` (refuses to overwrite an existing one)."""
    if name in _REGISTRY:
        raise ValueError(f"policy {name!r} is already registered")
    _REGISTRY[name] = factory
