"""numpy Generators' streams drawn inside numba kernels, number for number.

numba can take a ``np.random.Generator`` as a kernel argument, but unboxing one costs
microseconds (three ``ctypes.cast`` calls per Generator), more than a frame's draws. Instead a
caller keeps :func:`bit_generator_table`'s addresses of each Generator's bit generator, and a
kernel rebuilds numba's bit generator value from a row with :func:`bit_generator`; numba's own
distributions (``numba.np.random.distributions``, the same code as numpy's C) then draw from it,
so the numbers are the Generator's and its state advances as if numpy had drawn them.

The draws do not take the Generator's lock: its owner must not use it from another thread while
a kernel draws. numba's distributions are not public API; ``pyproject.toml`` caps numba for it,
and a test compares the kernels' draws with ``Generator.standard_normal``.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import numpy as np
from numba.core import cgutils, types
from numba.core.extending import intrinsic

#: The bit generator's fields that :func:`bit_generator_table` stores, in its columns' order.
_BIT_GENERATOR_FIELDS = ("state_address", "next_uint64", "next_uint32", "next_double")
_BIT_GENERATOR = types.NumPyRandomBitGeneratorType("bit_generator")


def bit_generator_table(generators: Sequence[np.random.Generator]) -> np.ndarray:
    """``(B, 4)`` addresses of each Generator's bit generator: its state, and its ``next_uint64``,
    ``next_uint32`` and ``next_double`` C functions (see :func:`bit_generator`).

    The addresses stay valid while the Generators live (the filter keeps them); a copied or
    unpickled filter has new Generators and needs a new table.
    """
    table = np.zeros((len(generators), len(_BIT_GENERATOR_FIELDS)), dtype=np.uintp)
    for b, g in enumerate(generators):
        c = g.bit_generator.ctypes
        table[b, 0] = c.state_address
        for j, name in enumerate(_BIT_GENERATOR_FIELDS[1:], start=1):
            table[b, j] = ctypes.cast(getattr(c, name), ctypes.c_void_p).value
    return table


@intrinsic
def bit_generator(typingctx, state, next_uint64, next_uint32, next_double):  # pragma: no cover - compiled
    """numba's bit generator value (what unboxing a Generator's ``bit_generator`` gives) built from
    a row of :func:`bit_generator_table`, for numba's ``random_standard_normal`` and ``next_double``."""
    sig = _BIT_GENERATOR(types.uintp, types.uintp, types.uintp, types.uintp)

    def codegen(context, builder, signature, args):
        bitgen = cgutils.create_struct_proxy(_BIT_GENERATOR)(context, builder)  # zero-filled: no Python parent
        bitgen.state, bitgen.fnptr_next_uint64, bitgen.fnptr_next_uint32, bitgen.fnptr_next_double = args
        return bitgen._getvalue()

    return sig, codegen
