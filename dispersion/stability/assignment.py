"""Minimum-cost assignment of a batch of square cost matrices, compiled.

:func:`scipy.optimize.linear_sum_assignment` solves one matrix per call; mode
labelling needs one small assignment (14-20 roots) per sample and continuation
step, so the same algorithm runs here over a whole batch in one compiled call.
"""
import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _assign_one(cost, col4row, u, v, shortest, path, row4col, remaining, SR, SC):
    """Shortest augmenting path (Jonker-Volgenant as in Crouse 2016, scipy's LSAP) on one matrix."""
    n = cost.shape[0]
    u[:] = 0.0
    v[:] = 0.0
    col4row[:] = -1
    row4col[:] = -1
    path[:] = -1
    for cur in range(n):
        for j in range(n):
            shortest[j] = np.inf
            remaining[j] = n - j - 1
            SC[j] = False
            SR[j] = False
        num_remaining = n
        min_val = 0.0
        i = cur
        sink = -1
        while sink == -1:
            SR[i] = True
            index = -1
            lowest = np.inf
            for it in range(num_remaining):
                j = remaining[it]
                r = min_val + cost[i, j] - u[i] - v[j]
                if r < shortest[j]:
                    path[j] = i
                    shortest[j] = r
                if shortest[j] < lowest or (shortest[j] == lowest and row4col[j] == -1):
                    lowest = shortest[j]
                    index = it
            min_val = lowest
            if index == -1 or not np.isfinite(min_val):
                return False
            j = remaining[index]
            if row4col[j] == -1:
                sink = j
            else:
                i = row4col[j]
            SC[j] = True
            num_remaining -= 1
            remaining[index] = remaining[num_remaining]
        u[cur] += min_val
        for r_ in range(n):
            if SR[r_] and r_ != cur:
                u[r_] += min_val - shortest[col4row[r_]]
        for j in range(n):
            if SC[j]:
                v[j] -= min_val - shortest[j]
        j = sink
        while True:
            r_ = path[j]
            row4col[j] = r_
            nxt = col4row[r_]
            col4row[r_] = j
            j = nxt
            if r_ == cur:
                break
    return True


@njit(cache=True, nogil=True)
def _assign_batch(cost, out, ok):
    n = cost.shape[1]
    u = np.empty(n)
    v = np.empty(n)
    shortest = np.empty(n)
    path = np.empty(n, np.int64)
    row4col = np.empty(n, np.int64)
    remaining = np.empty(n, np.int64)
    SR = np.empty(n, np.bool_)
    SC = np.empty(n, np.bool_)
    for k in range(cost.shape[0]):
        ok[k] = _assign_one(cost[k], out[k], u, v, shortest, path, row4col, remaining, SR, SC)


def batched_assignment(cost):
    """Column assigned to each row of each matrix, minimising the total cost.

    Parameters
    ----------
    cost : ndarray, (N, n, n)
        Finite costs; row i of matrix k costs ``cost[k, i, j]`` in column j.

    Returns
    -------
    ndarray, int, (N, n)
        ``col[k, i]``: the column of row i, a permutation of 0..n-1 per matrix; the
        assignment of :func:`scipy.optimize.linear_sum_assignment` (same algorithm,
        so the same columns wherever the optimum is unique). Matrices whose rows each have
        a distinct cheapest column are answered by that, without the search.

    Examples
    --------
    >>> import numpy as np
    >>> batched_assignment(np.array([[[4.0, 1.0], [2.0, 0.0]]])).tolist()
    [[1, 0]]
    """
    cost = np.ascontiguousarray(cost, dtype=float)
    if cost.ndim != 3 or cost.shape[1] != cost.shape[2]:
        raise ValueError(f"batched_assignment needs (N, n, n) costs, not {cost.shape}")
    if not np.all(np.isfinite(cost)):
        raise ValueError("batched_assignment needs finite costs")
    # where every row's cheapest column is its own, that is the optimum: no search needed
    out = np.argmin(cost, axis=2)
    n = cost.shape[1]
    hard = np.nonzero(np.any(np.sort(out, axis=1) != np.arange(n), axis=1))[0]
    if hard.size:
        col = np.empty((hard.size, n), np.int64)
        ok = np.empty(hard.size, np.bool_)
        _assign_batch(np.ascontiguousarray(cost[hard]), col, ok)
        if not ok.all():                       # finite costs always have a perfect assignment
            raise RuntimeError("assignment failed on finite costs")
        out[hard] = col
    return out
