"""The course's colours, named for what they mean (RGB 0-255; :func:`bgr` for OpenCV images).

One palette for the 3D scene, the camera images and the plots, so that a thing keeps its
colour everywhere: the current camera and features are orange, the goal green, errors red.
A lesson names a colour from here; a new meaning gets a new name here.
"""

from __future__ import annotations

__all__ = ["bgr"]

Color = tuple[int, int, int]

# what the servo loop is doing
CURRENT: Color = (255, 140, 40)  # the camera, the current features, the tool: orange
GOAL: Color = (60, 190, 60)  # the goal camera, the desired features: green
ERROR: Color = (220, 40, 40)  # error vectors, a fault, a velocity arrow: red
ESTIMATE: Color = (150, 90, 220)  # what the controller believes (ghosts): violet
SECOND_CAMERA: Color = (40, 120, 220)  # a stereo rig's second camera: blue
RAY: Color = (200, 30, 200)  # lines of sight, point features of 2a-2c: magenta
HIGHLIGHT: Color = (40, 170, 255)  # a selected item: light blue

# neutral tones
INK: Color = (20, 20, 20)  # text and marks on a light image
DARK_GREY: Color = (60, 60, 60)
MID_GREY: Color = (150, 150, 150)
LIGHT_GREY: Color = (200, 200, 200)
PAPER: Color = (250, 250, 247)  # the background of a synthetic image
WHITE: Color = (255, 255, 255)


def bgr(rgb: Color) -> Color:
    """The same colour in OpenCV's channel order."""
    return (rgb[2], rgb[1], rgb[0])


# lesson 2c: one box seen by three camera models (II-C)
PERSPECTIVE_MODEL: Color = (40, 110, 220)  # the perspective camera (16), its image: blue
ORTHOGRAPHIC_MODEL: Color = (235, 130, 20)  # scaled orthography (17): orange
AFFINE_MODEL: Color = (30, 160, 70)  # the affine camera (18), its calibration points: green
PERSPECTIVE_FAINT: Color = (175, 195, 230)  # the perspective image under the others, its rays
FIT_POINT: Color = (0, 90, 30)  # the point an affine camera is fitted about: dark green
WIREFRAME: Color = (70, 70, 70)  # the edges of an object drawn in 3D
# on camera images
WARNING_ON_DARK: Color = (255, 80, 80)  # a warning on a dark message box: light red
CAPTION: Color = (90, 90, 90)  # a quieter line under a title
CAPTION_DARK: Color = (30, 30, 30)  # a caption at the foot of a light image
PRINCIPAL_POINT: Color = (215, 215, 215)  # the cross at a blank sensor's principal point
BLANK_SENSOR: Color = (250, 250, 250)  # the background of an image that shows only marks
# lesson 2e: cameras in a workcell and their calibration (II-E)
AGILE_CAMERA: Color = (170, 80, 200)  # a camera on a pan/tilt head, and its marks: purple
ARM_SKELETON: Color = (200, 90, 40)  # the arm as a stick figure in a camera image
MEASURED_CORNER: Color = (60, 200, 60)  # corners as measured (with noise): green
PREDICTED_CORNER: Color = (230, 40, 40)  # corners where a calibration predicts them: red
RESIDUAL: Color = (200, 30, 30)  # a reprojection residual, magnified: red
CAMERA_POST: Color = (120, 120, 120)  # the post a camera head stands on
CALIBRATION_VIEWS: tuple[Color, ...] = (  # one colour per view of a calibration, in turn
    (255, 140, 40), (60, 180, 60), (40, 120, 220), (200, 60, 200), (200, 200, 40),
)  # fmt: skip
# Section V (5a, 5c, 5e): the Jacobian's fields, its inversion, stereo servoing
FIELD: Color = (40, 110, 220)  # the arrows of an image velocity field (5a): blue
STACKED_POINT: Color = (30, 160, 70)  # the other points of a stacked Jacobian (48): green
SCENE_POINT: Color = (30, 60, 200)  # points a camera sees, in 3D and in its image (5c): blue
SIGHT_LINE: Color = (120, 120, 220)  # a line of sight from the camera to a point (5c)
REQUESTED_VELOCITY: Color = (40, 160, 40)  # an image velocity asked for, f_dot (5c): green
ACHIEVED_VELOCITY: Color = (210, 40, 40)  # the image velocity a command gives, J r_dot: red
TOOL_GOAL: Color = (220, 40, 40)  # where a tool point must go (5e: a goal point, line L): red
TOOL_POINTS: tuple[Color, ...] = (  # a tool's points P1, P2, P3 seen by fixed cameras (5e)
    (20, 160, 60), (0, 150, 150), (240, 130, 20),  # green, teal, orange
)  # fmt: skip
SECOND_LINE: Color = (150, 60, 200)  # a second line M for a tool point (5e): violet
EPIPOLAR_LINE: Color = (60, 90, 230)  # an epipolar line in a camera image (5e): blue
TOOL_TRAIL: Color = (120, 200, 140)  # the trail of a tool point (5e): pale green
LINE_ERROR: Color = (230, 0, 160)  # a point's image error to its line, drawn across (5e)
TOOL_BODY: Color = (90, 90, 90)  # the rod and crossbar of a tool (5e): grey
# lesson 4c: six estimators of a plate's pose, beside the truth (IV-C)
TRUE_TARGET: Color = (40, 40, 40)  # the true plate, its points and its trail
ESTIMATED_POSE: Color = (230, 40, 200)  # an estimator's pose of the target, its ghost: magenta
MEASURED_POINT: Color = (60, 190, 60)  # image points and edge points as measured: green
PLATE_POST: Color = (90, 90, 90)  # a post standing on the plate
PLATE_OPENING: Color = (38, 40, 45)  # the dark circular opening in the plate
STEREO_RAY: Color = (200, 120, 220)  # the rays that cross at a reconstructed point
# lesson 4d: three laws under calibration errors, and a stereo point (IV-D)
PBVS_EOL: Color = (214, 39, 40)  # red
PBVS_ECL: Color = (44, 160, 44)  # green
IBVS: Color = (31, 119, 180)  # blue
STEREO_ERROR: Color = (214, 39, 40)  # a point reconstructed through a wrongly believed camera
PREDICTION: Color = (127, 127, 127)  # a first-order prediction beside what is measured
STEREO_PAIR: Color = (90, 90, 200)  # the two cameras of a stereo pair
# lessons 3 and 4a: the servo structures and the point tasks (III, IV-A)
CAPTION_ON_DARK: Color = (230, 230, 230)  # a caption or legend on a dark camera image
NOTICE_PAPER: Color = (245, 245, 245)  # the background of a panel that only says something
MISSING: Color = (200, 0, 0)  # the name of a file that is not there: red
TRUE_VALUE: Color = (60, 120, 220)  # a true value, plotted beside what the controller sees
HAND_ROTATION: Color = (140, 60, 200)  # how far the hand has turned (plots)
TO_GOAL: Color = (30, 30, 30)  # an arrow from a tool point to where the task takes it
FREE_MOTION: Color = (40, 170, 230)  # a motion the task leaves free (slide, turn): blue
CONSTRAINED_PUSH: Color = (150, 70, 200)  # a push across a constraint: violet
SECOND_TOOL_POINT: Color = (200, 90, 40)  # the second tool point's series (plots)
ROD_ANGLE: Color = (220, 60, 60)  # the angle between a rod and its line (plots)
# lesson 6d: four ways to track a circular opening (VI-D)
TRACKER_MOMENTS: Color = (255, 140, 40)  # 1. threshold + moments: orange
TRACKER_SSD_NORMALISED: Color = (40, 170, 255)  # 2. SSD with brightness and contrast: blue
TRACKER_SSD_FIRST: Color = (200, 60, 200)  # 3. SSD on the first image: magenta
TRACKER_EDGES: Color = (60, 200, 60)  # 4. edges + ellipse fit: green
TRUTH: Color = (255, 255, 255)  # the true centre: white
