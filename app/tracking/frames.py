"""Frame sources: the images a tracker runs on, from files, a video or a camera.

:func:`open_frames` takes what a user types (``vservo track --frames``, ``vservo serve
--video``) and returns a :class:`FrameSource`:

- a **directory**: its image files (by extension: .png .pgm .jpg .tif ...), sorted by name with
  runs of digits compared as numbers (``img2.png`` before ``img10.png``);
- a **printf pattern** such as ``seq/image.%04d.pgm``: the files it names, in the order of
  their numbers; the first is frame 0 whether the numbers start at 0000 or 0001, and missing
  numbers are skipped (``describe()`` names them);
- a **glob** such as ``seq/*.png`` (sorted as a directory is);
- a single **image file**: a sequence of one frame;
- a **video file** (OpenCV's FFmpeg reader); the frame count OpenCV reports is checked against
  the frames actually read (by a counting pass at opening, up to :data:`COUNT_PASS_MAX`
  frames; a longer video is taken at its word until a read fails), and ``count`` is what was
  read;
- a **camera**: a device index such as ``"0"`` (or ``/dev/video0``), OpenCV's capture.

Frames are numbered from 0 in the order read; the arrays given are read-only (the last frame
is cached and shared between callers). :meth:`FrameSource.frame` gives frame ``k`` as a
grey float64 image on the 0-255 scale (colour is converted with ``cv2.cvtColor(BGR2GRAY)`` in
float32, so no rounding to whole grey levels; 16-bit images are divided by 257; float images are
taken as they are). :meth:`FrameSource.raw` gives it as read (grey or BGR, its own dtype), for
drawing on. Past the last frame of a file source, ``at_end="wrap"`` (the default) starts again
from frame 0 (``k mod count``: a looping video) and ``at_end="hold"`` keeps giving the last
frame. A camera gives its latest frame, whatever ``k``, and has ``count = None``.

Every error (nothing there, no frames, an unreadable file, a frame of another size, a camera
that does not open) is a ``ValueError`` with a one-line message. Sources are safe to share
between threads (one lock each).
"""

from __future__ import annotations

import glob as globlib
import re
import threading
import time
from abc import ABC, abstractmethod
from pathlib import Path

import cv2
import numpy as np

from app.imaging.video_file import quiet_stderr

__all__ = [
    "IMAGE_SUFFIXES",
    "CameraFrames",
    "FrameSource",
    "ImageFrames",
    "VideoFrames",
    "is_camera",
    "natural_key",
    "open_frames",
    "to_grey",
]

IMAGE_SUFFIXES = frozenset(
    (".png", ".pgm", ".ppm", ".pbm", ".pnm", ".pfm", ".jpg", ".jpeg", ".jpe", ".jp2", ".bmp",
     ".dib", ".tif", ".tiff", ".webp", ".exr", ".hdr", ".sr", ".ras")
)  # fmt: skip
AT_END = ("wrap", "hold")
COUNT_PASS_MAX = 2000  # [frames] a video that reports at most this many is counted at opening
CAMERA_WAIT_S = 5.0  # [s] how long a camera may take to give its first frame
_PRINTF = re.compile(r"%(0?)(\d*)d")
_counted: dict[tuple, tuple[int, int]] = {}  # (path, mtime, size) -> (count, reported)
_cameras: dict[object, CameraFrames] = {}  # the open cameras, shared by every open_frames
_cameras_lock = threading.Lock()


def natural_key(name: str) -> tuple:
    """Sort key for file names: runs of digits compare as numbers (``a2`` before ``a10``)."""
    return tuple(
        (0, int(part), part) if part.isdigit() else (1, 0, part.lower())
        for part in re.split(r"(\d+)", name)
        if part
    )


def to_grey(image: np.ndarray) -> np.ndarray:
    """A frame as read (grey, BGR or BGRA; uint8, uint16 or float) as grey float64 on the 0-255
    scale: colour by ``cv2.cvtColor`` in float32 (the BGR2GRAY weights 0.299 R + 0.587 G +
    0.114 B, no rounding), uint16 divided by 257, other integers by ``(max + 1) / 256``."""
    img = np.asarray(image)
    if img.dtype == np.uint16:
        scale = 1.0 / 257.0
    elif img.dtype == np.uint8 or img.dtype.kind == "f":
        scale = 1.0
    elif img.dtype.kind in "iu":
        scale = 256.0 / (float(np.iinfo(img.dtype).max) + 1.0)
    else:
        raise ValueError(f"frames: an image of type {img.dtype} is not supported")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3:
        code = {3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY}.get(img.shape[2])
        if code is None:
            raise ValueError(f"frames: an image with {img.shape[2]} channels is not supported")
        grey = cv2.cvtColor(img.astype(np.float32), code).astype(np.float64)
    elif img.ndim == 2:
        grey = img.astype(np.float64)
    else:
        raise ValueError(f"frames: an image of shape {img.shape} is not supported")
    return grey * scale if scale != 1.0 else grey


class FrameSource(ABC):
    """Frames numbered from 0: :meth:`frame` (grey float64), :meth:`raw` (as read),
    ``count`` (None for a camera), ``size`` (height, width) [px], ``colour`` (the frames are
    colour), :meth:`describe`, :meth:`close` (also a context manager)."""

    kind = "frames"
    count: int | None
    size: tuple[int, int]
    colour: bool
    at_end: str = "wrap"

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._cached: tuple[int, np.ndarray, np.ndarray | None] | None = None

    def index(self, k: int) -> int:
        """The frame actually given for ``k``: ``k mod count`` (wrap) or ``min(k, count - 1)``
        (hold)."""
        k = int(k)
        if k < 0:
            raise ValueError(f"frames: frame {k}: frames are numbered from 0")
        count = self.count
        if count is None:
            return k
        return k % count if self.at_end == "wrap" else min(k, count - 1)

    def raw(self, k: int) -> np.ndarray:
        """Frame ``k`` as read: 2D grey or (h, w, 3) BGR, in its own dtype."""
        with self._lock:
            i = self.index(k)
            if self._cached is None or self._cached[0] != i:
                self._cached = (i, _read_only(self._read(i)), None)
            return self._cached[1]

    def frame(self, k: int) -> np.ndarray:
        """Frame ``k`` as a grey float64 image on the 0-255 scale (see :func:`to_grey`)."""
        with self._lock:
            raw = self.raw(k)
            i, _, grey = self._cached
            if grey is None:
                grey = _read_only(to_grey(raw))
                self._cached = (i, raw, grey)
            return grey

    def __iter__(self):
        """The grey frames 0 .. count - 1 (a camera: until it stops)."""
        k = 0
        while self.count is None or k < self.count:
            yield self.frame(k)
            k += 1

    @abstractmethod
    def describe(self) -> str:
        """One line saying what the frames are (a path, a count, a size)."""

    def close(self) -> None:
        self._cached = None

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @abstractmethod
    def _read(self, i: int) -> np.ndarray:
        """Frame ``i`` as read (colour or grey, its own dtype)."""

    def _check_size(self, image: np.ndarray, what: str) -> np.ndarray:
        if image.shape[:2] != self.size:
            h, w = image.shape[:2]
            raise ValueError(
                f"frames: {what} is {w}x{h} px, the first frame {self.size[1]}x{self.size[0]}"
            )
        return image

    def _size_text(self) -> str:
        h, w = self.size
        return f"{w}x{h} px {'colour' if self.colour else 'grey'}"


def _read_only(image: np.ndarray) -> np.ndarray:
    """The cached frame, locked: every caller of frame(k) gets the same array."""
    image.flags.writeable = False
    return image


def _check_at_end(at_end: str) -> str:
    if at_end not in AT_END:
        raise ValueError(f"frames: at_end must be one of {', '.join(AT_END)}, got {at_end!r}")
    return at_end


def _imread(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError(f"frames: cannot read {path} as an image")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    return img


class ImageFrames(FrameSource):
    """Frames from image files, one a frame, in the given order."""

    kind = "images"

    def __init__(self, paths: list[Path], label: str, note: str = "", at_end: str = "wrap"):
        super().__init__()
        if not paths:
            raise ValueError(f"frames: no image files in {label}")
        self.paths = list(paths)
        self.label = label
        self.note = note
        self.at_end = _check_at_end(at_end)
        self.count = len(self.paths)
        first = _imread(self.paths[0])
        self.size = first.shape[:2]
        self.colour = first.ndim == 3
        self._cached = (0, _read_only(first), None)

    def _read(self, i: int) -> np.ndarray:
        return self._check_size(_imread(self.paths[i]), f"frame {i} ({self.paths[i].name})")

    def describe(self) -> str:
        n = self.count
        what = f"{n} image{'s' if n != 1 else ''} from {self.label}"
        ends = f" ({self.paths[0].name} .. {self.paths[-1].name})" if n > 1 else ""
        note = f"; {self.note}" if self.note else ""
        return f"{what}{ends}, {self._size_text()}{note}"


class VideoFrames(FrameSource):
    """Frames from a video file, read in order by OpenCV's FFmpeg reader.

    At opening, a video that reports at most :data:`COUNT_PASS_MAX` frames (or none) is
    counted by grabbing every frame, and ``count`` is the number actually read (``reported``
    keeps OpenCV's figure, ``describe()`` says when they differ). A longer one is taken at its
    word until a read fails, which then ends it (``count`` shrinks). Reading is sequential:
    going back (a wrap, or a lesson's reset) reopens the file and reads forward again.
    """

    kind = "video"

    def __init__(self, path: Path, at_end: str = "wrap"):
        super().__init__()
        self.path = Path(path)
        self.at_end = _check_at_end(at_end)
        capture = self._open()
        stat = self.path.stat()
        key = (str(self.path.resolve()), stat.st_mtime_ns, stat.st_size)
        self.reported = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        fps = float(capture.get(cv2.CAP_PROP_FPS))
        self.fps = fps if np.isfinite(fps) and fps > 0 else None
        ok, first = capture.read()
        if not ok or first is None:
            capture.release()
            raise ValueError(f"frames: no frames in the video {self.path}")
        self.size = first.shape[:2]
        self.colour = first.ndim == 3 and not _is_grey_bgr(first)
        self.counted = self.reported <= COUNT_PASS_MAX
        if self.counted:
            if key not in _counted:  # counted once per file (each browser tab opens its own)
                n = 1
                while capture.grab():
                    n += 1
                _counted[key] = (n, self.reported)
            capture.release()
            self.count = _counted[key][0]
            self._capture, self._next = None, 0
        else:
            self.count = self.reported
            self._capture, self._next = capture, 1
        self._cached = (0, _read_only(first), None)

    def _open(self):
        if not self.path.is_file():
            raise ValueError(f"frames: no such file {self.path}")
        with quiet_stderr():
            capture = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
        if not capture.isOpened():
            raise ValueError(f"frames: OpenCV cannot read {self.path} as a video")
        return capture

    def _read(self, i: int) -> np.ndarray:
        if self._capture is None or i < self._next:
            if self._capture is not None:
                self._capture.release()
            self._capture, self._next = self._open(), 0
        while self._next < i:  # skip to frame i
            if not self._capture.grab():
                return self._ended(i)
            self._next += 1
        ok, image = self._capture.read()
        if not ok or image is None:
            return self._ended(i)
        self._next += 1
        return self._check_size(image, f"frame {i}")

    def _ended(self, i: int) -> np.ndarray:
        """A read failed at frame ``self._next``: the video ends there."""
        end = self._next
        if end == 0:
            raise ValueError(f"frames: {self.path} gave no frame when read again")
        if end >= self.count:  # the file changed since it was counted
            raise ValueError(f"frames: {self.path} ended before frame {i}")
        self.count = end
        self._capture.release()
        self._capture, self._next = None, 0
        return self._read(self.index(i))

    def describe(self) -> str:
        fps = f", {self.fps:g} fps" if self.fps else ""
        said = ""
        if self.counted and self.reported != self.count:
            said = f" (OpenCV reported {self.reported})"
        elif not self.counted and self.reported != self.count:
            said = f" (OpenCV reported {self.reported}, it ended sooner)"
        elif not self.counted:
            said = " (as OpenCV reports: not counted)"
        return f"video {self.path}: {self.count} frames{said}, {self._size_text()}{fps}"

    def close(self) -> None:
        with self._lock:
            if self._capture is not None:
                self._capture.release()
                self._capture = None
            super().close()


def _is_grey_bgr(image: np.ndarray) -> bool:
    """A BGR frame whose three channels are equal (a grey video decoded as colour)."""
    return bool(
        np.array_equal(image[:, :, 0], image[:, :, 1])
        and np.array_equal(image[:, :, 1], image[:, :, 2])
    )


class CameraFrames(FrameSource):
    """The latest frame of a camera (OpenCV's capture), whatever ``k``: a thread reads the
    camera continuously so that a frame is never older than one camera period. ``count`` is
    None; ``grabbed`` counts the frames the camera has given (a new one when it changes).
    :func:`open_frames` shares one instance per device between its callers (a device opens
    once); each caller closes it, and the last close releases the device."""

    kind = "camera"

    def __init__(self, device: int | str, wait_s: float = CAMERA_WAIT_S):
        super().__init__()
        self.device = device
        self.count = None
        with quiet_stderr():
            self._capture = cv2.VideoCapture(device)
        if not self._capture.isOpened():
            self._capture.release()
            raise ValueError(
                f"frames: camera {device} does not open (no such device, or it is in use)"
            )
        self._latest: np.ndarray | None = None
        self.grabbed = 0
        self.users = 1
        self._failed = ""
        self._fresh = threading.Condition(self._lock)
        self._running = True
        self._thread = threading.Thread(target=self._grab, name=f"camera-{device}", daemon=True)
        self._thread.start()
        with self._fresh:
            self._fresh.wait_for(lambda: self._latest is not None or self._failed, wait_s)
            first = self._latest
        if first is None:
            self.close()
            raise ValueError(f"frames: camera {device} gave no frame in {wait_s:g} s")
        self.size = first.shape[:2]
        self.colour = first.ndim == 3

    def _grab(self) -> None:
        failures = 0
        while self._running:
            ok, image = self._capture.read()
            with self._fresh:
                if ok and image is not None:
                    self._latest, failures = image, 0
                    self.grabbed += 1
                    self._cached = None
                    self._fresh.notify_all()
                    continue
                failures += 1
                if failures >= 50:
                    self._failed = f"frames: camera {self.device} stopped giving frames"
                    self._fresh.notify_all()
                    return
            time.sleep(0.01)

    def index(self, k: int) -> int:
        return self.grabbed

    def wait_for_new(self, seen: int, timeout_s: float = 1.0) -> int:
        """Wait (up to ``timeout_s``) until the camera has given a frame after its frame
        number ``seen`` (a value of ``grabbed``); the frame number now."""
        with self._fresh:
            self._fresh.wait_for(lambda: self.grabbed > seen or self._failed, timeout_s)
            return self.grabbed

    def _read(self, i: int) -> np.ndarray:
        if self._failed:
            raise ValueError(self._failed)
        return self._check_size(self._latest, "the camera's frame")

    def describe(self) -> str:
        return f"camera {self.device}: {self._size_text()}, the latest frame"

    def close(self) -> None:
        with _cameras_lock:
            self.users -= 1
            if self.users > 0:
                return
            if _cameras.get(self.device) is self:
                del _cameras[self.device]
        self._running = False
        thread = getattr(self, "_thread", None)
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)
        self._capture.release()
        super().close()


def open_frames(spec: str, at_end: str = "wrap") -> FrameSource:
    """The frames ``spec`` names: a directory, a printf pattern (``seq/img.%04d.png``), a glob
    (``seq/*.png``), an image file, a video file, or a camera (``"0"``, ``/dev/video0``: a
    number names a camera unless a file or directory of that name exists); see
    the module's docstring. ``at_end``: past the last frame, ``"wrap"`` to frame 0 or
    ``"hold"`` the last one. One-line ``ValueError`` if there is nothing to read."""
    _check_at_end(at_end)
    text = str(spec).strip()
    if not text:
        raise ValueError("frames: no path given")
    if is_camera(text):
        return _open_camera(int(text) if text.isdigit() else text)
    path = Path(text).expanduser()
    if path.is_dir():
        files = [p for p in path.iterdir() if _is_image(p)]
        files.sort(key=lambda p: natural_key(p.name))
        return ImageFrames(files, f"the directory {path}", at_end=at_end)
    if _PRINTF.search(path.name):
        return _printf_frames(path, at_end)
    if any(c in path.name for c in "*?["):
        files = [Path(p) for p in globlib.glob(str(path)) if _is_image(Path(p))]
        files.sort(key=lambda p: natural_key(p.name))
        if not files:
            raise ValueError(f"frames: no image files match {path}")
        return ImageFrames(files, f"the files {path}", at_end=at_end)
    if not path.exists():
        raise ValueError(f"frames: no such file or directory {path}")
    if path.suffix.lower() in IMAGE_SUFFIXES:
        return ImageFrames([path], str(path), at_end=at_end)
    return VideoFrames(path, at_end=at_end)


def is_camera(spec: str) -> bool:
    """Whether :func:`open_frames` takes ``spec`` as a camera: a device number (unless a file
    or directory of that name exists) or ``/dev/videoN``."""
    text = str(spec).strip()
    if re.fullmatch(r"/dev/video\d+", text):
        return True
    return text.isdigit() and not Path(text).exists()


def _open_camera(device: int | str) -> CameraFrames:
    """The open camera ``device`` (shared), or a newly opened one."""
    with _cameras_lock:
        camera = _cameras.get(device)
        if camera is not None and camera._running and not camera._failed:
            camera.users += 1
            return camera
    camera = CameraFrames(device)
    with _cameras_lock:
        _cameras[device] = camera
    return camera


def _is_image(path: Path) -> bool:
    return path.suffix.lower() in IMAGE_SUFFIXES and not path.name.startswith(".")


def _printf_frames(path: Path, at_end: str) -> ImageFrames:
    """The files a printf pattern names, by number (the first is frame 0)."""
    name = path.name
    matches = list(_PRINTF.finditer(name.replace("%%", "\0\0")))
    if len(matches) != 1:
        raise ValueError(f"frames: {path}: a pattern takes one %d (such as %04d)")
    m = matches[0]
    head, tail = name[: m.start()].replace("%%", "%"), name[m.end() :].replace("%%", "%")
    regex = re.compile(re.escape(head) + r"(\d+)" + re.escape(tail) + r"\Z")
    folder = path.parent
    if not folder.is_dir():
        raise ValueError(f"frames: {path}: the directory {folder} does not exist")
    numbered = []
    for entry in folder.iterdir():
        hit = regex.match(entry.name)
        if hit and (name % int(hit.group(1))) == entry.name:
            numbered.append((int(hit.group(1)), entry))
    if not numbered:
        raise ValueError(f"frames: no files match the pattern {path}")
    numbered.sort()
    numbers = [n for n, _ in numbered]
    missing = sorted(set(range(numbers[0], numbers[-1] + 1)) - set(numbers))
    note = f"numbers {numbers[0]}-{numbers[-1]}"
    if missing:
        shown = ", ".join(str(n) for n in missing[:5]) + (", ..." if len(missing) > 5 else "")
        note += f", {len(missing)} missing ({shown}): skipped"
    return ImageFrames([p for _, p in numbered], f"the pattern {path}", note, at_end)
