"""Validation of the numeric config dataclasses (vision thresholds, cameras, robot stacks).

Their numbers are counts (``int``), non-negative amounts (``float``: samples, metres, radians,
seconds, shares) or switches (``bool``), some optional (``float | None``). :func:`check_thresholds`
enforces that from the dataclass's own field types, so a config built with a typo'd value fails at
once with the field's name instead of silently changing what the stack does.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable

import numpy as np


def check_thresholds(config: object, *, fractions: Iterable[str] = (), positive: Iterable[str] = ()) -> None:
    """Raise ``ValueError`` unless every field of the dataclass ``config`` is valid.

    ``int`` fields must be integers >= 0 (numpy's too), ``float`` fields finite real numbers >= 0
    and ``bool`` fields bools; fields named in ``fractions`` must also be <= 1, and those in
    ``positive`` > 0; an optional field (``float | None``) may also be ``None``. Fields of other
    types (nested configs, names) are left to their owners.
    """
    name = type(config).__name__
    frac, pos = set(fractions), set(positive)
    for f in dataclasses.fields(config):
        v = getattr(config, f.name)
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        where = f"{name}.{f.name}"
        if kind.endswith(" | None"):
            if v is None:
                continue
            kind = kind[: -len(" | None")]
        if kind == "bool":
            if not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"{where} must be a bool, got {v!r}")
            continue
        if kind == "int":
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral) or v < 0:
                raise ValueError(f"{where} must be an int >= 0, got {v!r}")
        elif kind == "float":
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real) or not math.isfinite(v) or v < 0:
                raise ValueError(f"{where} must be a finite number >= 0, got {v!r}")
        else:
            continue
        if f.name in frac and v > 1:
            raise ValueError(f"{where} is a share and must be <= 1, got {v!r}")
        if f.name in pos and not v > 0:
            raise ValueError(f"{where} must be > 0, got {v!r}")
