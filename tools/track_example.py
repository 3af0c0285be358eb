"""Make the README's `vservo track` example: 30 frames of a photograph seen by a camera that
pans, rolls 8 degrees, comes 15 % closer while the light falls by a third, then track a window
on its door with affine, ZNCC-normalised SSD and draw the tracks (assets/track-example.png).

    python tools/track_example.py [OUT_DIR]   # default: warehouse/

The photograph is viser's bundled empty_warehouse_01_1k.jpg (installed with viser).
"""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import cv2
import numpy as np
import viser

from app import cli

SIZE = (320, 240)  # (width, height) of a frame [px]
FRAMES = 30


def make_frames(out: Path) -> None:
    photo_path = Path(viser.__file__).parent / "_assets/hdri/empty_warehouse_01_1k.jpg"
    photo = cv2.imread(str(photo_path))
    if photo is None:
        sys.exit(f"track_example: cannot read {photo_path}")
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("frame.*.jpg"):
        old.unlink()
    w, h = SIZE
    centre = np.array([430.0, 300.0])  # where the view looks in the photograph [px]
    for k in range(FRAMES):
        s = k / (FRAMES - 1)
        look = centre + np.array([-60 * s, 25 * math.sin(math.pi * s)])
        M = cv2.getRotationMatrix2D((float(look[0]), float(look[1])), 8.0 * s, 1.0 + 0.15 * s)
        M[:, 2] += np.array([w / 2, h / 2]) - look
        frame = cv2.warpAffine(photo, M, (w, h), flags=cv2.INTER_CUBIC,
                               borderMode=cv2.BORDER_REFLECT)  # fmt: skip
        frame = np.clip(frame.astype(float) * (1.0 - 0.35 * s) + 10 * s, 0, 255)  # dusk
        cv2.imwrite(str(out / f"frame.{k + 1:04d}.jpg"), frame.astype(np.uint8),
                    [cv2.IMWRITE_JPEG_QUALITY, 92])  # fmt: skip


def main() -> int:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "warehouse")
    make_frames(out)
    draw = out / "overlays"
    status = cli.main(["track", "ssd", "--frames", str(out / "frame.%04d.jpg"),
                       "--init", "44,56,56,56", "--set", "model=affine", "--set",
                       "normalise=zncc", "--set", "levels=2", "--out", str(out / "door.csv"),
                       "--draw", str(draw)])  # fmt: skip
    last = sorted(draw.glob("*.png"))[-1]
    shutil.copy(last, Path(__file__).resolve().parents[1] / "assets" / "track-example.png")
    print(f"wrote {out / 'door.csv'} and assets/track-example.png (from {last.name})")
    return status


if __name__ == "__main__":
    sys.exit(main())
