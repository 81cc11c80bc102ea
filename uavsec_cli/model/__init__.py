"""The physical model: pure numpy, SI units, no cvxpy (docs/model.md, section 1).

Both the reported metrics and the tests' oracles use these functions.
"""

from .channel import ChannelParams, channel_rows, gram, noise_power_w
from .motion import MotionLimits, motion_violation, propagate
from .power import PropulsionParams, hover_power, power_upper_bound, propulsion_power
from .rates import rates_matrices, rates_vectors, received_power

__all__ = [
    "ChannelParams",
    "channel_rows",
    "gram",
    "noise_power_w",
    "MotionLimits",
    "motion_violation",
    "propagate",
    "PropulsionParams",
    "hover_power",
    "power_upper_bound",
    "propulsion_power",
    "rates_matrices",
    "rates_vectors",
    "received_power",
]
