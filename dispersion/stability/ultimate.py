"""Ultimate state response: steady state and ramp following (section 4.2.1.3.2, eqs 11-16).

For a stable closed loop with transfer function T(s) from an input to an output, the final
value theorem (eq 11) gives the response to a unit step as ``T(0)``, and the partial fractions
of eqs 12-13 give the response to a unit ramp as ``A_1 t + A_2`` once the transient has died,
with ``A_1 = T(0)`` and ``A_2 = T'(0)``. Eq 15 writes them from the coefficients of T; here
they come from the closed-loop state space ``(A, B, C, D)`` of the scenario's whole vehicle:

    T(s) = D + C (sI - A)^-1 B = [D - C A^-1 B] + [-C A^-2 B] s + O(s^2)

Inputs are the attitude command ``psi_c`` (entering the error as ``K_psi psi_c``, Figure 2)
and the wind angle of attack ``alpha_w`` (eq 1). Outputs are the attitude ``psi``, the angle
of attack ``alpha``, the engine deflection ``xi`` and, where the vehicle keeps its lateral
velocity (finite V), the drift rate ``v``. So, per unit input:

* a constant wind leaves ``psi -> A_1`` and a drift rate ``v -> A_1``; the lateral drift
  ``y = integral v dt`` then grows as ``A_1 t + A_2`` of the ``drift_rate`` row;
* a ramp command ``psi_c = t`` gives ``psi -> A_1 t + A_2``: a velocity gain A_1 (1 with the
  integrator) and a time lag ``-A_2`` (eq 16: ``K_R - mu_beta/(K_A mu_xi K_I)``).
"""
from dataclasses import dataclass

import numpy as np

from dispersion.vehicle.assembly import open_loop, plant_and_autopilot

#: inputs of the ultimate-state response, their units (angles in rad)
INPUTS = ("command", "wind")
#: outputs and the dimensions of their A1 and A2 per rad of input (for the file's units; "-" is rad)
OUTPUTS = {"psi": ("-", "time"), "alpha": ("-", "time"), "xi": ("-", "time"), "drift_rate": ("velocity", "length")}
#: a coefficient below this fraction of the magnitudes of its terms is their cancellation: 0
CANCELLED = 1e-10
#: a closed-loop root this close to the origin, relative to the size of A, is taken as at it
ORIGIN_TOLERANCE = 1e-9


@dataclass
class ClosedLoopIO:
    """Closed loop from (psi_c, alpha_w) to named outputs, for a batch.

    Attributes
    ----------
    A : ndarray, (N, n, n)
    B : ndarray, (N, n, 2)
        Columns: the command psi_c [rad] and the wind angle of attack alpha_w [rad].
    C : ndarray, (N, k, n)
    D : ndarray, (N, k, 2)
    outputs : tuple of str
        Names of the k outputs (:data:`OUTPUTS` the model has).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    outputs: tuple


def closed_loop_io(structure, p):
    """The closed loop of the scenario's vehicle with the command and the wind as inputs.

    The loop is broken at the error signal (:func:`~dispersion.vehicle.assembly.open_loop`):
    ``x' = A x + B e``, feedback ``y = C x + D e + D_w alpha_w``, and the error is
    ``e = K_psi psi_c - y``, the attitude command compared with the attitude through the
    position gain as in Figure 2 (``K_psi = 1`` there). An output ``c x_p + d_u xi_c + d_w
    alpha_w`` of the vehicle sees the engine command ``xi_c = C_k x_k + D_k e`` of the autopilot
    where it has a direct part (the ideal actuator's deflection, an acceleration).

    Parameters
    ----------
    structure : Structure
    p : dict of str to ndarray
        Batch of SI parameters, each (N,).

    Returns
    -------
    ClosedLoopIO
    """
    loop = open_loop(structure, p)
    desc, standard, _, ctrl = plant_and_autopilot(structure, p)
    N, n = loop.A.shape[:2]
    n_p = loop.n_plant
    g = 1.0 / (1.0 + loop.D)
    # e = g (K_psi psi_c - C x - D_w alpha_w): the error in the states and the two inputs
    e_x = -g[:, None] * loop.C
    e_u = np.stack([g * p["autopilot.K_psi"], -g * loop.D_w], axis=-1)               # (N, 2)
    A = loop.closed_loop()
    B = np.stack([loop.B * e_u[:, None, 0], loop.closed_loop_wind()], axis=-1)
    names = tuple(name for name in OUTPUTS if name in desc.outputs or name == "xi")
    C = np.zeros((N, len(names), n), A.dtype)
    D = np.zeros((N, len(names), 2), A.dtype)
    zero = np.zeros(N, A.dtype)
    for i, name in enumerate(names):
        if name in desc.outputs:
            c, d_u, d_w = desc.output(name, *standard)
        else:                                  # the ideal actuator: the deflection is the command
            c, d_u, d_w = np.zeros((N, n_p), A.dtype), np.ones(N, A.dtype), zero
        # xi_c = C_k x_k + D_k e
        C[:, i, :n_p] = c
        C[:, i, n_p:] = d_u[:, None] * ctrl.C
        C[:, i] += (d_u * ctrl.D)[:, None] * e_x
        D[:, i] = (d_u * ctrl.D)[:, None] * e_u
        D[:, i, 1] += d_w
    return ClosedLoopIO(A, B, C, D, names)


def low_frequency_expansion(A, B, C, D):
    """The first two terms of ``T(s) = D + C (sI - A)^-1 B`` about s = 0.

    Parameters
    ----------
    A : ndarray, (N, n, n)
        Nonsingular.
    B : ndarray, (N, n, m)
    C : ndarray, (N, k, n)
    D : ndarray, (N, k, m)

    Returns
    -------
    T0, T1 : ndarray, (N, k, m)
        ``T(0) = D - C A^-1 B`` and ``T'(0) = -C A^-2 B`` (the A_1 and A_2 of eq 13). An entry
        below :data:`CANCELLED` of ``|C_k| |x_m| + |D_km|`` (x = A^-1 B or A^-2 B, 2-norms: the
        size of what it is computed from) is rounding, and exactly 0: the integrator's zero
        attitude error under a constant wind comes out of the solve as 1e-17, not 0.
    """
    x = np.linalg.solve(A, B)
    y = np.linalg.solve(A, x)
    t0, t1 = D - C @ x, -C @ y
    c = np.linalg.norm(C, axis=-1)[..., :, None]                      # (N, k, 1)
    size = lambda v: c * np.linalg.norm(v, axis=-2)[..., None, :]     # (N, k, m)
    return (np.where(np.abs(t0) <= CANCELLED * (size(x) + np.abs(D)), 0.0, t0),
            np.where(np.abs(t1) <= CANCELLED * size(y), 0.0, t1))


@dataclass
class UltimateState:
    """Steady-state and ramp coefficients of a batch (eqs 11-16).

    Attributes
    ----------
    inputs : tuple of str
        ``("command", "wind")``: psi_c and alpha_w [rad].
    outputs : tuple of str
        ``psi``, ``alpha``, ``xi`` [rad] and, with finite V, ``drift_rate`` [m/s].
    A1 : ndarray, (N, k, m)
        Step final value T(0) (eq 11), the slope of the ramp response (eqs 13, 15);
        [output unit per rad of input].
    A2 : ndarray, (N, k, m)
        Offset T'(0) of the ramp response (eqs 13, 15) [output unit x s per rad].
    reason : ndarray of str, (N,)
        ``""`` where the final value theorem applies; otherwise why A1 and A2 are NaN
        (an unstable closed loop, or a root at the origin: the response never settles).
    """

    inputs: tuple
    outputs: tuple
    A1: np.ndarray
    A2: np.ndarray
    reason: np.ndarray

    def coefficient(self, output, input_, which="A1"):
        """One coefficient over the batch, (N,)."""
        arr = self.A1 if which == "A1" else self.A2
        return arr[:, self.outputs.index(output), self.inputs.index(input_)]


def ultimate_state_response(structure, p):
    """Steady state under a constant wind and ramp following of the closed loop (eqs 11-16).

    Parameters
    ----------
    structure : Structure
    p : dict of str to ndarray
        Batch of SI parameters, each (N,).

    Returns
    -------
    UltimateState

    Notes
    -----
    The final value theorem holds for a stable system only (eq 11): where a closed-loop root
    has a positive real part the coefficients are NaN. A root at the origin (within
    :data:`ORIGIN_TOLERANCE` of it relative to the size of the closed-loop matrix; the drift
    root of a minimum-drift vehicle, section 4.2.4.3) leaves the responses it takes part in
    unsettled (NaN), while an input that does not excite it, or an output that does not see
    it, still settles: those coefficients are those of the loop with that root moved off the
    origin along its own eigenvectors (:func:`deflated_origin`), which leaves every other
    mode unchanged.

    Examples
    --------
    Eq 16 on the max-q vehicle of Tables 1-2: ``psi`` follows a ramp command with unit
    velocity gain and ``A_2 = -(K_R - mu_beta/(K_A mu_xi K_I))`` = -(0.310 - 3.407/(1.75 x
    3.901 x 0.185)) = +2.388 s: the vehicle leads the command.

    >>> from pathlib import Path
    >>> import dispersion
    >>> from dispersion.scenario import read_scenario
    >>> from dispersion.vehicle import batch_parameters
    >>> path = Path(dispersion.__file__).parents[1] / "scenarios" / "seed_rigid_maxq.toml"
    >>> c = read_scenario(path).condition("maxq")
    >>> u = ultimate_state_response(c.structure, batch_parameters(c, 1))
    >>> [round(float(u.coefficient("psi", "command", a)[0]), 3) for a in ("A1", "A2")]
    [1.0, 2.388]
    """
    io = closed_loop_io(structure, p)
    N = io.A.shape[0]
    lam = np.linalg.eigvals(io.A)
    size = np.max(np.abs(io.A), axis=(-2, -1))
    origin = np.abs(lam) <= ORIGIN_TOLERANCE * size[:, None]
    unstable = np.any((lam.real > 0) & ~origin, axis=-1)
    reason = np.where(unstable, "closed loop unstable: no final value (eq 11)",
                      np.where(origin.any(axis=-1), "a closed-loop root at the origin: the responses "
                               "it takes part in do not settle", ""))
    shape = (N, len(io.outputs), len(INPUTS))
    A1, A2 = np.full(shape, np.nan), np.full(shape, np.nan)
    plain = ~unstable & ~origin.any(axis=-1)
    if plain.any():
        t0, t1 = low_frequency_expansion(io.A[plain], io.B[plain], io.C[plain], io.D[plain])
        A1[plain], A2[plain] = t0.real, t1.real
    drift = ~unstable & origin.any(axis=-1)
    if drift.any():
        A, settles = deflated_origin(io.A[drift], io.B[drift], io.C[drift], radius=size[drift] * ORIGIN_TOLERANCE)
        t0, t1 = low_frequency_expansion(A, io.B[drift], io.C[drift], io.D[drift])
        A1[drift], A2[drift] = np.where(settles, t0.real, np.nan), np.where(settles, t1.real, np.nan)
    return UltimateState(INPUTS, io.outputs, A1, A2, reason)


def deflated_origin(A, B, C, radius):
    """Move the roots of ``A`` at the origin to ``-max|A|``, and say which responses never saw them.

    Parameters
    ----------
    A : ndarray, (N, n, n)
    B : ndarray, (N, n, m)
    C : ndarray, (N, k, n)
    radius : ndarray, (N,)
        Roots with |s| at most this are at the origin.

    Returns
    -------
    A_shifted : ndarray, (N, n, n)
        ``A - max|A| V_0 W_0``, V_0 the right eigenvectors of the roots at the origin and W_0
        the matching rows of V^-1: the same eigenvectors, the other roots unchanged.
    settles : ndarray, bool, (N, k, m)
        True where input m does not excite those roots or output k does not see them (relative
        projection below :data:`ORIGIN_TOLERANCE`): there T(s) is the same for both matrices.
    """
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    zero = (np.abs(lam) <= np.asarray(radius)[:, None]).astype(float)        # (N, n)
    V0, W0 = V * zero[:, None, :], W * zero[:, :, None]                      # other roots' columns/rows 0
    scale = np.max(np.abs(A), axis=(-2, -1))[:, None, None]
    shifted = (A - scale * (V0 @ W0)).real
    norm = lambda x, axis: np.sqrt(np.sum(np.abs(x) ** 2, axis=axis))
    seen = norm(C @ V0, -1) / (norm(C, -1) * norm(V0, (-2, -1))[:, None] + 1e-300)
    excited = norm(W0 @ B, -2) / (norm(W0, (-2, -1))[:, None] * norm(B, -2) + 1e-300)
    return shifted, (seen[:, :, None] <= ORIGIN_TOLERANCE) | (excited[:, None, :] <= ORIGIN_TOLERANCE)
