"""Resolve a batch of parameter sets into the coefficients the equations use.

All functions are complex-safe (no ``abs``, no comparisons on values) so the
assembly can be differentiated by complex step (zones of exclusion, RSS); the one
comparison, in :func:`moment_coefficients`, is on its ``anchor``, the condition's
own real values.
"""
from types import SimpleNamespace

import numpy as np

from dispersion.scenario.schema import MOMENTS, moment_from_arm


def batch_parameters(condition, n=1, overrides=None):
    """Broadcast a condition's nominal parameters to a batch.

    Parameters
    ----------
    condition : Condition
    n : int
        Batch size N.
    overrides : dict of str to array_like, optional
        Parameter paths to arrays of shape (N,) (or scalars) replacing the
        nominal values.

    Returns
    -------
    dict of str to ndarray, each of shape (N,)
    """
    out = {k: np.full(n, v) for k, v in condition.params.items()}
    for key, value in (overrides or {}).items():
        if key not in out:
            raise KeyError(key)
        out[key] = np.broadcast_to(np.asarray(value), (n,)).copy()
    return out


def moment_coefficients(p, anchor=None):
    """The moment coefficients mu_alpha and mu_c of eq 4: the one derivation of them.

    The stability analysis (through :func:`rigid_body_coefficients`) and the fly-through (through
    :func:`~dispersion.loads.trajectory.nominal_parameters`) both take them from here, so that
    they analyse and fly the same vehicle.

    Parameters
    ----------
    p : dict of str to array_like
        SI parameters, each (N,) or a scalar.
    anchor : dict of str to float, optional
        The condition's own parameters, when ``p`` is that condition scheduled at one time of its
        ascent (where every coefficient is derived, as the table cannot hold them).

    Returns
    -------
    dict of str to ndarray
        ``rigid_body.mu_alpha`` and ``rigid_body.mu_c`` [1/s^2]; None where neither stated nor
        derivable.

    Notes
    -----
    Precedence: a coefficient ``p`` states wins over its force, arm and inertia, which the
    scenario loader holds to within
    :data:`~dispersion.scenario.schema.MOMENT_TOLERANCE` of it; one not stated is
    ``F_alpha l_alpha / I`` or ``T_c l_c / I`` (eq 4). A dispersed force, arm or inertia then
    moves a stated coefficient in neither analysis: disperse the coefficient itself (Table 3).

    With ``anchor``, a coefficient the condition states follows force x arm / inertia through
    the flight, scaled to the stated value at the condition:

        mu(t) = mu_stated [F l / I](t) / [F l / I]_condition

    so that the fly-through, frozen at the condition, is the stability analysis' vehicle exactly,
    and the table still shapes the history. Where the condition cannot derive the coefficient
    (a force, arm or inertia missing) the stated value holds throughout.
    """
    out = {}
    for mu in MOMENTS:
        derived = moment_from_arm(p, mu)
        if anchor is None:
            stated = p.get(mu)
            out[mu] = derived if stated is None else stated
            continue
        stated, at_condition = anchor.get(mu), moment_from_arm(anchor, mu)
        if stated is None or (at_condition is not None and at_condition == 0):
            out[mu] = derived          # nothing stated, or a zero agreeing with its zero force
        elif derived is None or at_condition is None:
            out[mu] = stated
        else:
            out[mu] = stated * (derived / at_condition)
    return out


def rigid_body_coefficients(p):
    """Moment and force coefficients of the rigid body, eq 1.

    Returns mu_alpha, mu_c [1/s^2] (:func:`moment_coefficients`: stated values win over
    force x arm / inertia); F_alpha/M, T_c/M [m/s^2 per rad]; and I, M where known.
    """
    g = p.get
    mu = moment_coefficients(p)
    mu_alpha, mu_c = mu["rigid_body.mu_alpha"], mu["rigid_body.mu_c"]
    M = g("rigid_body.M")
    inertia = g("rigid_body.I")
    if inertia is None and M is not None and g("rigid_body.T_c") is not None and g("rigid_body.l_c") is not None:
        inertia = g("rigid_body.T_c") * g("rigid_body.l_c") / mu_c
    fa_m = tc_m = None
    if M is not None:
        fa, l_alpha = g("rigid_body.F_alpha"), g("rigid_body.l_alpha")
        if fa is not None:
            fa_m = fa / M
        elif l_alpha is not None:
            fa_m = mu_alpha * inertia / (l_alpha * M)
        tc_m = g("rigid_body.T_c") / M
    return SimpleNamespace(mu_alpha=mu_alpha, mu_c=mu_c, Fa_M=fa_m, Tc_M=tc_m, I=inertia, M=M,
                           V=g("rigid_body.V"), A_x=g("rigid_body.A_x"),
                           l_c=g("rigid_body.l_c"), T_c=g("rigid_body.T_c"),
                           T_f=g("rigid_body.T_f"))


def slosh_coefficients(p, name, pendulum):
    """Spring-mass-couple form of a slosh mode (eq 184, Table 8).

    A pendulum (hinge l, length L) is the spring-mass with the mass
    responding to the lateral acceleration at station ``x_q = l - L`` and
    its spring force acting on the vehicle at ``x_f = l`` (Table 8 with
    l_ls = l - L, m'_q = 0, m'_z = L K).

    Returns
    -------
    SimpleNamespace
        M, K = M omega^2, c = 2 zeta omega M, omega, zeta, x_q, x_f.
    """
    g = lambda key: p[f"slosh.{name}.{key}"]
    M, omega, zeta = g("M"), g("omega"), g("zeta")
    K = M * omega**2
    if pendulum:
        x_q = g("l") - g("L")
        x_f = g("l")
    else:
        x_q = g("l_s") + g("m_q") / M
        x_f = g("l_s") + g("m_z") / K
    return SimpleNamespace(M=M, K=K, c=2 * zeta * omega * M, omega=omega, zeta=zeta, x_q=x_q, x_f=x_f)


def bending_coefficients(p, name):
    """Modal parameters of bending mode ``name`` (Tables 5 and 6, eqs 125-128)."""
    keys = ("omega", "zeta", "m", "phi_T", "sigma_T", "sigma_PG", "sigma_RG", "phi_a")
    return SimpleNamespace(**{k: p[f"bending.{name}.{k}"] for k in keys})


def engine_coefficients(p, structure):
    """Engine inertia terms of eqs 125-127 (zero without tail-wags-dog)."""
    if not structure.tail_wags_dog:
        zero = np.zeros_like(p["autopilot.K_A"])
        return SimpleNamespace(M_R=zero, l_R=zero, I_R=zero, on=False)
    return SimpleNamespace(M_R=p["actuator.M_R"], l_R=p["actuator.l_R"], I_R=p["actuator.I_R"], on=True)
