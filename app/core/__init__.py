"""The pure math of the tutorial: poses and screws, cameras, point features and their
image Jacobians, feature parameters, the stop-reason type. Imports nothing of ours."""
