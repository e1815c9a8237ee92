"""Generator streams drawn inside numba kernels (cmdash_team.random_streams)."""

from __future__ import annotations

import copy

import numba
import numpy as np
from numba.np.random.distributions import random_standard_normal

from cmdash_team.random_streams import bit_generator, bit_generator_table


def test_kernel_draws_are_the_generators_own_bit_for_bit():
    """Normals drawn in a kernel through ``bit_generator_table`` are ``Generator.standard_normal``'s,
    ziggurat tail and wedge included, and leave each Generator where numpy's draws leave it."""
    @numba.njit
    def normals(table, out):
        for b in range(out.shape[0]):
            g = bit_generator(table[b, 0], table[b, 1], table[b, 2], table[b, 3])
            for i in range(out.shape[1]):
                out[b, i] = random_standard_normal(g)

    gens = [np.random.Generator(bg(7 + b)) for b, bg in enumerate((np.random.PCG64, np.random.Philox))]
    twins = copy.deepcopy(gens)
    got = np.zeros((2, 200_000))
    normals(bit_generator_table(gens), got)
    want = np.stack([g.standard_normal(200_000) for g in twins])
    np.testing.assert_array_equal(got.view(np.int64), want.view(np.int64))
    assert np.abs(want).max() > 3.65  # beyond the ziggurat's base strip: the tail was drawn
    assert [g.random() for g in gens] == [g.random() for g in twins]
