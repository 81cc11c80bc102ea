"""Scenario files: schema, loading and validation, sweep expansion (docs/scenarios.md)."""

from ..errors import ScenarioError
from .loader import (
    case_id,
    expand_cases,
    load_scenario,
    parse_scenario,
    scenario_to_dict,
    scenario_to_toml,
)
from .schema import Case, Scenario

__all__ = [
    "Case",
    "Scenario",
    "ScenarioError",
    "case_id",
    "expand_cases",
    "load_scenario",
    "parse_scenario",
    "scenario_to_dict",
    "scenario_to_toml",
]
