"""Designs of experiments: the uniforms every draw of a campaign comes from, and their seeds.

Sample ``i`` of a stream takes its uniforms from block ``i // BLOCK`` of the stream, whose
generator is ``SeedSequence(seed, spawn_key=key + (block,))``: the numbers depend on the
seed and the sample's index alone, so they are the same bit for bit however the campaign
is cut into chunks, however many workers run them, in whatever order, and on a resume.
The streams: ``SAMPLES`` (each sample's vehicle, gust and profile draws), ``VEHICLES``
(the common vehicles of an exhaustive wind design that asks for them), ``PROFILE_VEHICLES``
and ``GUSTS`` + (profile key,) (the vehicles and gusts of an exhaustive design, per profile)
and ``PROFILES`` (the permutation of a draw of profiles without replacement).

* ``mc``: independent uniforms;
* ``lhs``: a Latin hypercube of each block of ``BLOCK`` samples
  (``scipy.stats.qmc.LatinHypercube``): one draw per stratum of each variable in every block.
  The samples left over make a last hypercube of their own when there are at least
  ``RANK_BLOCK`` of them, else they join the block before (a last block of up to
  ``BLOCK + RANK_BLOCK - 1``); a campaign of ``BLOCK`` samples or fewer is one hypercube.
  Correlated variables are re-paired within each block by ranks
  (:func:`~dispersion.sampling.correlation.iman_conover`), so they keep their strata; a
  design of fewer than ``RANK_BLOCK`` samples, where re-pairing by ranks falls short of the
  correlation (by 0.01 at 64 samples, 0.05 at 8), correlates them as plain Monte Carlo does;
* ``sobol``: one scrambled Sobol sequence per stream (``scipy.stats.qmc.Sobol``), each
  chunk its slice of it; its balance holds for power-of-two sizes and starts, which the
  default chunk sizes are.
"""
import warnings

import numpy as np
from scipy.stats import qmc

from dispersion.sampling.correlation import iman_conover

DESIGNS = ("mc", "lhs", "sobol")

#: uniforms are kept inside (0, 1) by this much, so that no inverse CDF returns an infinity
EDGE = 2.0 ** -53


#: spawn keys of the streams (module notes); blocks append their index, profiles their key
SAMPLES, VEHICLES, PROFILES, GUSTS, PROFILE_VEHICLES = (1,), (0, 1), (0, 2), (0, 3), (0, 4)

#: samples per block of a stream
BLOCK = 1024

#: fewest samples in a Latin hypercube block whose correlation is induced by ranks: the
#: induced correlation falls short by about 0.5 / n (0.003 at 256 samples, 0.0005 at 1,024)
RANK_BLOCK = 256


def rng(seed, key=()):
    """The random generator of stream ``key`` of a campaign."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=tuple(key)))


def design_uniforms(design, seed, key, start, n, dims, total=None, groups=()):
    """Uniforms of samples ``start .. start + n - 1`` of stream ``key``.

    Parameters
    ----------
    design : {"mc", "lhs", "sobol"}
    seed : int
        The campaign seed.
    key : tuple of int
        The stream (module notes).
    start, n : int
        The first sample (its index in the stream) and how many.
    dims : int
        Number of independent inputs.
    total : int, optional
        Samples in the stream, which fix the LHS blocks (:func:`lhs_blocks`).
    groups : sequence of (tuple of int, ndarray)
        LHS only: columns and the rank correlation induced among them in each block
        (pass none when :func:`ranks_correlate` is false).

    Returns
    -------
    ndarray, (n, dims)
        In [EDGE, 1 - EDGE].
    """
    if dims == 0 or n == 0:
        return np.empty((n, dims))
    if design in ("mc", "lhs"):
        blocks = lhs_blocks(total) if design == "lhs" and total else None
        index = (lambda i: i // BLOCK) if blocks is None else (lambda i: min(i // BLOCK, blocks - 1))
        size = lambda b: BLOCK if blocks is None or b < blocks - 1 else total - b * BLOCK
        first, last = index(start), index(start + n - 1)
        u = np.concatenate([_block(design, rng(seed, (*key, b)), size(b), dims, groups)
                            for b in range(first, last + 1)])
        u = u[start - first * BLOCK:start - first * BLOCK + n]
    elif design == "sobol":
        engine = qmc.Sobol(dims, scramble=True, rng=rng(seed, key))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)     # balance warning for sizes that are not powers of 2
            if start:
                engine.fast_forward(int(start))
            u = engine.random(n)
    else:
        raise ValueError(f"unknown design {design!r}; expected one of {', '.join(DESIGNS)}")
    return np.clip(u, EDGE, 1.0 - EDGE)


def lhs_blocks(total):
    """How many Latin hypercube blocks a stream of ``total`` samples has (module notes)."""
    full, left = divmod(total, BLOCK)
    return max(1, full + (left >= RANK_BLOCK))


def ranks_correlate(total):
    """Whether a Latin hypercube of ``total`` samples induces its correlations by ranks."""
    return total >= RANK_BLOCK


def _block(design, generator, size, dims, groups=()):
    if design == "mc":
        return generator.random((size, dims))
    u = qmc.LatinHypercube(dims, rng=generator).random(size)
    for cols, matrix in groups:
        u[:, cols] = iman_conover(u[:, cols], matrix)
    return u
