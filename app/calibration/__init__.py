"""Calibration (II-E): errors as parameters, and intrinsic and hand-eye calibration from
images."""
