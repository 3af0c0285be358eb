"""Draw the block diagrams of tutorial Section III (Figs. 3-6) as PNGs in ``assets/``.

Sanderson and Weiss's taxonomy: the vision system either gives set-points to the robot's
joint controllers (dynamic look-and-move, Figs. 3 and 4) or computes the joint inputs itself
(direct visual servo, Figs. 5 and 6); the error is either a pose (position-based, Figs. 3 and
5) or image features (image-based, Figs. 4 and 6). ``fig4_joint_loop.png`` is the inner joint
loop of Figs. 3-4 alone, as :mod:`app.robot.joint_servo` simulates it.

Run ``python -m tools.diagrams`` (or ``python tools/diagrams.py``) to redraw them; the
images are committed so that the course does not need to draw them at start.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

ASSETS = Path(__file__).resolve().parents[1] / "assets"
SIZE = (960, 420)  # (width, height) [px]
FONT = cv2.FONT_HERSHEY_DUPLEX
INK = (40, 40, 40)  # BGR
GREY = (120, 120, 120)
WIRE = (60, 60, 60)
FILL = {
    "law": (250, 230, 205),  # the visual controller: blue-ish
    "joint": (205, 235, 210),  # the joint level: green-ish
    "plant": (225, 225, 225),
    "vision": (205, 225, 250),  # vision: orange-ish
}
INNER = (40, 140, 40)  # the joint feedback wire
OUTER = (20, 110, 220)  # the visual feedback wire

FILES = {
    "fig3": "fig3_pb_look_and_move.png",
    "fig4": "fig4_ib_look_and_move.png",
    "fig5": "fig5_pbvs_direct.png",
    "fig6": "fig6_ibvs_direct.png",
    "joint": "fig4_joint_loop.png",
}


@dataclass(frozen=True)
class Box:
    cx: int
    cy: int
    w: int
    h: int
    lines: tuple[str, ...]
    kind: str

    @property
    def left(self) -> tuple[int, int]:
        return (self.cx - self.w // 2, self.cy)

    @property
    def right(self) -> tuple[int, int]:
        return (self.cx + self.w // 2, self.cy)

    @property
    def top(self) -> tuple[int, int]:
        return (self.cx, self.cy - self.h // 2)

    @property
    def bottom(self) -> tuple[int, int]:
        return (self.cx, self.cy + self.h // 2)


def text(img, s: str, org, scale=0.7, color=INK, thickness=1, anchor="left") -> None:
    """``s`` at ``org`` (baseline); ``_x`` writes x as a subscript, ``^`` a hat on the
    preceding letter. ``anchor`` left | centre | right."""
    parts: list[tuple[str, float, int, bool]] = []  # (chars, scale, dy, hat)
    i = 0
    while i < len(s):
        if s[i] == "_" and i + 1 < len(s):
            parts.append((s[i + 1], scale * 0.7, int(8 * scale), False))
            i += 2
        elif s[i] == "^":
            if parts:
                chars, sc, dy, _ = parts[-1]
                parts[-1] = (chars, sc, dy, True)
            i += 1
        else:
            parts.append((s[i], scale, 0, False))
            i += 1
    widths = [cv2.getTextSize(c, FONT, sc, thickness)[0][0] for c, sc, _, _ in parts]
    total = sum(widths)
    x = org[0] - (total // 2 if anchor == "centre" else total if anchor == "right" else 0)
    for (chars, sc, dy, hat), w in zip(parts, widths, strict=True):
        y = org[1] + dy
        cv2.putText(img, chars, (x, y), FONT, sc, color, thickness, cv2.LINE_AA)
        if hat:
            h = cv2.getTextSize(chars, FONT, sc, thickness)[0][1]
            top = y - h - 4
            pts = np.array([[x + 1, top + 4], [x + w // 2, top - 1], [x + w - 1, top + 4]])
            cv2.polylines(img, [pts], False, color, 1, cv2.LINE_AA)
        x += w


def box(img, b: Box) -> None:
    x0, y0 = b.cx - b.w // 2, b.cy - b.h // 2
    cv2.rectangle(img, (x0 + 3, y0 + 3), (x0 + b.w + 3, y0 + b.h + 3), (200, 200, 200), -1)
    cv2.rectangle(img, (x0, y0), (x0 + b.w, y0 + b.h), FILL[b.kind], -1)
    cv2.rectangle(img, (x0, y0), (x0 + b.w, y0 + b.h), INK, 2, cv2.LINE_AA)
    n = len(b.lines)
    for i, line in enumerate(b.lines):
        y = b.cy + int((i - (n - 1) / 2) * 26) + 8
        text(img, line, (b.cx, y), 0.68, INK, 1, "centre")


def wire(img, points, color=WIRE, label: str = "", at: int = 0, offset=(0, -10), arrow=True):
    """A polyline through ``points``, an arrowhead on its last segment, ``label`` near
    segment ``at``."""
    pts = [tuple(int(v) for v in p) for p in points]
    for a, b in zip(pts[:-2], pts[1:-1], strict=True):
        cv2.line(img, a, b, color, 2, cv2.LINE_AA)
    a, b = pts[-2], pts[-1]
    if arrow:
        length = max(1.0, float(np.hypot(b[0] - a[0], b[1] - a[1])))
        cv2.arrowedLine(img, a, b, color, 2, cv2.LINE_AA, 0, min(0.5, 14.0 / length))
    else:
        cv2.line(img, a, b, color, 2, cv2.LINE_AA)
    if label:
        p, q = pts[at], pts[at + 1]
        mid = ((p[0] + q[0]) // 2 + offset[0], (p[1] + q[1]) // 2 + offset[1])
        text(img, label, mid, 0.6, color, 1, "centre")


def summing(img, centre, radius=17) -> None:
    cv2.circle(img, centre, radius, (255, 255, 255), -1, cv2.LINE_AA)
    cv2.circle(img, centre, radius, INK, 2, cv2.LINE_AA)
    x, y = centre
    r = int(radius * 0.7)
    cv2.line(img, (x - r, y - r), (x + r, y + r), INK, 1, cv2.LINE_AA)
    cv2.line(img, (x - r, y + r), (x + r, y - r), INK, 1, cv2.LINE_AA)


def canvas(title: str, subtitle: str) -> np.ndarray:
    img = np.full((SIZE[1], SIZE[0], 3), 255, np.uint8)
    text(img, title, (20, 36), 0.85, INK, 2)
    text(img, subtitle, (20, 64), 0.58, GREY, 1)
    return img


def structure(fig: str) -> np.ndarray:
    """One of Figs. 3-6: ``fig`` in fig3 | fig4 | fig5 | fig6."""
    position_based = fig in ("fig3", "fig5")
    look_and_move = fig in ("fig3", "fig4")
    titles = {
        "fig3": ("Fig. 3  Dynamic position-based look-and-move", "pose error; vision gives "
                 "set-points to the joint controllers"),
        "fig4": ("Fig. 4  Dynamic image-based look-and-move", "image-feature error; vision "
                 "gives set-points to the joint controllers"),
        "fig5": ("Fig. 5  Position-based visual servo (Weiss)", "pose error; the visual "
                 "controller computes the joint torques: no joint loop"),
        "fig6": ("Fig. 6  Image-based visual servo (Weiss)", "image-feature error; the "
                 "visual controller computes the joint torques: no joint loop"),
    }  # fmt: skip
    img = canvas(*titles[fig])
    y_top, y_bot = 150, 330
    sigma = (92, y_top)
    law_lines = ("Cartesian", "control law") if position_based else ("feature space", "control law")
    if look_and_move:
        law = Box(232, y_top, 170, 74, law_lines, "law")
        joint = Box(432, y_top, 150, 74, ("joint", "controllers"), "joint")
        amps = Box(618, y_top, 140, 74, ("power", "amplifiers"), "plant")
    else:
        law = Box(262, y_top, 210, 74, law_lines, "law")
        joint = None
        amps = Box(560, y_top, 150, 74, ("power", "amplifiers"), "plant")
    robot = Box(806, y_top, 130, 74, ("robot",), "plant")
    camera = Box(806, y_bot, 130, 64, ("camera",), "vision")
    features = Box(566 if position_based else 470, y_bot, 190, 64, ("feature", "extraction"),
                   "vision")  # fmt: skip
    pose = Box(336, y_bot, 180, 64, ("pose", "estimation"), "vision") if position_based else None

    # Forward path.
    reference = "x_d" if position_based else "f_d"
    text(img, reference, (18, y_top - 12), 0.75, INK, 1)
    wire(img, [(16, y_top), (sigma[0] - 17, y_top)])
    text(img, "+", (sigma[0] - 34, y_top + 26), 0.6, INK, 1)
    wire(img, [(sigma[0] + 17, y_top), law.left])
    if joint is not None:
        wire(img, [law.right, joint.left])
        text(img, "set-points", ((law.right[0] + joint.left[0]) // 2, y_top - 48), 0.6, WIRE, 1,
             "centre")  # fmt: skip
        wire(img, [joint.right, amps.left])
    else:
        wire(img, [law.right, amps.left])
        text(img, "joint torques", ((law.right[0] + amps.left[0]) // 2, y_top - 48), 0.6, WIRE,
             1, "centre")  # fmt: skip
    wire(img, [amps.right, robot.left])
    for b in (law, joint, amps, robot):
        if b is not None:
            box(img, b)

    # Inner joint loop (look-and-move only).
    if joint is not None:
        y_in = y_top + 72
        wire(img, [(robot.cx - 20, robot.bottom[1]), (robot.cx - 20, y_in),
                   (joint.cx, y_in), joint.bottom], INNER)  # fmt: skip
        text(img, "joint angles: joint rate (1 kHz)", ((joint.cx + robot.cx) // 2 - 10,
             y_in + 22), 0.55, INNER, 1, "centre")  # fmt: skip

    # Outer visual loop.
    wire(img, [robot.right, (robot.right[0] + 40, y_top), (robot.right[0] + 40, y_bot),
               camera.right], WIRE, arrow=True)  # fmt: skip
    box(img, camera)
    wire(img, [camera.left, features.right], OUTER, label="video", offset=(0, -12))
    box(img, features)
    last = features
    if pose is not None:
        wire(img, [features.left, pose.right], OUTER)
        box(img, pose)
        last = pose
    signal = "x^" if position_based else "f"
    wire(img, [last.left, (sigma[0], y_bot), (sigma[0], sigma[1] + 17)], OUTER)
    text(img, signal, ((last.left[0] + sigma[0]) // 2, y_bot - 12), 0.75, OUTER, 1, "centre")
    text(img, "-", (sigma[0] + 14, sigma[1] + 40), 0.8, INK, 2)
    text(img, "camera rate (e.g. 25 Hz)", ((sigma[0] + camera.cx) // 2, y_bot + 62), 0.55,
         OUTER, 1, "centre")  # fmt: skip
    summing(img, sigma)
    return img


def joint_loop() -> np.ndarray:
    """The inner loop of Figs. 3-4 as simulated: PD joint servo at 1 kHz, joint inertia."""
    img = canvas(
        "Inside Figs. 3-4: the joint loop",
        "each joint: PD servo with velocity feed-forward at the joint rate (1 kHz)",
    )
    y = 170
    sigma = (170, y)
    pd = Box(380, y, 220, 80, ("PD servo", "K_p, K_d"), "joint")
    plant = Box(700, y, 220, 80, ("joint", "I q'' + b q' = tau"), "plant")
    text(img, "q_r, q'_r", (20, y - 14), 0.7, INK, 1)
    text(img, "from vision", (20, y + 30), 0.55, GREY, 1)
    wire(img, [(20, y), (sigma[0] - 17, y)])
    wire(img, [(sigma[0] + 17, y), pd.left])
    wire(img, [pd.right, plant.left], label="tau", offset=(0, -12))
    wire(img, [plant.right, (930, y)], label="q, q'", offset=(0, -12))
    box(img, pd)
    box(img, plant)
    wire(img, [(880, y), (880, 300), (sigma[0], 300), (sigma[0], y + 17)], INNER)
    text(img, "encoders, every h = 1 ms", (520, 290), 0.6, INNER, 1, "centre")
    text(img, "+", (sigma[0] - 34, y + 26), 0.6, INK, 1)
    text(img, "-", (sigma[0] + 14, y + 40), 0.8, INK, 2)
    summing(img, sigma)
    text(img, "closed loop: w_n = sqrt(K_p / I),  zeta = (b + K_d) / (2 sqrt(K_p I))",
         (20, 370), 0.62, INK, 1)  # fmt: skip
    return img


def draw_all(out_dir: Path = ASSETS) -> list[Path]:
    """Draw every diagram into ``out_dir``; the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for key, name in FILES.items():
        img = joint_loop() if key == "joint" else structure(key)
        path = out_dir / name
        if not cv2.imwrite(str(path), img):
            raise OSError(f"could not write {path}")
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else ASSETS
    for path in draw_all(out):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
