"""solve_stack, the descriptor solve E^-1 [A B_u B_w], against numpy.linalg.solve (LAPACK gesv)."""
import numpy as np
import pytest

from dispersion.vehicle.assembly import solve_stack


@pytest.mark.parametrize("dtype", [float, complex])
def test_matches_lapack_with_pivoting(dtype):
    """Dense matrices whose first pivot is small force row exchanges. Tolerance: both are backward
    stable, so they agree to a few ulp times the condition number (kept below 1e3 here)."""
    rng = np.random.default_rng(4)
    N, n, m = 200, 10, 12
    E = np.eye(n) + 0.3 * rng.standard_normal((N, n, n))
    if dtype is complex:
        E = E + 0.3j * rng.standard_normal((N, n, n))
    E[:, 0, 0] = 1e-9                                  # a pivot that partial pivoting must avoid
    keep = np.linalg.cond(E) < 1e3
    E, R = E[keep], rng.standard_normal((int(keep.sum()), n, m)).astype(dtype)
    ref = np.linalg.solve(E, R)
    assert keep.sum() > 50
    np.testing.assert_allclose(solve_stack(E, R), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_mass_matrix_of_the_model():
    """The identity with inertial couplings (the vehicle's E): the same numbers as LAPACK."""
    rng = np.random.default_rng(5)
    E = np.tile(np.eye(8), (50, 1, 1))
    E[:, 3, [1, 5]] = rng.uniform(-2, 2, (50, 2))
    E[:, 6, 1] = rng.uniform(-2, 2, 50)
    R = rng.standard_normal((50, 8, 10))
    np.testing.assert_allclose(solve_stack(E, R), np.linalg.solve(E, R), rtol=1e-14, atol=1e-15)


def test_singular_matrix_raises_as_numpy_does():
    E = np.tile(np.eye(3), (4, 1, 1))
    E[2, 1, 1] = 0.0
    with pytest.raises(np.linalg.LinAlgError, match="Singular"):
        solve_stack(E, np.ones((4, 3, 2)))
