"""Who drives the robots: scripted baselines, learned models, matches and tournaments."""

from policies.base import BasePolicy, Policy
from policies.registry import make, names, register

__all__ = ["BasePolicy", "Policy", "make", "names", "register"]
