"""Hypothesis settings shared by the bound property tests."""

import os

from hypothesis import HealthCheck, settings

EXAMPLES = int(os.environ.get("UAVSEC_BOUND_EXAMPLES", "40"))  # raise to hunt harder
FAST = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
STEPS = settings(max_examples=int(os.environ.get("UAVSEC_STEP_EXAMPLES", "4")), deadline=None,
                 suppress_health_check=[HealthCheck.too_slow])
