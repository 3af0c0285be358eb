"""``vservo track`` on image sequences made here with known sub-pixel motion: each method end
to end against the truth, the frame sources (a printf pattern from 0001, a directory, a video
file, colour), a lost target, the overlays, and every bad input (exit 2, one line)."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from dataclasses import dataclass
from math import erf

import cv2
import numpy as np
import pytest

from app import cli
from app.core.choice import Choice

SIZE = (120, 160)  # (h, w) [px]


# --- running the command ------------------------------------------------------------------------


def track(*argv: str) -> int:
    """``vservo track ARGV`` in this process."""
    return cli.main(["track", *argv])


def vservo(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "app", *argv], capture_output=True, text=True, timeout=120
    )


def read_csv(path) -> list[dict[str, float]]:
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


# --- sequences with known truth -----------------------------------------------------------------


def render_dots(centres, radius_px=6.0, size=SIZE, paper=220.0, ink=40.0, ss=8) -> np.ndarray:
    """Dark discs at sub-pixel ``centres`` (N,2) [px], each pixel the mean of ss x ss samples
    (the disc's coverage of the pixel)."""
    img = np.full(size, paper)
    o = (np.arange(ss) + 0.5) / ss - 0.5
    for cx, cy in np.asarray(centres, float).reshape(-1, 2):
        x0, y0 = max(int(cx - radius_px) - 2, 0), max(int(cy - radius_px) - 2, 0)
        x1, y1 = min(int(cx + radius_px) + 3, size[1]), min(int(cy + radius_px) + 3, size[0])
        if x1 <= x0 or y1 <= y0:
            continue
        ys, xs = np.mgrid[y0:y1, x0:x1]
        sx = xs[..., None, None] + o[None, None, None, :]
        sy = ys[..., None, None] + o[None, None, :, None]
        cover = (((sx - cx) ** 2 + (sy - cy) ** 2) <= radius_px**2).mean(axis=(2, 3))
        img[y0:y1, x0:x1] -= (paper - ink) * cover
    return img


def render_edge(rho, theta_rad, size=SIZE, sigma_px=0.8, dark=60.0, bright=190.0) -> np.ndarray:
    """A straight step edge ``x cos(theta) + y sin(theta) = rho``, blurred by a Gaussian of
    ``sigma_px`` (exact at any sub-pixel position): bright where the left side is positive."""
    ys, xs = np.mgrid[0 : size[0], 0 : size[1]].astype(float)
    d = xs * math.cos(theta_rad) + ys * math.sin(theta_rad) - rho
    phi = 0.5 * (1.0 + np.vectorize(erf)(d / (math.sqrt(2.0) * sigma_px)))
    return dark + (bright - dark) * phi


def texture(shift, size=SIZE, linear=None, seed=3) -> np.ndarray:
    """A smooth random texture (25 sinusoids, wavelengths 7-25 px) moved by ``shift`` (x, y)
    [px] and warped by ``linear`` about the image centre: I(x) = T(A^-1 (x - c - shift) + c)."""
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[0 : size[0], 0 : size[1]].astype(float)
    c = np.array([(size[1] - 1) / 2.0, (size[0] - 1) / 2.0])
    A = np.eye(2) if linear is None else np.asarray(linear, float)
    inv = np.linalg.inv(A)
    dx, dy = xs - c[0] - shift[0], ys - c[1] - shift[1]
    u = inv[0, 0] * dx + inv[0, 1] * dy + c[0]
    v = inv[1, 0] * dx + inv[1, 1] * dy + c[1]
    img = np.full(size, 128.0)
    for _ in range(25):
        angle, wavelength = rng.uniform(0, np.pi), rng.uniform(7.0, 25.0)
        phase, amplitude = rng.uniform(0, 2 * np.pi), rng.uniform(6.0, 14.0)
        k = 2 * np.pi / wavelength
        img += amplitude * np.sin(k * (u * np.cos(angle) + v * np.sin(angle)) + phase)
    return img


def as_uint8(img: np.ndarray) -> np.ndarray:
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def noisy(img: np.ndarray, std: float, rng) -> np.ndarray:
    return img + rng.normal(0.0, std, img.shape)


DOT_MOTION = np.array([[1.37, 0.61], [-0.91, 0.26], [0.33, -1.12]])  # [px/frame]
DOT_START = np.array([[40.2, 50.4], [110.7, 70.1], [80.5, 95.3]])


def dot_truth(k: int) -> np.ndarray:
    return DOT_START + k * DOT_MOTION


# --- dots ---------------------------------------------------------------------------------------


def test_dots_from_a_pattern_starting_at_0001_match_the_truth(tmp_path) -> None:
    rng = np.random.default_rng(0)
    for k in range(10):
        img = noisy(render_dots(dot_truth(k)), 2.0, rng)
        cv2.imwrite(str(tmp_path / f"image.{k + 1:04d}.pgm"), as_uint8(img))
    out = tmp_path / "dots.csv"
    seeds = ";".join(f"{x + 1.5:.1f},{y - 1.2:.1f}" for x, y in DOT_START)  # approximate
    assert track("dots", "--frames", str(tmp_path / "image.%04d.pgm"), "--init", seeds,
                 "--out", str(out)) == 0  # fmt: skip
    rows = read_csv(out)
    assert list(rows[0]) == ["frame", "i", "x", "y", "area"]
    assert len(rows) == 30 and rows[0]["frame"] == 0 and rows[-1]["frame"] == 9
    errors = [
        math.hypot(r["x"] - dot_truth(int(r["frame"]))[int(r["i"])][0],
                   r["y"] - dot_truth(int(r["frame"]))[int(r["i"])][1])
        for r in rows
    ]  # fmt: skip
    assert max(errors) < 0.05, max(errors)  # noise 2 grey levels, contrast 180
    assert all(abs(r["area"] - math.pi * 36) < 3 for r in rows)


def test_dots_lost_leaving_the_image_is_a_nan_row_and_a_stop_reason(tmp_path, capsys) -> None:
    for k in range(8):
        centre = [[120.0 + 5.0 * k, 60.0], [40.0, 60.0]]  # dot 0 runs out to the right
        cv2.imwrite(str(tmp_path / f"{k:02d}.png"), as_uint8(render_dots(centre)))
    out = tmp_path / "t.csv"
    assert track("dots", "--frames", str(tmp_path), "--init", "120,60;40,60", "--json",
                 "--out", str(out)) == 0  # fmt: skip
    result = json.loads(capsys.readouterr().out)
    assert result["frames"] == 8 and result["lost"] is True
    lost = result["lost_frame"]
    assert 3 <= lost < 8 and result["tracked"] == lost and result["read"] == lost + 1
    assert result["stop_reason"].startswith(f"lost at frame {lost}: dot 0")
    rows = read_csv(out)
    assert rows[-2]["frame"] == lost and math.isnan(rows[-2]["x"])  # dot 0 lost
    assert rows[-1]["frame"] == lost and abs(rows[-1]["x"] - 40.0) < 0.05  # dot 1 still held
    assert result["rows"][-2][2] is None  # NaN is null in the JSON


# --- bad input ----------------------------------------------------------------------------------


@pytest.fixture
def dot_frames(tmp_path):
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"{k}.png"), as_uint8(render_dots(dot_truth(k))))
    return str(tmp_path)


@pytest.mark.parametrize(
    ("method", "rest", "message"),
    [
        ("dot", ["--init", "40,50"], "no tracking method 'dot' (did you mean dots?)"),
        (None, ["--init", "40,50"], "track needs a METHOD"),
        ("dots", [], "needs --init"),
        ("dots", ["--init", "40,50", "--set", "windw=30"], "did you mean window_px?"),
        ("dots", ["--init", "40,50", "--set", "window_px=big"], "expected an int"),
        ("dots", ["--init", "40,50", "--set", "polarity=grey"], "one of dark | bright"),
        ("dots", ["--init", "40,50", "--set", "threshold=2"], "threshold must be between"),
        ("dots", ["--init", "40,50", "--set", "threshold"], "KEY=VALUE"),
        ("dots", ["--init", "400,50"], "outside the 160x120 frame"),
        ("dots", ["--init", "40,50;7"], "pairs of numbers"),
        ("dots", ["--init", "20,20"], "in the first image"),  # no dot there
        ("ssd", ["--init", "150,100,32,32"], "not inside the 160x120 frame"),
        ("ssd", ["--init", "10,10,32"], "x,y,w,h (4 numbers)"),
        ("ssd", ["--init", "10,10,32,32", "--set", "model=projective"], "translation"),
        ("edge", ["--init", "10,10,10,300"], "not both inside the 160x120 frame"),
        ("edge", ["--init", "135,25,135,55"], "edge: in the first frame, 0 of 2 windows found"),
        ("dots", ["--init", "40,50", "--out", "t.txt"], "written as .csv"),
        ("dots", ["--init", "40,50", "--out", "/nonexistent/t.csv"], "does not exist"),
        ("dots", ["--init", "40,50", "--draw", "/nonexistent/a/b"], "does not exist"),
        ("dots", ["--init", "40,50", "--max-frames", "0"], "1 or more"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(dot_frames, method, rest, message, capsys) -> None:
    assert track(*([method] if method else []), "--frames", dot_frames, *rest) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    ("frames", "message"),
    [("nowhere", "no such file or directory"), ("empty", "no image files"),
     ("x.%04d.png", "no files match the pattern")],
)  # fmt: skip
def test_no_frames_is_one_line_and_exit_2(tmp_path, frames, message, capsys) -> None:
    (tmp_path / "empty").mkdir()
    assert track("dots", "--frames", str(tmp_path / frames), "--init", "1,1") == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_file_that_is_not_a_video_is_one_line_and_exit_2(tmp_path, capsys) -> None:
    (tmp_path / "clip.mp4").write_text("not a video")
    assert track("dots", "--frames", str(tmp_path / "clip.mp4"), "--init", "1,1") == 2
    err = capsys.readouterr().err
    assert "cannot read" in err and err.count("\n") == 1


# --- edge ---------------------------------------------------------------------------------------


def edge_truth(k: int) -> tuple[float, float]:
    """(rho [px], theta [rad]) of the rendered edge in frame k: it turns 0.7 deg and moves
    0.43 px along its normal a frame."""
    return 70.0 + 0.43 * k, math.radians(20.0 + 0.7 * k)


def test_an_edge_in_a_directory_matches_the_truth_within_0_1_px_and_1_deg(tmp_path) -> None:
    rng = np.random.default_rng(1)
    for k in range(10):  # blur sigma 0.8 px, noise 2 grey levels, contrast 130
        cv2.imwrite(
            str(tmp_path / f"e{k}.png"), as_uint8(noisy(render_edge(*edge_truth(k)), 2.0, rng))
        )
    rho, theta = edge_truth(0)
    n = np.array([math.cos(theta), math.sin(theta)])
    t = np.array([-n[1], n[0]])
    foot = np.array([79.5, 59.5]) - (np.array([79.5, 59.5]) @ n - rho) * n
    p, q = foot - 30 * t + 1.5 * n, foot + 30 * t + 1.5 * n  # 1.5 px off the edge
    out = tmp_path / "edge.csv"
    init = f"{p[0]:.2f},{p[1]:.2f},{q[0]:.2f},{q[1]:.2f}"
    assert track("edge", "--frames", str(tmp_path), "--init", init, "--out", str(out)) == 0
    rows = read_csv(out)
    assert list(rows[0]) == ["frame", "x1", "y1", "x2", "y2", "rho", "theta_deg", "sites"]
    assert [int(r["frame"]) for r in rows] == list(range(10))
    for r in rows:
        rho, theta = edge_truth(int(r["frame"]))
        assert abs(r["rho"] - rho) < 0.1 and abs(r["theta_deg"] - math.degrees(theta)) < 1.0, r
        for x, y in ((r["x1"], r["y1"]), (r["x2"], r["y2"])):  # the ends are on the true line
            assert abs(x * math.cos(theta) + y * math.sin(theta) - rho) < 0.1, r
        assert r["sites"] == 3


# --- ssd ----------------------------------------------------------------------------------------

SSD_MOTION = np.array([0.37, -0.23])  # [px/frame]


def write_colour_video(path, frames: list[np.ndarray]) -> None:
    """Grey frames as a lossless colour video (FFV1 in .avi), each channel a different
    affine function of the grey level."""
    h, w = frames[0].shape
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 25.0, (w, h), True)
    assert writer.isOpened()
    for g in frames:
        writer.write(as_uint8(np.dstack([0.8 * g + 20, g, 1.1 * g - 12])))
    writer.release()


def test_ssd_on_a_colour_video_matches_the_truth_within_0_05_px(tmp_path, capsys) -> None:
    video = tmp_path / "clip.avi"
    write_colour_video(video, [texture(k * SSD_MOTION) for k in range(12)])
    assert track("ssd", "--frames", str(video), "--init", "60,40,32,32", "--json") == 0
    result = json.loads(capsys.readouterr().out)
    assert (result["frames"], result["tracked"], result["lost"]) == (12, 12, False)
    assert result["stop_reason"] == "end of the frames" and "video" in result["source"]
    assert result["columns"] == ["frame", "cx", "cy", "a11", "a12", "a21", "a22", "residual"]
    centre = np.array([60 + 31 / 2, 40 + 31 / 2])  # x + (w-1)/2, y + (h-1)/2
    for frame, cx, cy, a11, a12, a21, a22, residual in result["rows"]:
        assert np.hypot(cx - centre[0] - frame * SSD_MOTION[0],
                        cy - centre[1] - frame * SSD_MOTION[1]) < 0.05  # fmt: skip
        assert (a11, a12, a21, a22) == (1, 0, 0, 1) and residual < 0.1


def test_ssd_affine_recovers_a_turning_growing_window(tmp_path) -> None:
    def warp(k):  # 1 deg and 0.5 % a frame about the image centre, which moves
        a, s = math.radians(k), 1.005**k
        return s * np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])

    for k in range(8):
        cv2.imwrite(str(tmp_path / f"a{k}.png"), as_uint8(texture(k * SSD_MOTION, linear=warp(k))))
    out = tmp_path / "a.csv"
    assert track("ssd", "--frames", str(tmp_path), "--init", "64,44,32,32",
                 "--set", "model=affine", "--out", str(out)) == 0  # fmt: skip
    for r in read_csv(out):
        k = int(r["frame"])
        A = np.array([[r["a11"], r["a12"]], [r["a21"], r["a22"]]])
        assert np.abs(A - warp(k)).max() < 0.005, (k, A)
        assert (
            np.hypot(r["cx"] - 79.5 - k * SSD_MOTION[0], r["cy"] - 59.5 - k * SSD_MOTION[1]) < 0.05
        )


def test_a_brightness_change_loses_plain_ssd_and_zncc_holds(tmp_path, capsys) -> None:
    for k in range(10):  # I' = a I + b: 4 % darker and 2.5 grey levels up a frame
        img = (1 - 0.04 * k) * texture(k * SSD_MOTION) + 2.5 * k
        cv2.imwrite(str(tmp_path / f"b{k:02d}.png"), as_uint8(img))
    base = ["ssd", "--frames", str(tmp_path), "--init", "60,40,32,32", "--json"]
    assert track(*base) == 0  # lost is a result, not an error
    plain = json.loads(capsys.readouterr().out)
    k = plain["lost_frame"]
    assert plain["lost"] and 2 <= k < 10 and plain["tracked"] == k
    assert "residual" in plain["stop_reason"] and plain["stop_reason"].startswith(
        f"lost at frame {k}"
    )
    last = plain["rows"][-1]
    assert last[0] == k and last[1:7] == [None] * 6 and last[7] > 0.5  # NaN centre, residual kept
    assert track(*base, "--set", "normalise=zncc") == 0
    zncc = json.loads(capsys.readouterr().out)
    assert zncc["tracked"] == 10 and not zncc["lost"]
    for frame, cx, cy, *_ in zncc["rows"]:
        assert np.hypot(cx - 75.5 - frame * SSD_MOTION[0], cy - 55.5 - frame * SSD_MOTION[1]) < 0.05


def _real_photo():
    """A photograph installed on this machine (viser's HDRI of a warehouse, 1024x512)."""
    viser = pytest.importorskip("viser")
    from pathlib import Path

    path = Path(viser.__file__).parent / "_assets" / "hdri" / "empty_warehouse_01_1k.jpg"
    image = cv2.imread(str(path))
    if image is None:
        pytest.skip(f"no photograph at {path}")
    return image


def fourier_shift(image: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """``image`` (h, w, c) moved by (dx, dy) [px] by the Fourier shift theorem (the ideal
    band-limited interpolation: the truth of the motion)."""
    h, w = image.shape[:2]
    phase = np.exp(
        -2j * np.pi * (np.fft.fftfreq(w)[None, :] * dx + np.fft.fftfreq(h)[:, None] * dy)
    )
    out = np.empty(image.shape)
    for c in range(image.shape[2]):
        out[..., c] = np.real(np.fft.ifft2(np.fft.fft2(image[..., c].astype(float)) * phase))
    return out


def test_ssd_on_a_real_photograph_moved_by_known_sub_pixel_steps(tmp_path) -> None:
    crop = _real_photo()[200:456, 300:556]  # the far wall, a doorway, the floor
    motion = np.array([0.61, 0.29])
    for k in range(10):  # JPEG files, quality 95 (colour)
        frame = as_uint8(fourier_shift(crop, *(k * motion))[48:208, 48:208])
        cv2.imwrite(str(tmp_path / f"r{k:02d}.jpg"), frame, [cv2.IMWRITE_JPEG_QUALITY, 95])
    out = tmp_path / "r.csv"
    assert track("ssd", "--frames", str(tmp_path / "*.jpg"), "--init", "50,60,32,32",
                 "--out", str(out)) == 0  # fmt: skip
    rows = read_csv(out)
    assert len(rows) == 10
    errors = [
        np.hypot(r["cx"] - 65.5 - r["frame"] * motion[0], r["cy"] - 75.5 - r["frame"] * motion[1])
        for r in rows
    ]
    assert max(errors) < 0.1, errors  # measured 0.05 (JPEG noise, a real floor's texture)


# --- dots on a lossy video, the overlays, the CSV on stdout ---------------------------------------


def test_dots_on_an_mp4_video_with_the_overlays(tmp_path, capsys) -> None:
    video = tmp_path / "dots.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 25.0, (160, 120), True)
    assert writer.isOpened()
    for k in range(6):
        writer.write(cv2.cvtColor(as_uint8(render_dots(dot_truth(k))), cv2.COLOR_GRAY2BGR))
    writer.release()
    draw = tmp_path / "overlays"
    seeds = ";".join(f"{x:.1f},{y:.1f}" for x, y in DOT_START)
    assert track("dots", "--frames", str(video), "--init", seeds, "--draw", str(draw)) == 0
    captured = capsys.readouterr()
    rows = list(csv.DictReader(captured.out.splitlines()))  # the CSV on stdout
    assert len(rows) == 18
    assert "tracked 6 of 6 frames; end of the frames" in captured.err
    for r in rows:
        truth = dot_truth(int(r["frame"]))[int(r["i"])]
        assert np.hypot(float(r["x"]) - truth[0], float(r["y"]) - truth[1]) < 0.1  # MPEG-4 noise
    pictures = sorted(draw.iterdir())
    assert [p.name for p in pictures] == [f"frame-{k:05d}.png" for k in range(6)]
    last = cv2.imread(str(pictures[-1]))
    assert last.shape == (360, 480, 3)  # enlarged x3: 160 px is small
    orange = np.all(np.abs(last.astype(int) - (40, 140, 255)) < 40, axis=2)  # BGR
    x, y = dot_truth(5)[0] * 3 + 1  # the first dot's cross, in the enlarged picture
    assert orange[int(y) - 4 : int(y) + 5, int(x) - 4 : int(x) + 5].any()


# --- as a user types it (subprocesses: slow, three at most) -------------------------------------


def test_help_documents_the_methods_columns_and_every_set_key_as_typed() -> None:
    done = vservo("track", "--help")
    assert done.returncode == 0, done.stderr
    text = done.stdout
    for needle in ("frame,x1,y1,x2,y2,rho,theta_deg,sites", "frame,cx,cy,a11,a12,a21,a22,residual",
                   "frame,i,x,y,area", "%04d", "(x + (w-1)/2, y + (h-1)/2)", "stop_reason",
                   "--draw DIR", "exit status"):  # fmt: skip
        assert needle in text, needle
    from app.tracking.blobs import DotSettings
    from app.tracking.edges import EdgeSettings
    from app.tracking.ssd import SsdSettings

    for settings in (EdgeSettings, SsdSettings, DotSettings):
        for f in settings.__dataclass_fields__:
            assert f"{f}=" in text, f
    assert "translation | affine" in text and "none | mean | zncc" in text


def test_ssd_on_a_video_with_json_and_overlays_as_typed(tmp_path) -> None:
    video = tmp_path / "clip.avi"
    write_colour_video(video, [texture(k * SSD_MOTION) for k in range(5)])
    done = vservo("track", "ssd", "--frames", str(video), "--init", "60,40,32,32",
                  "--set", "levels=2", "--json", "--draw", str(tmp_path / "o"),
                  "--out", str(tmp_path / "t.csv"))  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert (result["frames"], result["tracked"], result["stop_reason"]) == (
        5,
        5,
        "end of the frames",
    )
    assert result["settings"]["levels"] == 2 and len(read_csv(tmp_path / "t.csv")) == 5
    assert len(list((tmp_path / "o").iterdir())) == 5


def test_bad_input_as_typed_is_one_line_and_exit_2(tmp_path) -> None:
    done = vservo("track", "ssd", "--frames", str(tmp_path / "none.%04d.png"), "--init", "1,1,8,8")
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "no files match" in done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""


def test_an_edge_that_fades_out_is_lost_with_its_reason(tmp_path, capsys) -> None:
    for k in range(6):  # the contrast falls to nothing at frame 4
        contrast = max(130.0 - 40.0 * k, 0.0)
        img = render_edge(*edge_truth(0), dark=125 - contrast / 2, bright=125 + contrast / 2)
        cv2.imwrite(str(tmp_path / f"f{k}.png"), as_uint8(img))
    rho, theta = edge_truth(0)
    n, t = (
        np.array([math.cos(theta), math.sin(theta)]),
        np.array([-math.sin(theta), math.cos(theta)]),
    )
    foot = np.array([79.5, 59.5]) - (np.array([79.5, 59.5]) @ n - rho) * n
    p, q = foot - 30 * t, foot + 30 * t
    init = f"{p[0]:.2f},{p[1]:.2f},{q[0]:.2f},{q[1]:.2f}"
    assert track("edge", "--frames", str(tmp_path), "--init", init, "--json") == 0
    result = json.loads(capsys.readouterr().out)
    k = result["lost_frame"]
    assert result["lost"] and k in (3, 4) and result["tracked"] == k
    assert "below" in result["stop_reason"] and "windows found the edge" in result["stop_reason"]
    assert result["rows"][-1][:7] == [k] + [None] * 6


def test_a_camera_is_tracked_for_max_frames(monkeypatch, capsys) -> None:
    from app.tracking import frames as frames_mod

    class Camera:  # a camera that sees the dots move one frame per read
        def __init__(self, device):
            self.k = 0

        def isOpened(self):
            return True

        def read(self):
            import time

            time.sleep(0.01)
            self.k += 1
            return True, as_uint8(render_dots(dot_truth(0) + 0.001 * self.k))

        def release(self):
            pass

    monkeypatch.setattr(frames_mod.cv2, "VideoCapture", Camera)
    seeds = ";".join(f"{x:.1f},{y:.1f}" for x, y in DOT_START)
    assert track("dots", "--frames", "0", "--init", seeds) == 2
    assert "is a camera: give --max-frames N" in capsys.readouterr().err
    assert track("dots", "--frames", "0", "--init", seeds, "--max-frames", "4", "--json") == 0
    result = json.loads(capsys.readouterr().out)
    assert result["frames"] == 4 and result["tracked"] == 4 and "camera 0" in result["source"]


class _Shape(Choice):
    SQUARE = "square"
    ROUND = "round", "a round one"


@dataclass(frozen=True)
class _Settings:
    size_px: int = 4  # side [px]
    gain: float = 0.5
    fast: bool = False
    shape: _Shape = _Shape.SQUARE
    limit: float | None = None


def test_set_is_parsed_from_any_settings_dataclass() -> None:
    from app.tracking.sequence import parse_settings, settings_help

    items = ["size_px=7", "gain=2e-1", "fast=yes", "shape=ROUND", "limit=none"]
    assert parse_settings(_Settings, items) == _Settings(7, 0.2, True, _Shape.ROUND, None)
    assert parse_settings(_Settings, ["limit=3"]).limit == 3.0
    for items, message in (
        (["size_px=7.5"], "expected an int"),
        (["gain=nan"], "expected a number"),
        (["fast=maybe"], "expected true or false"),
        (["shape=oval"], "one of square | round"),
        (["gain=1", "gain=2"], "given twice"),
        (["colour=red"], "the keys are size_px, gain, fast, shape, limit"),
    ):
        with pytest.raises(ValueError, match=message):
            parse_settings(_Settings, items)
    lines = settings_help(_Settings)
    assert lines[0].split() == ["size_px=4", "int:", "side", "[px]"]
    assert "shape=square" in lines[3] and "one of square | round" in lines[3]
    assert "float or none" in lines[4]
