"""Synthetic camera images (OpenCV): targets, chessboards, feature targets, marks."""
