"""Closed-loop roots with mode labels, frequency and damping (section 4.3.2.1.1)."""
from dataclasses import dataclass

import numpy as np


@dataclass
class Roots:
    """Eigenvalues of a batch of closed-loop systems.

    Attributes
    ----------
    values : ndarray, complex, (N, n)
        Roots [rad/s], sorted per sample by label then frequency.
    labels : ndarray, int, (N, n)
        Index into ``names`` of the mode each root belongs to, by the largest
        participation factor of its eigenvector over the mode's states.
    names : tuple of str
        Mode names (``rigid_body``, ``slosh:<name>``, ``bending:<name>``,
        ``actuator``, ``rate_gyro``, ``integrator``, ``filter``).
    """

    values: np.ndarray
    labels: np.ndarray
    names: tuple

    @property
    def frequency(self):
        """Natural frequency |s| [rad/s], (N, n)."""
        return np.abs(self.values)

    @property
    def damping(self):
        """Damping ratio -Re(s)/|s| [-], (N, n); 1 for a root at the origin."""
        w = np.abs(self.values)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(w > 0, -self.values.real / np.where(w > 0, w, 1), 1.0)

    @property
    def stable(self):
        """True where every root has a negative real part, (N,)."""
        return np.all(self.values.real < 0, axis=-1)

    def mode(self, name):
        """The least damped root of mode ``name`` with Im >= 0, (N,) complex.

        NaN where the sample has no root of that mode.
        """
        k = self.names.index(name)
        mask = (self.labels == k) & (self.values.imag >= 0)
        zeta = np.where(mask, self.damping, np.inf)
        pick = np.argmin(zeta, axis=-1)
        out = np.take_along_axis(self.values, pick[:, None], axis=-1)[:, 0]
        return np.where(mask.any(axis=-1), out, np.nan + 0j)


def participation_labels(vectors, left, layout):
    """Mode label of each eigenvector by participation factors.

    Parameters
    ----------
    vectors : ndarray, complex, (N, n, n)
        Right eigenvectors in columns.
    left : ndarray, complex, (N, n, n)
        Their inverse (left eigenvectors in rows).
    layout : StateLayout

    Returns
    -------
    ndarray, int, (N, n)

    Notes
    -----
    The participation of state k in mode i is |v_ki w_ik| with W = V^-1
    (left eigenvectors); it does not depend on the states' units, so a
    filter state and an attitude angle compare fairly.
    """
    part = np.abs(vectors * np.swapaxes(left, -1, -2))        # (N, state, mode)
    member = np.zeros((len(layout.blocks), vectors.shape[-1]))
    for b, (_, idx) in enumerate(layout.blocks):
        member[b, list(idx)] = 1.0
    return np.argmax(member @ part, axis=1)                  # (N, block, mode) -> (N, mode)


def closed_loop_modes(A_cl, layout, B=None, C=None):
    """Roots, mode labels and, optionally, the modal projections of B and C.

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
    wb, cv : ndarray, complex, (N, n), or None
    """
    values, vectors = np.linalg.eig(A_cl)
    left = np.linalg.inv(vectors)
    labels = participation_labels(vectors, left, layout)
    order = np.lexsort((np.abs(values), labels), axis=-1)
    take = lambda a: np.take_along_axis(a, order, axis=-1)
    roots = Roots(take(values), take(labels), layout.labels)
    if B is None:
        return roots, None, None
    wb = np.einsum("kij,kj->ki", left, B)
    cv = np.einsum("kj,kji->ki", C, vectors)
    return roots, take(wb), take(cv)


def closed_loop_roots(A_cl, layout):
    """Roots and mode labels of closed-loop state matrices.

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
