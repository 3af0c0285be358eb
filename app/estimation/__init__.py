"""Estimation of what position-based control feeds back (tutorial Section IV-C).

One module per estimator, each written from its equations and tested against ground truth:

* :mod:`.ellipse_pose`: depth and plane orientation of a circle of known diameter from its
  image ellipse (IV-C-1a);
* :mod:`.pnp`: object pose from 4 coplanar points (unique, by the plane's homography; and
  OpenCV's two IPPE solutions) and from 6+ points (the camera matrix by DLT, decomposed),
  refined iteratively on the reprojection error (IV-C-1b);
* :mod:`.ekf`: an extended Kalman filter that smooths the pose over time (IV-C-1b, [52]-[53]);
* :mod:`.stereo`: a point from two or more cameras by stacking eq (36) (IV-C-2a);
* :mod:`.absolute_orientation`: object pose from reconstructed points by the SVD (IV-C-2b);
* :mod:`.jitter_lag`: how much an estimate jitters and how late it is.

Poses are ``T_a_b`` (app/core/geometry.py); points in metres; pixels as in app/core/camera.py.
"""
