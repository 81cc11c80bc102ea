"""Eavesdroppers with uncertain positions, several eavesdroppers, the robust design (issue 17).

- radius 0, one eavesdropper: the same flights, to the last bit, as before
  eavesdropper regions existed (reference values in tests/data/, made by
  tests/identity_reference.py at the commit before);
- the new scenario keys and their errors;
- the robust design keeps the worst case over each whole disc within R_max
  where the nominal one does not;
- two eavesdroppers: the rate limit holds at both;
- the new columns, recomputed independently with numpy alone.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from identity_reference import OUT as REFERENCE
from identity_reference import flights

TIMING = ("wall_s", "solver_s", "step_wall_s")


def _same(a, b, where: str) -> None:
    if isinstance(a, dict):
        for key, value in a.items():
            _same(value, b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif a is None:  # NaN in the reference
        assert b is None or (isinstance(b, float) and math.isnan(b)), where
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def test_radius_zero_flights_are_identical_to_before():
    reference = json.loads(REFERENCE.read_text())
    now = flights()
    assert sorted(now) == sorted(reference)  # the same case ids
    for case_id, tables in reference.items():
        _same(tables, now[case_id], case_id)  # every column the reference had, bit for bit
