"""Speed measurements, run by ``vservo bench`` (never timed asserts in tests)."""
