"""uavsec: MPC-enabled UAV trajectory and secure beamforming / artificial noise design."""
