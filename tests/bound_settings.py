"""What the bound property tests share: hypothesis settings and the two test scenarios."""

import dataclasses
import os

from hypothesis import HealthCheck, settings

from uavsec_cli.scenario.schema import MPC, UAV, Channel, Eavesdropper, Scenario, User

EXAMPLES = int(os.environ.get("UAVSEC_BOUND_EXAMPLES", "40"))  # raise to hunt harder
FAST = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
STEPS = settings(
    max_examples=int(os.environ.get("UAVSEC_STEP_EXAMPLES", "4")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)

BASE = Scenario(
    name="bounds",
    uav=UAV(start_m=(0.0, 0.0, 700.0), goal_m=(3000.0, 0.0, 700.0)),
    users=(User((600.0, 300.0)), User((1200.0, -300.0))),
    eavesdropper=Eavesdropper((900.0, 250.0)),
    mpc=MPC(horizon=2),
)
# A second shape: three users, a tilted array, a different path loss and horizon.
VARIANT = dataclasses.replace(
    BASE,
    uav=dataclasses.replace(BASE.uav, array_axis=(1.0, 1.0, 0.0), start_m=(100.0, -50.0, 600.0)),
    users=BASE.users + (User((300.0, -400.0)),),
    channel=dataclasses.replace(Channel(), alpha_user=2.8, alpha_eve=2.2),
    mpc=MPC(horizon=3),
)
