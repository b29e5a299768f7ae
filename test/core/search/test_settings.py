"""SearchSettings checks every field where it is built; Mode and Algorithm are the one list of names."""

import dataclasses

import pytest

from uav_fleet_planner.core.pipeline import PlannerSettings
from uav_fleet_planner.core.search.settings import Algorithm, Mode, SearchSettings


def test_names_become_enums():
    """Plain strings are accepted and stored as the str enums, which still compare equal to them."""
    s = SearchSettings(algorithm="paper", mode="non_collaborative")
    assert s.algorithm is Algorithm.PAPER and s.mode is Mode.NON_COLLABORATIVE
    assert s.mode == "non_collaborative" and f"{s.mode}" == "non_collaborative"


@pytest.mark.parametrize("field, value", [
    ("algorithm", "ga"), ("mode", "solo"), ("population", 3), ("population", 4.5), ("generations", -1),
    ("f_m", 0.0), ("f_m", 2.5), ("f_c", -0.1), ("f_c", 1.5), ("seed", -1), ("time_limit", 0.0),
    ("time_limit", float("nan")), ("time_limit", float("inf")),
])
def test_out_of_range_field_is_named(field, value):
    """Each bad value raises a ValueError that starts with the field's name."""
    with pytest.raises(ValueError, match=f"^{field}:"):
        SearchSettings(**{field: value})


def test_paper_needs_a_generation_count():
    """The paper's DE loops over t_max generations, so it cannot run without one."""
    with pytest.raises(ValueError, match="^generations:"):
        SearchSettings(algorithm="paper", generations=None)
    assert SearchSettings(generations=None).generations is None


def test_frozen_and_held_by_the_planner_settings():
    """Settings cannot change after they are checked; the planner's settings hold the search's."""
    s = SearchSettings(population=8)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.population = 2  # type: ignore[misc]
    assert PlannerSettings(s).search is s
    assert PlannerSettings().search == SearchSettings()
    with pytest.raises(ValueError, match="^search:"):
        PlannerSettings({"population": 8})  # type: ignore[arg-type]
