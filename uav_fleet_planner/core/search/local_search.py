"""The memetic step: compiled local search within and between routes, and an iterated local
search (ruin & recreate) used to improve DE individuals.

Every move keeps the plan feasible and improves the lexicographic objective (more prize, then
less total time), so :func:`local_search` terminates:

- within a route: 2-opt and or-opt (segments of 1-3 nodes, either orientation);
- between routes: relocate a node to another route and exchange two nodes in place, when that
  lowers the total time;
- with abandoned nodes: insert them by best prize / extra-time ratio, and replace a visited node
  by a nearby abandoned one of higher prize (or equal prize and less time).

A move's gain depends only on the routes it changes, so a pass tries only the moves on a route
changed since the last pass found nothing there (the route is *settled* until then); an ILS
step starts its local search from the plan it ruined, a local optimum, so only the moves on the
routes the ruin and recreate changed are tried at first. The moves made are the same as trying
every move each pass, in the same order: the same plans, in less time.

The ILS's ruin abandons a random node and its visited neighbours or a stretch of one route; once
the tight elite walk stalls it also empties whole routes and restarts them from an abandoned
node where much abandoned prize lies (:func:`reseed`), the operator of each step drawn by
adaptive weights (ALNS).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .evaluate import (
    IMPROVEMENT_EPS,
    assign_state,
    best_insertion,
    better,
    collected,
    copy_state,
    fits,
    insert_at,
    now,
    recreate,
    refresh,
    remove_at,
    same_route,
)


@njit(cache=True)
def two_opt(inst, state, k):
    """Reverse segments of route ``k`` while that shortens it."""
    D = inst[0]
    rt, rl = state[0], state[1]
    L = rl[k]
    changed = False
    improved = True
    while improved:
        improved = False
        for i in range(L - 1):
            for j in range(i + 2, L + 1):
                a, b, c, d = rt[k, i], rt[k, i + 1], rt[k, j], rt[k, j + 1]
                if D[a, c] + D[b, d] - D[a, b] - D[c, d] < -IMPROVEMENT_EPS:
                    rt[k, i + 1 : j + 1] = rt[k, i + 1 : j + 1][::-1].copy()
                    improved = changed = True
    if changed:
        refresh(inst, state, k)
    return changed


@njit(cache=True)
def or_opt(inst, state, k):
    """Move segments of 1-3 nodes to a better place of route ``k`` (possibly reversed)."""
    D = inst[0]
    rt, rl = state[0], state[1]
    L = rl[k]
    changed = False
    improved = True
    while improved:
        improved = False
        for s in range(1, 4):
            for i in range(1, L - s + 2):
                first, last = rt[k, i], rt[k, i + s - 1]
                prev, nxt = rt[k, i - 1], rt[k, i + s]
                gain = D[prev, first] + D[last, nxt] - D[prev, nxt]
                best, best_j, best_rev = -IMPROVEMENT_EPS, -1, False
                for j in range(L + 1):
                    if i - 1 <= j <= i + s - 1:
                        continue
                    a, b = rt[k, j], rt[k, j + 1]
                    fwd = D[a, first] + D[last, b] - D[a, b] - gain
                    rev = D[a, last] + D[first, b] - D[a, b] - gain
                    if fwd < best:
                        best, best_j, best_rev = fwd, j, False
                    if rev < best:
                        best, best_j, best_rev = rev, j, True
                if best_j >= 0:
                    seg = rt[k, i : i + s].copy()
                    if best_rev:
                        seg = seg[::-1].copy()
                    row = rt[k, : L + 2].copy()
                    out = 0
                    for p in range(L + 2):
                        if i <= p < i + s:
                            continue
                        rt[k, out] = row[p]
                        out += 1
                        if p == best_j:
                            for x in seg:
                                rt[k, out] = x
                                out += 1
                    improved = changed = True
    if changed:
        refresh(inst, state, k)
    return changed


@njit(cache=True, inline="always")
def removal_gain(inst, state, v):
    """Time saved by abandoning visited node ``v``."""
    D, service, speed = inst[0], inst[2], inst[3]
    rt, where, pos = state[0], state[3], state[4]
    k, p = where[v], pos[v]
    a, b = rt[k, p - 1], rt[k, p + 1]
    return (D[a, v] + D[v, b] - D[a, b]) / speed[k] + service[v]


@njit(cache=True, inline="always")
def settled(state, ref, k):
    """Whether route ``k`` is as it was when a pass last found no move on it (``ref``: the
    route durations then, NaN for routes changed since; see :func:`settle`)."""
    return state[2][k] == ref[k]


@njit(cache=True)
def settle(state, ref, moved):
    """After a pass: the routes it did not change are settled at their duration, those it changed
    are not (a move on two routes not changed since a pass found it not improving still isn't)."""
    for k in range(len(ref)):
        ref[k] = np.nan if moved[k] else state[2][k]


@njit(cache=True)
def relocate_pass(inst, state, ref):
    """Move single nodes to the cheapest position of another route when total time drops; only
    pairs of routes of which one is not :func:`settled` in ``ref`` are tried (``ref`` is updated)."""
    allowed = inst[6]
    where, pos = state[3], state[4]
    q, n = allowed.shape
    moved = np.zeros(q, dtype=np.bool_)
    for v in range(n):
        a = where[v]
        if a < 0:
            continue
        a_settled = settled(state, ref, a)
        gain = removal_gain(inst, state, v)
        best, best_b, best_p = gain - IMPROVEMENT_EPS, -1, 0
        for b in range(q):
            if b == a or not allowed[b, v] or (a_settled and settled(state, ref, b)):
                continue
            c, p = best_insertion(inst, state, v, b)
            if c < best and fits(inst, state, b, c):
                best, best_b, best_p = c, b, p
        if best_b >= 0:
            remove_at(inst, state, a, pos[v])
            insert_at(inst, state, v, best_b, best_p)
            moved[a] = moved[best_b] = True
    settle(state, ref, moved)
    return moved.any()


@njit(cache=True)
def swap_pass(inst, state, ref):
    """Exchange two nearby nodes of different routes in place when total time drops; only on
    pairs of routes of which one is not :func:`settled` in ``ref`` (``ref`` is updated)."""
    D, service, speed, allowed, near = inst[0], inst[2], inst[3], inst[6], inst[7]
    rt, where, pos = state[0], state[3], state[4]
    n = len(where)
    moved = np.zeros(len(ref), dtype=np.bool_)
    for v in range(n):
        if where[v] < 0:  # (a swap leaves it so)
            continue
        for w in near[v]:
            a, b = where[v], where[w]
            if b < 0 or a == b or not (allowed[b, v] and allowed[a, w]):
                continue
            if settled(state, ref, a) and settled(state, ref, b):
                continue
            pv, nv = rt[a, pos[v] - 1], rt[a, pos[v] + 1]
            pw, nw = rt[b, pos[w] - 1], rt[b, pos[w] + 1]
            da = (D[pv, w] + D[w, nv] - D[pv, v] - D[v, nv]) / speed[a] + service[w] - service[v]
            db = (D[pw, v] + D[v, nw] - D[pw, w] - D[w, nw]) / speed[b] + service[v] - service[w]
            if da + db < -IMPROVEMENT_EPS and fits(inst, state, a, da) and fits(inst, state, b, db):
                rt[a, pos[v]], rt[b, pos[w]] = w, v
                refresh(inst, state, a)
                refresh(inst, state, b)
                moved[a] = moved[b] = True
    settle(state, ref, moved)
    return moved.any()


@njit(cache=True)
def cheapest_three(inst, state, u, k, cost, at):
    """The three cheapest travel-time insertions of ``u`` into route ``k``, ascending, into
    ``cost`` and ``at`` (their positions; ``inf`` and -1 where the route has fewer)."""
    D, speed = inst[0], inst[3]
    rt, rl = state[0], state[1]
    cost[:] = np.inf
    at[:] = -1
    for p in range(rl[k] + 1):
        c = (D[rt[k, p], u] + D[u, rt[k, p + 1]] - D[rt[k, p], rt[k, p + 1]]) / speed[k]
        if c < cost[2]:
            i = 2
            while i > 0 and c < cost[i - 1]:
                cost[i], at[i] = cost[i - 1], at[i - 1]
                i -= 1
            cost[i], at[i] = c, p


@njit(cache=True)
def replace_pass(inst, state, ref, out):
    """Swap a visited node for a nearby abandoned one of higher prize (or same prize, less time).

    Only where the route is not :func:`settled` in ``ref`` or the abandoned node is not settled
    out (``out[u]``: abandoned throughout the last pass, which found nothing for it); both are
    updated. The
    abandoned node's cheapest insertions are found once per route it could join (the three
    cheapest, since the two positions beside the replaced node are not open), not per neighbour."""
    D, prize, service, speed, allowed, near = inst[0], inst[1], inst[2], inst[3], inst[6], inst[7]
    rt, where, pos = state[0], state[3], state[4]
    n, q = len(where), len(state[1])
    cost = np.empty((q, 3))
    at = np.empty((q, 3), dtype=np.int64)
    done = np.zeros(q, dtype=np.bool_)
    moved = np.zeros(q, dtype=np.bool_)
    stays_out = where < 0  # abandoned throughout the pass and nothing found for them
    for u in range(n):
        if where[u] >= 0 or prize[u] <= 0:
            continue
        done[:] = False
        best_gain, best_time, best_w = 0.0, 0.0, -1
        for w in near[u]:
            k = where[w]
            if k < 0 or not allowed[k, u] or prize[u] < prize[w] - IMPROVEMENT_EPS:
                continue
            if out[u] and settled(state, ref, k):
                continue
            if not done[k]:
                cheapest_three(inst, state, u, k, cost[k], at[k])
                done[k] = True
            pw = pos[w]
            removal = removal_gain(inst, state, w)
            a, b = rt[k, pw - 1], rt[k, pw + 1]
            ins = (D[a, u] + D[u, b] - D[a, b]) / speed[k]
            for i in range(3):
                if at[k, i] != pw - 1 and at[k, i] != pw:
                    ins = min(ins, cost[k, i])
                    break
            delta = ins + service[u] - removal
            gain = prize[u] - prize[w]
            if not fits(inst, state, k, delta):
                continue
            if gain <= IMPROVEMENT_EPS and delta >= -IMPROVEMENT_EPS:
                continue
            if best_w < 0 or better(gain, delta, best_gain, best_time):
                best_gain, best_time, best_w = gain, delta, w
        if best_w >= 0:
            k = where[best_w]
            remove_at(inst, state, k, pos[best_w])
            c, p = best_insertion(inst, state, u, k)
            insert_at(inst, state, u, k, p)
            moved[k] = True
            stays_out[u] = stays_out[best_w] = False
    settle(state, ref, moved)
    out[:] = stays_out
    return moved.any()


@njit(cache=True)
def local_search(inst, state, deadline):
    """Apply all moves until none improves the plan or ``deadline`` (perf_counter) passes."""
    q = len(state[1])
    search_from(inst, state, deadline, state, False, False, np.zeros(q, dtype=np.bool_),
                np.zeros(q, dtype=np.bool_))


@njit(cache=True)
def search_from(inst, state, deadline, base, from_base, full, base_polished, polished):
    """:func:`local_search` of ``state``; when ``from_base``, ``state`` was made from ``base``, a
    plan no move improves (a local search's result), so the moves among routes both plans share,
    and of nodes both abandon, are known not to improve and are not tried again; nor are 2-opt
    and or-opt on a shared route they last left unchanged (``base_polished``). Same moves, same
    result as without ``base``, fewer tried. ``full``: no abandoned node of ``state`` fits in any
    route (see :func:`~.evaluate.recreate`); returns whether the result is full, and sets
    ``polished`` to whether 2-opt and or-opt last left each of its routes unchanged."""
    dur, where = state[2], state[3]
    q = len(dur)
    ones = np.ones(len(where))
    optimised = np.full(q, np.nan)  # route durations after their last 2-opt / or-opt
    ref = np.full((3, q), np.nan)  # per pass (relocate, swap, replace): settled routes' durations
    out = np.zeros(len(where), dtype=np.bool_)  # nodes settled out (replace)
    inserted = np.full(q, np.nan)  # route durations after the last insertion of abandoned nodes
    last = copy_state(state)  # the plan after the last insertion (or as given), full if ``full``
    polished[:] = False
    if from_base:
        for k in range(q):
            if same_route(state, base, k):
                ref[:, k] = dur[k]
                if base_polished[k]:
                    optimised[k] = dur[k]
                    polished[k] = True
        out[:] = (where < 0) & (base[3] < 0)
    as_polished = copy_state(state)  # each route as 2-opt and or-opt last left it
    changed = True
    while changed and now() < deadline:
        for k in range(q):
            if dur[k] != optimised[k]:
                polished[k] = not two_opt(inst, state, k)
                polished[k] &= not or_opt(inst, state, k)
                optimised[k] = dur[k]
                as_polished[0][k] = state[0][k]
                as_polished[1][k] = state[1][k]
        changed = relocate_pass(inst, state, ref[0])
        changed |= swap_pass(inst, state, ref[1])
        if not (dur == inserted).all():  # else nothing fits now that did not fit then
            count, full = recreate(inst, state, ones, 1.0, deadline, last, full)
            changed |= count > 0
            assign_state(last, state)
            inserted[:] = dur
        changed |= replace_pass(inst, state, ref[2], out)
    for k in range(q):
        polished[k] &= same_route(state, as_polished, k)
        full &= same_route(state, last, k)
    return full and not changed  # (changed: cut by the deadline)


#: Ruin operators the ILS chooses among (adaptive operator selection as in ALNS, Ropke &
#: Pisinger 2006): a random node and its visited neighbours, a stretch of one route, and a whole
#: route emptied and restarted from an abandoned node (:func:`reseed`).
NEIGHBOUR_RUIN, STRETCH_RUIN, RESEED = 0, 1, 2
RUIN_OPERATORS = 3
#: Score of a ruin step whose result is a new best plan, better than the current one, or accepted.
SCORE_BEST, SCORE_BETTER, SCORE_ACCEPTED = 33.0, 9.0, 3.0
#: Ruin steps per weight update; share of a segment's mean score in the new weight.
SEGMENT = 100
REACTION = 0.1
#: Least selection probability of an operator, so that none dies.
MIN_SHARE = 0.05
#: The reseed (and the adaptive choice) starts once the tight elite walk has gone this many steps
#: without a new best plan (one generation's walk); before that the two small ruins take turns.
RESEED_STALL = 400


def ruin_weights() -> np.ndarray:
    """Adaptive state of the ruin operators, kept between ILS calls: rows are the weights, the
    current segment's scores and its uses."""
    weights = np.zeros((3, RUIN_OPERATORS))
    weights[0] = 1.0
    return weights


@njit(cache=True)
def choose_ruin(weights):
    """Roulette-wheel choice of a ruin operator by its weight."""
    r = np.random.random() * weights[0].sum()
    for op in range(RUIN_OPERATORS - 1):
        r -= weights[0, op]
        if r < 0.0:
            return op
    return RUIN_OPERATORS - 1


@njit(cache=True)
def credit_ruin(weights, op, score):
    """Add a step's ``score`` to operator ``op``; every :data:`SEGMENT` uses, move each used
    operator's weight towards its mean score by :data:`REACTION`, then scale the weights to
    shares of at least :data:`MIN_SHARE`."""
    weights[1, op] += score
    weights[2, op] += 1.0
    if weights[2].sum() < SEGMENT:
        return
    for o in range(RUIN_OPERATORS):
        if weights[2, o] > 0:
            weights[0, o] = (1.0 - REACTION) * weights[0, o] + REACTION * weights[1, o] / weights[2, o]
    share = weights[0] / max(weights[0].sum(), 1e-12)
    weights[0] = MIN_SHARE + (1.0 - RUIN_OPERATORS * MIN_SHARE) * share
    weights[1] = 0.0
    weights[2] = 0.0


@njit(cache=True)
def reseed(inst, state):
    """Empty a random route and start it again from an abandoned node it can reach, drawn with
    odds proportional to the abandoned prize around it (its own and its :data:`NEIGHBOURS`'
    before the route is emptied), so the UAV tends to move to a clump nobody serves; the
    recreate then fills the route around that node."""
    prize, allowed, near = inst[1], inst[6], inst[7]
    rl, where = state[1], state[3]
    routes = np.flatnonzero(rl > 0)
    if len(routes) == 0:
        return
    k = routes[np.random.randint(len(routes))]
    free = np.flatnonzero((where < 0) & (prize > 0) & allowed[k])
    keys = np.empty(len(free))
    for i in range(len(free)):
        u = free[i]
        around = prize[u]
        for w in near[u]:
            if where[w] < 0:
                around += prize[w]
        keys[i] = np.log(1.0 - np.random.random()) / around  # weighted order (Efraimidis-Spirakis)
    while rl[k] > 0:
        remove_at(inst, state, k, 1)
    for i in np.argsort(-keys):
        u = free[i]
        c, p = best_insertion(inst, state, u, k)
        if fits(inst, state, k, c):
            insert_at(inst, state, u, k, p)
            return


@njit(cache=True)
def ruin(inst, state, max_remove, op):
    """Abandon nodes by operator ``op``: up to ``max_remove`` of a random node and its visited
    neighbours (:data:`NEIGHBOUR_RUIN`), of a random stretch of one route
    (:data:`STRETCH_RUIN`), or :func:`reseed` a whole route (:data:`RESEED`)."""
    near = inst[7]
    rl, where, pos = state[1], state[3], state[4]
    visited = np.flatnonzero(where >= 0)
    if len(visited) == 0:
        return
    if op == RESEED:
        reseed(inst, state)
        return
    m = np.random.randint(1, max_remove + 1)
    if op == NEIGHBOUR_RUIN:
        c = visited[np.random.randint(len(visited))]
        remove_at(inst, state, where[c], pos[c])
        removed = 1
        for w in near[c]:
            if removed >= m:
                break
            if where[w] >= 0:
                remove_at(inst, state, where[w], pos[w])
                removed += 1
    else:
        k = where[visited[np.random.randint(len(visited))]]
        m = min(m, rl[k])
        start = np.random.randint(1, rl[k] - m + 2)
        for _ in range(m):
            remove_at(inst, state, k, start)


@njit(cache=True)
def ils(inst, current, best, stale, weights, adaptive, iterations, max_remove, accept_gap, restart, deadline,
        seed):
    """Iterated local search: ruin & recreate ``current``, improve it, and keep the step when its
    prize is at least the current prize minus ``accept_gap`` times the best prize. ``current``
    (the walk), ``best``, ``stale`` (steps since ``best`` improved) and the ruin operators'
    ``weights`` (:func:`ruin_weights`; when ``adaptive``, each step's operator is drawn by them
    and scored, else a neighbour or stretch ruin at even odds) are updated in place; the walk
    restarts from ``best`` after ``restart`` non-improving steps. Stops at ``deadline``."""
    np.random.seed(seed)
    n = len(current[3])
    best_prize, best_time = collected(inst, best)
    cur_prize, cur_time = collected(inst, current)
    cand = copy_state(current)
    q = len(current[1])
    # whether no abandoned node fits in any route; whether 2-opt and or-opt last left each route
    # unchanged (unknown at first)
    cur_full = best_full = False
    cur_polished = np.zeros(q, dtype=np.bool_)
    best_polished = np.zeros(q, dtype=np.bool_)
    polished = np.zeros(q, dtype=np.bool_)
    for _ in range(iterations):
        if now() >= deadline:
            break
        assign_state(cand, current)
        if adaptive:
            op = choose_ruin(weights)
        else:
            op = NEIGHBOUR_RUIN if np.random.random() < 0.5 else STRETCH_RUIN
        ruin(inst, cand, max_remove, op)
        power = 1.0 if np.random.random() < 0.5 else np.random.random()
        full = recreate(inst, cand, 0.5 + np.random.random(n), power, deadline, current, cur_full)[1]
        full = search_from(inst, cand, deadline, current, True, full, cur_polished, polished)
        p, t = collected(inst, cand)
        score = 0.0
        if better(p, t, best_prize, best_time):
            assign_state(best, cand)
            best_prize, best_time, best_full = p, t, full
            best_polished[:] = polished
            stale[0] = 0
            score = SCORE_BEST
        else:
            stale[0] += 1
        improved = better(p, t, cur_prize, cur_time)
        if improved or p >= cur_prize - accept_gap * best_prize:
            score = max(score, SCORE_BETTER if improved else SCORE_ACCEPTED)
            assign_state(current, cand)
            cur_prize, cur_time, cur_full = p, t, full
            cur_polished[:] = polished
        if adaptive:
            credit_ruin(weights, op, score)
        if stale[0] >= restart:
            assign_state(current, best)
            cur_prize, cur_time, cur_full = best_prize, best_time, best_full
            cur_polished[:] = best_polished
            stale[0] = 0
