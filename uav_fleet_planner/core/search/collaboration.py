"""Algorithm 1's collaboration loop (lines 32-47).

While UAV ``j`` has spare time, it takes the abandoned node nearest to its current (last)
position and appends it to its route, before the flight to the end point.

Paper ambiguities and the choices made here:

- line 45 adds only the flight to the new node to ``T_U_j``; here the whole route, including the
  return to the end point, must stay within budget, so returned plans are always feasible;
- the loop stops at the first nearest node that no longer fits (``while T_U_j < T_max``), rather
  than searching farther nodes;
- UAVs take their turn in index order, once per decoding.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .evaluate import fits, insert_at, insertion_cost


@njit(cache=True)
def collaborate(inst, state):
    """Let each UAV with spare time take nearest abandoned nodes while its budget allows;
    returns the number of nodes taken."""
    D, prize, allowed = inst[0], inst[1], inst[6]
    rt, rl, where = state[0], state[1], state[3]
    q, n = allowed.shape
    taken = 0
    for j in range(q):
        while True:
            last, end = rt[j, rl[j]], rt[j, rl[j] + 1]
            nearest, best = -1, np.inf
            for v in range(n):
                if where[v] < 0 and allowed[j, v] and prize[v] > 0 and D[last, v] < best:
                    nearest, best = v, D[last, v]
            if nearest < 0 or not fits(inst, state, j, insertion_cost(inst, state, nearest, j, last, end)):
                break
            insert_at(inst, state, nearest, j, rl[j])
            taken += 1
    return taken
