"""DE operators of section 3 (eqs. 8-12) and the paper's decoding."""

import numpy as np
import pytest

from uav_fleet_planner.core.search import evaluate as ev
from uav_fleet_planner.core.search.de import CROSSOVER_NOISE, crossover, decode_groups, mutate
from uav_fleet_planner.core.problem import Problem


def test_mutation_with_zero_factor_is_a_convex_combination():
    X = np.random.default_rng(0).random((6, 5))
    M = mutate(X, 0.0, np.random.default_rng(1))
    assert np.all(M >= X.min(axis=0) - 1e-12) and np.all(M <= X.max(axis=0) + 1e-12)


def test_mutation_uses_three_other_members():
    # Members are constant vectors 0..4: the mutant of i mixes three distinct others, never i.
    X = np.repeat(np.arange(5.0)[:, None], 3, axis=1)
    M = mutate(X, 0.0, np.random.default_rng(2))
    assert np.allclose(M, M[:, :1])  # constant rows stay constant
    rng = np.random.default_rng(3)
    for _ in range(20):
        X = np.eye(4) * 100
        M = mutate(X, 0.0, rng)
        assert np.all(np.diag(M) == 0)  # member i's own unit direction never enters its mutant


def test_mutation_is_seeded():
    X = np.random.default_rng(0).random((5, 4))
    assert np.array_equal(mutate(X, 0.8, np.random.default_rng(9)), mutate(X, 0.8, np.random.default_rng(9)))


def test_crossover_full_rate_takes_the_mutant_plus_noise():
    rng = np.random.default_rng(4)
    X, M = rng.random((50, 40)), rng.random((50, 40)) + 10
    T = crossover(X, M, 1.0, np.random.default_rng(5))
    assert np.std(T - M) == pytest.approx(CROSSOVER_NOISE, rel=0.1)


def test_crossover_zero_rate_keeps_one_mutant_gene_and_blends_the_rest():
    X, M = np.zeros((30, 8)), np.ones((30, 8))
    T = crossover(X, M, 0.0, np.random.default_rng(6))
    assert np.all(np.sum(np.abs(T - 1) < 0.1, axis=1) >= 1)  # j_rand comes from the mutant
    assert np.all((T > -0.1) & (T < 1.1))


def test_decode_sorts_keys_and_drops_least_priority():
    # Four nodes on a line; the budget fits three of them: the lowest-prize node must go.
    problem = Problem(xy=[[1, 0], [2, 0], [3, 0], [4, 0]], prize=[5, 1, 3, 4], service=[1, 1, 1, 1],
                      start_xy=[[0, 0]], end_xy=[0, 0], speed=1.0, budget=8.0 + 3.0)
    inst = ev.make_instance(problem)
    keys = np.array([0.4, 0.3, 0.2, 0.1])  # fly 3, 2, 1, 0
    state = decode_groups(inst, keys, np.arange(4), np.array([0, 4]))
    assert ev.routes_of(state) == [[3, 2, 0]]
