"""uavsec: MPC-enabled UAV trajectory and secure beamforming / artificial noise design."""

from . import _quick_cvxpy

_quick_cvxpy.install()  # cvxpy, when first imported, comes without scipy.stats (about 1 s)
