"""The optimisation problem of one case, solver-free: its constants, its iterate, its objective.

Below the subproblems (which solve parts of it) and the controller (which
alternates and flies them); it imports only the model and the scenario's types.
"""
