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
  (``scipy.stats.qmc.LatinHypercube``), the last block a hypercube of the samples left: the
  whole campaign's when it has ``BLOCK`` samples or fewer, and every sample in a block with
  one draw per stratum of each variable. Correlated variables are re-paired within each
  block by ranks (:func:`~dispersion.sampling.correlation.iman_conover`), so they keep
  their strata;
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
        Samples in the stream: the last LHS block holds the samples left, ``total % BLOCK``.
    groups : sequence of (tuple of int, ndarray)
        LHS only: columns and the rank correlation induced among them in each block.

    Returns
    -------
    ndarray, (n, dims)
        In [EDGE, 1 - EDGE].
    """
    if dims == 0 or n == 0:
        return np.empty((n, dims))
    if design in ("mc", "lhs"):
        first, last = start // BLOCK, (start + n - 1) // BLOCK
        size = lambda b: BLOCK if design == "mc" or not total else min(BLOCK, total - b * BLOCK)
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


def _block(design, generator, size, dims, groups=()):
    if design == "mc":
        return generator.random((size, dims))
    u = qmc.LatinHypercube(dims, rng=generator).random(size)
    for cols, matrix in groups:
        u[:, cols] = iman_conover(u[:, cols], matrix)
    return u
