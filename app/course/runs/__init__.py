"""The runs several lessons compose: their parameters, how they are built and configured."""
