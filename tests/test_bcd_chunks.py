"""BCD's P5.2 / P6.1 solved in chunks of slots give the joint problem's solution."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from uavsec_cli.control import alternating
from uavsec_cli.control.alternating import (
    SlotChunks,
    bcd_subproblems,
    chunk_starts,
    subproblems_for,
)
from uavsec_cli.control.flight import plan_bcd
from uavsec_cli.control.initial import initial_iterate
from uavsec_cli.problem.case_data import case_data
from uavsec_cli.problem.objective import evaluate
from uavsec_cli.scenario import expand_cases, load_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "ci" / "benchmarks.toml"
SLOTS = 8
CHUNK = 3  # 8 slots: chunks 0-2, 3-5 and 5-7 (the last overlaps)


def test_chunks_cover_every_slot_once_the_last_one_ending_at_the_end():
    assert chunk_starts(8, 3) == [0, 3, 5]
    assert chunk_starts(9, 3) == [0, 3, 6]
    assert chunk_starts(4, 4) == [0]
    with pytest.raises(ValueError):
        chunk_starts(2, 3)


@pytest.fixture(scope="module")
def data():
    base = load_scenario(SCENARIO)
    case = expand_cases(
        dataclasses.replace(base, methods=("bcd",), bcd=dataclasses.replace(base.bcd, slots=SLOTS))
    )[0]
    return case_data(case.scenario)


@pytest.mark.parametrize("part", ["beamforming", "noise"])
def test_one_chunked_solve_equals_the_joint_one(data, part):
    it = initial_iterate(data.start, data, SLOTS)
    joint = getattr(subproblems_for(data, SLOTS), part)
    chunked = SlotChunks(getattr(subproblems_for(data, CHUNK, parts=(part,)), part), SLOTS)
    a, sa = joint.step(it, data)
    b, sb = chunked.step(it, data)
    assert sa.ok and sb.ok
    field = "W" if part == "beamforming" else "M"
    scale = np.max(np.abs(getattr(a, field)))
    np.testing.assert_allclose(
        getattr(b, field), getattr(a, field), atol=2e-3 * scale
    )  # weakly determined directions; the objective decides
    assert evaluate(b, data).penalized == pytest.approx(evaluate(a, data).penalized, rel=1e-5)
    assert not np.allclose(getattr(a, field), getattr(it, field))  # the solve moved the point


def test_a_bcd_plan_with_chunked_p5_p6_is_the_joint_plan(data, monkeypatch):
    joint = plan_bcd(data, subproblems_for(data, SLOTS), SLOTS)
    monkeypatch.setattr(alternating, "BCD_CHUNK", CHUNK)
    problems = bcd_subproblems(data, SLOTS)
    assert isinstance(problems.beamforming, SlotChunks) and problems.beamforming.inner.H == CHUNK
    chunked = plan_bcd(data, problems, SLOTS)
    assert len(chunked) == len(joint)
    q = np.array([s.q for s in joint])
    np.testing.assert_allclose(
        np.array([s.q for s in chunked]), q, atol=1.0
    )  # [m], of a 1.5 km flight
    np.testing.assert_allclose(
        np.array([s.v for s in chunked]), np.array([s.v for s in joint]), atol=0.1
    )
    phi = [s.iterations[-1]["penalized_objective"] for s in (joint[0], chunked[0])]
    assert phi[1] == pytest.approx(phi[0], rel=1e-4)
