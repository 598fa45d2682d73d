"""Designs of experiments: the uniforms every draw of a campaign comes from, and their seeds.

A campaign's seed and a chunk's index fix that chunk's draws
(``SeedSequence(seed, spawn_key=(chunk,))``), so the numbers are the same
bit for bit however many workers run the chunks, in whatever order, and on a
resume. Campaign-wide draws have streams of their own: the Sobol scrambling
(the seed alone), the vehicles of an exhaustive wind design (key ``VEHICLES``)
and the permutation of a draw of profiles without replacement (``PROFILES``).

* ``mc``: independent uniforms;
* ``lhs``: a Latin hypercube of each chunk (``scipy.stats.qmc.LatinHypercube``):
  stratified within the chunk, and a Latin hypercube of the campaign when it is
  one chunk;
* ``sobol``: one scrambled Sobol sequence for the campaign
  (``scipy.stats.qmc.Sobol``), each chunk its slice of it; its balance holds
  for power-of-two sizes and starts, which the default chunk sizes are.
"""
import warnings

import numpy as np
from scipy.stats import qmc

DESIGNS = ("mc", "lhs", "sobol")

#: uniforms are kept inside (0, 1) by this much, so that no inverse CDF returns an infinity
EDGE = 2.0 ** -53


#: spawn keys of the campaign-wide streams; a chunk's key is ``(chunk,)``, one element long, so never one of these
VEHICLES, PROFILES = (0, 1), (0, 2)


def rng(seed, key=()):
    """The random generator of stream ``key`` of a campaign."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=tuple(key)))


def design_uniforms(design, seed, key, start, n, dims):
    """Uniforms of samples ``start .. start + n - 1`` of stream ``key``.

    Parameters
    ----------
    design : {"mc", "lhs", "sobol"}
    seed : int
        The campaign seed.
    key : tuple of int
        ``(chunk,)`` for a chunk's samples, or a campaign-wide stream.
    start, n : int
        The first sample (its index in the stream's Sobol sequence) and how many.
    dims : int
        Number of independent inputs.

    Returns
    -------
    ndarray, (n, dims)
        In [EDGE, 1 - EDGE].
    """
    if dims == 0:
        return np.empty((n, 0))
    if design == "mc":
        u = rng(seed, key).random((n, dims))
    elif design == "lhs":
        u = qmc.LatinHypercube(dims, rng=rng(seed, key)).random(n)
    elif design == "sobol":
        # one sequence per stream: a chunk's key only picks its slice
        engine = qmc.Sobol(dims, scramble=True, rng=rng(seed, () if len(key) == 1 else key))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)     # balance warning for sizes that are not powers of 2
            if start:
                engine.fast_forward(int(start))
            u = engine.random(n)
    else:
        raise ValueError(f"unknown design {design!r}; expected one of {', '.join(DESIGNS)}")
    return np.clip(u, EDGE, 1.0 - EDGE)
