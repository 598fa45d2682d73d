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
* ``lhs``: a Latin hypercube of each block of ``min(BLOCK, samples)`` samples
  (``scipy.stats.qmc.LatinHypercube``): the whole campaign's when it has ``BLOCK`` samples
  or fewer;
* ``sobol``: one scrambled Sobol sequence per stream (``scipy.stats.qmc.Sobol``), each
  chunk its slice of it; its balance holds for power-of-two sizes and starts, which the
  default chunk sizes are.
"""
import warnings

import numpy as np
from scipy.stats import qmc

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


def design_uniforms(design, seed, key, start, n, dims, total=None):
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
        Samples in the stream: an LHS block is ``min(BLOCK, total)`` samples.

    Returns
    -------
    ndarray, (n, dims)
        In [EDGE, 1 - EDGE].
    """
    if dims == 0 or n == 0:
        return np.empty((n, dims))
    if design in ("mc", "lhs"):
        size = BLOCK if design == "mc" else min(BLOCK, total or BLOCK)
        first, last = start // size, (start + n - 1) // size
        u = np.concatenate([_block(design, rng(seed, (*key, b)), size, dims) for b in range(first, last + 1)])
        u = u[start - first * size:start - first * size + n]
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


def _block(design, generator, size, dims):
    return generator.random((size, dims)) if design == "mc" else qmc.LatinHypercube(dims, rng=generator).random(size)
