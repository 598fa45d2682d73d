"""Closed-loop roots with mode labels, frequency and damping (section 4.3.2.1.1).

A root's label answers "which physical mode is this?". Two steps give it:

1. **Assignment on participation.** Each mode gets exactly as many roots as it has
   states, by the minimum-cost assignment of roots to the modes' state slots with cost
   -log(participation) (:func:`participation_labels`). A lone largest participation
   would let one mode take five roots and leave another none.
2. **Continuation from the nominal vehicle.** Assignment can still hand two strongly
   coupled modes each other's roots (slosh one and two at max-q share their tanks'
   participation almost evenly). Where the assignment disagrees with the nominal roots'
   labels carried to the nearest dispersed roots, the roots are followed along the
   straight homotopy from the nominal to the dispersed parameters
   (:func:`continued_labels`), so a label means "the root that is this mode on the
   nominal vehicle".

A mode's frequency and damping are those of its least damped root
(:meth:`Roots.mode`).
"""
from dataclasses import dataclass

import numpy as np

from dispersion.stability.assignment import batched_assignment

#: participation below this counts as this small in the assignment's -log cost
PARTICIPATION_FLOOR = 1e-12
#: bisections of the homotopy from the nominal to a dispersed vehicle at most (finest step 1/128)
HOMOTOPY_BISECTIONS = 7
#: a continuation step is clear when each root moved less than this fraction of its
#: distance to the nearest root of another mode
CLEAR_MATCH = 0.5


@dataclass
class Roots:
    """Eigenvalues of a batch of closed-loop systems.

    Attributes
    ----------
    values : ndarray, complex, (N, n)
        Roots [rad/s], sorted per sample by label then frequency.
    labels : ndarray, int, (N, n)
        Index into ``names`` of the mode of each root: as many roots per mode as the mode
        has states (module notes).
    names : tuple of str
        Mode names (``rigid_body``, ``slosh:<name>``, ``bending:<name>``,
        ``actuator``, ``rate_gyro``, ``integrator``, ``filter``).
    ambiguity : ndarray, (N, n)
        Largest participation of another mode over that of the root's own mode: 0 for a
        root wholly in its mode, 1 for an even split, above 1 where the label follows the
        continuation or the one-root-per-state rule against the largest participation.
    ambiguous : ndarray, bool, (N, n)
        The continuation could not tell the root from a root of another mode (a crossing
        within the finest homotopy step): the label is a near tie.
    continued : ndarray, bool, (N,)
        The sample's labels come from continuation (assignment and the nominal disagreed).
    """

    values: np.ndarray
    labels: np.ndarray
    names: tuple
    ambiguity: np.ndarray = None
    ambiguous: np.ndarray = None
    continued: np.ndarray = None

    def __post_init__(self):
        if self.ambiguity is None:
            self.ambiguity = np.zeros(self.values.shape)
        if self.ambiguous is None:
            self.ambiguous = np.zeros(self.values.shape, bool)
        if self.continued is None:
            self.continued = np.zeros(self.values.shape[0], bool)

    @property
    def frequency(self):
        """Natural frequency |s| [rad/s], (N, n)."""
        return np.abs(self.values)

    @property
    def damping(self):
        """Damping ratio -Re(s)/|s| [-], (N, n); 1 for a root at the origin."""
        return damping_ratio(self.values)

    @property
    def stable(self):
        """True where every root has a negative real part, (N,)."""
        return np.all(self.values.real < 0, axis=-1)

    def _least_damped(self, name):
        k = self.names.index(name)
        mask = self.labels == k
        zeta = np.where(mask, self.damping, np.inf)
        pick = np.argmin(zeta, axis=-1)[:, None]
        return pick, mask.any(axis=-1)

    def mode(self, name):
        """The least damped root of mode ``name``, taken with Im >= 0, (N,) complex.

        NaN where the sample has no root of that mode (a mode without states). A conjugate
        pair split between two modes gives each mode its root with Im >= 0.
        """
        pick, has = self._least_damped(name)
        out = np.take_along_axis(self.values, pick, axis=-1)[:, 0]
        out = np.where(out.imag < 0, np.conj(out), out)
        return np.where(has, out, np.nan + 0j)

    def mode_ambiguity(self, name):
        """:attr:`ambiguity` and :attr:`ambiguous` of the root :meth:`mode` reports, (N,) each."""
        pick, has = self._least_damped(name)
        amb = np.take_along_axis(self.ambiguity, pick, axis=-1)[:, 0]
        flag = np.take_along_axis(self.ambiguous, pick, axis=-1)[:, 0]
        return np.where(has, amb, np.nan), flag & has

    def take(self, rows):
        """The roots of samples ``rows``."""
        return Roots(self.values[rows], self.labels[rows], self.names, self.ambiguity[rows],
                     self.ambiguous[rows], self.continued[rows])


def damping_ratio(s):
    """Damping ratio -Re(s)/|s| [-] of roots ``s``; 1 at the origin, NaN for a NaN root."""
    w = np.abs(s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(w > 0, -s.real / np.where(w > 0, w, 1), np.where(np.isnan(w), np.nan, 1.0))


def mode_participation(vectors, left, layout):
    """Share of each mode in each root, (N, modes, n); each root's shares sum to 1.

    Parameters
    ----------
    vectors : ndarray, complex, (N, n, n)
        Right eigenvectors in columns.
    left : ndarray, complex, (N, n, n)
        Their inverse (left eigenvectors in rows).
    layout : StateLayout

    Notes
    -----
    The participation of state k in root i is |v_ki w_ik| with W = V^-1 (left
    eigenvectors); it does not depend on the states' units, so a filter state and an
    attitude angle compare fairly. A mode's participation is the sum over its states.
    """
    part = np.abs(vectors * np.swapaxes(left, -1, -2))        # (N, state, root)
    member = np.zeros((len(layout.blocks), vectors.shape[-1]))
    for b, (_, idx) in enumerate(layout.blocks):
        member[b, list(idx)] = 1.0
    share = member @ part
    with np.errstate(invalid="ignore", divide="ignore"):
        share = share / np.sum(share, axis=1, keepdims=True)
    # a defective matrix (eigenvectors not independent) has no participation: an even split,
    # which the ambiguity then shows (1), rather than NaN costs that stop the whole batch
    return np.where(np.all(np.isfinite(share), axis=1, keepdims=True), share, 1.0 / share.shape[1])


def mode_slots(layout):
    """Mode index of each state slot: every mode repeated once per state, (n,)."""
    return np.concatenate([np.full(len(idx), b) for b, (_, idx) in enumerate(layout.blocks)]).astype(np.int64)


def participation_labels(share, layout):
    """Mode of each root by minimum-cost assignment on participation.

    Parameters
    ----------
    share : ndarray, (N, modes, n)
        :func:`mode_participation`.
    layout : StateLayout

    Returns
    -------
    labels : ndarray, int, (N, n)
        Each mode gets exactly as many roots as it has states, minimising
        ``sum -log(share)`` over the roots.
    ambiguity : ndarray, (N, n)
        Largest share of another mode over the share of the assigned one.
    """
    slots = mode_slots(layout)
    labels = np.argmax(share, axis=1)
    # where the largest shares already give each mode as many roots as it has states, they
    # are the optimum; only the other samples need the assignment
    counts = np.stack([np.sum(labels == b, axis=1) for b in range(share.shape[1])], axis=1)
    hard = np.nonzero(np.any(counts != np.bincount(slots, minlength=share.shape[1]), axis=1))[0]
    if hard.size:
        cost = -np.log(np.maximum(share[hard], PARTICIPATION_FLOOR))       # (M, mode, root)
        labels[hard] = slots[batched_assignment(np.swapaxes(cost[:, slots, :], 1, 2))]   # root -> slot
    return labels, label_ambiguity(share, labels)


def label_ambiguity(share, labels):
    """Largest share of another mode over the share of the labelled one, (N, n)."""
    own = np.take_along_axis(share, labels[:, None, :], axis=1)[:, 0]
    others = share.copy()
    np.put_along_axis(others, labels[:, None, :], -np.inf, axis=1)
    with np.errstate(divide="ignore"):
        return np.max(others, axis=1) / own


def match_roots(new, old):
    """For each root of ``new``, the index of its root in ``old`` (nearest overall), (N, n)."""
    return batched_assignment(np.abs(new[:, :, None] - old[:, None, :]))


def _clear_match(new, old, old_labels, match):
    """True per sample where every root moved less than CLEAR_MATCH of its distance to the
    nearest root of ``old`` that has another label (so the match cannot swap two modes)."""
    dist = np.abs(new[:, :, None] - old[:, None, :])                      # (N, new, old)
    own = np.take_along_axis(dist, match[:, :, None], axis=2)[:, :, 0]
    carried = np.take_along_axis(old_labels, match, axis=1)
    other = np.where(old_labels[:, None, :] != carried[:, :, None], dist, np.inf)
    return np.all(own <= CLEAR_MATCH * np.min(other, axis=2), axis=1)


def continued_labels(roots_at, start, start_labels, end, steps=1, bisections=HOMOTOPY_BISECTIONS):
    """Labels of ``end`` followed from ``start`` along a homotopy, for a batch.

    Parameters
    ----------
    roots_at : callable
        ``roots_at(t, rows)``: the closed-loop roots (m, n) of samples ``rows`` at the
        homotopy parameter t (0: the nominal vehicle, 1: the dispersed one).
    start, start_labels : ndarray, (N, n)
        Roots and labels at t = 0.
    end : ndarray, complex, (N, n)
        Roots at t = 1.
    steps, bisections : int
        Equal steps from 0 to 1; a step whose match is not clear (:data:`CLEAR_MATCH`)
        is halved, at most ``bisections`` times. One step is often enough: a root that
        lands clearly nearer its own nominal root than any other mode's needs no path.

    Returns
    -------
    labels : ndarray, int, (N, n)
        Label of each root of ``end``.
    ambiguous : ndarray, bool, (N, n)
        Roots whose match stayed unclear at the finest step: a crossing of two modes.

    Notes
    -----
    Each step matches the roots to those of the step before by minimum total distance.
    Conjugate pairs and roots of one mode may pass each other freely; only a near tie
    between roots of different modes needs a finer step.
    """
    n = start.shape[0]
    labels, ambiguous = start_labels.copy(), np.zeros(start.shape, bool)
    values, rows = start, np.arange(n)
    for k in range(1, steps + 1):
        t0, t1 = (k - 1) / steps, k / steps
        nxt = end if k == steps else roots_at(t1, rows)
        labels, amb = _follow(roots_at, rows, t0, values, labels, t1, nxt, bisections)
        ambiguous |= amb
        values = nxt
    return labels, ambiguous


def _follow(roots_at, rows, t0, v0, l0, t1, v1, depth):
    """Labels of ``v1`` (at t1) from ``v0``, ``l0`` (at t0); halving unclear steps."""
    match = match_roots(v1, v0)
    labels = np.take_along_axis(l0, match, axis=1)
    clear = _clear_match(v1, v0, l0, match)
    ambiguous = np.zeros(v1.shape, bool)
    redo = np.nonzero(~clear)[0]
    if redo.size and depth > 0:
        tm = 0.5 * (t0 + t1)
        vm = roots_at(tm, rows[redo])
        lm, am = _follow(roots_at, rows[redo], t0, v0[redo], l0[redo], tm, vm, depth - 1)
        l1, a1 = _follow(roots_at, rows[redo], tm, vm, lm, t1, v1[redo], depth - 1)
        labels[redo], ambiguous[redo] = l1, a1 | _carry(am, vm, v1[redo])
    elif redo.size:
        ambiguous[redo] = True
    return labels, ambiguous


def _carry(flags, old, new):
    """Flags of ``old``'s roots carried to the nearest roots of ``new``."""
    return np.take_along_axis(flags, match_roots(new, old), axis=1)


def closed_loop_modes(A_cl, layout, B=None, C=None):
    """Roots, labels by participation assignment and, optionally, modal projections of B and C.

    Parameters
    ----------
    A_cl : ndarray, (N, n, n)
    layout : StateLayout
    B, C : ndarray, (N, n), optional
        Loop input and output vectors; when given, ``W B`` and ``C V`` are
        returned in the order of the roots (V the right eigenvectors, W = V^-1).

    Returns
    -------
    roots : Roots
        Labelled by assignment alone (:func:`relabel_from_nominal` adds the continuation).
    share : ndarray, (N, modes, n)
        :func:`mode_participation`, in the order of the roots.
    wb, cv : ndarray, complex, (N, n), or None
    """
    values, vectors = np.linalg.eig(A_cl)
    left = np.linalg.inv(vectors)
    share = mode_participation(vectors, left, layout)
    labels, ambiguity = participation_labels(share, layout)
    order = np.lexsort((np.abs(values), labels), axis=-1)
    take = lambda a: np.take_along_axis(a, order, axis=-1)
    roots = Roots(take(values), take(labels), layout.labels, take(ambiguity))
    share = np.take_along_axis(share, order[:, None, :], axis=-1)
    if B is None:
        return roots, share, None, None
    wb = np.einsum("kij,kj->ki", left, B)
    cv = np.einsum("kj,kji->ki", C, vectors)
    return roots, share, take(wb), take(cv)


def relabel_from_nominal(roots, share, nominal, roots_at):
    """Labels continued from the nominal vehicle where assignment disagrees with it.

    Parameters
    ----------
    roots : Roots
        Labelled by assignment (:func:`closed_loop_modes`).
    share : ndarray, (N, modes, n)
        Their participation.
    nominal : Roots
        The nominal vehicle's roots, one sample.
    roots_at : callable
        As for :func:`continued_labels`.

    Returns
    -------
    roots : Roots
        The assignment's labels where the nominal's labels, carried to the nearest
        dispersed roots, agree with them (two independent answers, one per method);
        :func:`continued_labels` elsewhere.
    order : ndarray, int, (N, n)
        Position in ``roots`` of each returned root (to reorder modal projections).
    """
    n = roots.values.shape[0]
    start = np.broadcast_to(nominal.values, roots.values.shape)
    start_labels = np.broadcast_to(nominal.labels, roots.labels.shape)
    carried = np.take_along_axis(start_labels, match_roots(roots.values, start), axis=1)
    redo = np.nonzero(np.any(carried != roots.labels, axis=1))[0]
    out = roots.take(np.arange(n))
    order = np.broadcast_to(np.arange(roots.values.shape[1]), roots.values.shape).copy()
    if redo.size:               # only these samples change labels, and so order
        labels, ambiguous = continued_labels(
            lambda t, rows: roots_at(t, redo[rows]), start[redo], start_labels[redo], roots.values[redo])
        values = roots.values[redo]
        sort = np.lexsort((np.abs(values), labels), axis=-1)
        take = lambda a: np.take_along_axis(a, sort, axis=-1)
        out.values[redo], out.labels[redo], out.ambiguous[redo] = take(values), take(labels), take(ambiguous)
        out.ambiguity[redo] = take(label_ambiguity(share[redo], labels))
        out.continued[redo] = True
        order[redo] = sort
    return out, order


def closed_loop_roots(A_cl, layout):
    """Roots and mode labels (by participation assignment) of closed-loop state matrices.

    Parameters
    ----------
    A_cl : ndarray, (N, n, n)
        Closed-loop state matrices (:meth:`dispersion.vehicle.Loop.closed_loop`).
    layout : StateLayout

    Returns
    -------
    Roots

    Examples
    --------
    >>> import numpy as np
    >>> from dispersion.vehicle.assembly import StateLayout
    >>> layout = StateLayout(("x", "y"), (("a", (0,)), ("b", (1,))))
    >>> r = closed_loop_roots(np.array([[[-1.0, 0.0], [0.0, -2.0]]]), layout)
    >>> r.values.real.tolist(), [r.names[i] for i in r.labels[0]]
    ([[-1.0, -2.0]], ['a', 'b'])
    """
    return closed_loop_modes(A_cl, layout)[0]
