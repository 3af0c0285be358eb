"""Synthetic image sequences with exactly known sub-pixel motion, for the area-based trackers
(tutorial VI-B) and their checks.

The texture is a smooth random function of the plane, a sum of K plane waves

    ``T(s) = mean + sum_k a_k cos(2 pi k_k . s + phi_k)``,

with wave vectors spread evenly over directions and log-evenly over wavelengths between
``shortest_px`` and ``longest_px`` and equal amplitudes: equal energy per octave, as natural
images roughly have (a power spectrum ~ 1/f^2), so that the image looks alike at every level
of a pyramid. Band-limited (no wavelength under ``shortest_px``, 6 px by default), so that
bilinear interpolation between pixels, which the trackers use, is close to the truth.

A frame shows the texture moved by an affine map: ``I(x) = T(A^-1 (x - o))``: the texture point
``s`` is at ``o + A s`` in the image. That is still a sum of plane waves (wave vectors
``A^-T k``), evaluated exactly at every pixel as one complex matrix product: there is no
resampling, and the truth of every frame is exact. Blur is exact too: a Gaussian of ``blur_px``
multiplies each wave by ``exp(-2 pi^2 blur^2 |q|^2)``.

On top: light ``I' = a I + b`` (contrast a, brightness b), Gaussian noise, a flat patch that
covers part of the window, and 8-bit quantisation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Sequence", "Texture", "cover", "quantise", "sequence", "translating", "truth"]


@dataclass(frozen=True)
class Texture:
    """``T(s) = mean + sum a cos(2 pi k . s + phi)``: ``wave_vectors`` (K, 2) [cycles/px],
    ``amplitudes`` (K,) [grey], ``phases`` (K,) [rad]."""

    wave_vectors: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    mean: float = 128.0  # [grey]
    _bases: dict = field(default_factory=dict, compare=False, repr=False)  # render's cache

    @classmethod
    def random(
        cls,
        seed: int = 0,
        waves: int = 192,
        shortest_px: float = 6.0,  # the shortest wavelength [px]
        longest_px: float = 96.0,  # the longest [px]
        sd: float = 32.0,  # the texture's standard deviation [grey]
        mean: float = 128.0,  # [grey]
    ) -> Texture:
        rng = np.random.default_rng(seed)
        # wavelengths log-evenly spaced (stratified), directions evenly (golden angle)
        u = (np.arange(waves) + rng.uniform(0.0, 1.0, waves)) / waves
        wavelength = shortest_px * (longest_px / shortest_px) ** rng.permutation(u)
        angle = np.arange(waves) * np.pi * (3.0 - np.sqrt(5.0)) + rng.uniform(0, np.pi)
        k = np.column_stack([np.cos(angle), np.sin(angle)]) / wavelength[:, None]
        a = np.full(waves, sd * np.sqrt(2.0 / waves))
        return cls(k, a, rng.uniform(0.0, 2.0 * np.pi, waves), mean)

    @property
    def sd(self) -> float:
        """The texture's standard deviation over the plane [grey]."""
        return float(np.sqrt(np.sum(self.amplitudes**2) / 2.0))

    def _waves(self, offset, linear, blur_px: float):
        """The image-plane wave vectors q (K, 2) and complex coefficients (K,)."""
        A = np.eye(2) if linear is None else np.asarray(linear, dtype=float)
        q = self.wave_vectors @ np.linalg.inv(A)  # rows: k^T A^-1 = (A^-T k)^T
        o = np.asarray(offset, dtype=float).reshape(2)
        coef = self.amplitudes * np.exp(1j * (self.phases - 2.0 * np.pi * (q @ o)))
        if blur_px > 0.0:
            coef = coef * np.exp(-2.0 * np.pi**2 * blur_px**2 * np.sum(q * q, axis=1))
        return q, coef

    def render(
        self,
        shape: tuple[int, int],
        offset=(0.0, 0.0),
        linear=None,
        blur_px: float = 0.0,
        dtype=np.float64,
    ) -> np.ndarray:
        """The image ``(h, w)`` of ``I(x) = T(A^-1 (x - o))``, blurred by a Gaussian of
        standard deviation ``blur_px`` [px]: exact at every pixel centre (float64; float32
        computes twice as fast, to about 1e-4 grey). For a translation the waves' pixel
        factors are kept from one frame to the next: only their phases change."""
        h, w = shape
        q, coef = self._waves(offset, linear, blur_px)
        if linear is None or np.array_equal(linear, np.eye(2)):
            key = (h, w, np.dtype(dtype).str)
            if key not in self._bases:
                self._bases.clear()
                self._bases[key] = self._pixel_factors(q, h, w, dtype)
            ey, right = self._bases[key]
        else:
            ey, right = self._pixel_factors(q, h, w, dtype)
        ey = ey * coef.astype(np.complex64 if dtype == np.float32 else np.complex128)
        # Re(ey @ ex) as one real product, [Re ey, -Im ey] @ [Re ex; Im ex]: half the work
        return self.mean + np.hstack([ey.real, -ey.imag]) @ right

    @staticmethod
    def _pixel_factors(q: np.ndarray, h: int, w: int, dtype):
        """``exp(2 pi i q_y y)`` (h, K) and ``[Re; Im] exp(2 pi i q_x x)`` (2K, w)."""
        ex = np.exp(2j * np.pi * np.outer(q[:, 0], np.arange(w)))
        ey = np.exp(2j * np.pi * np.outer(np.arange(h), q[:, 1]))
        complex_type = np.complex64 if dtype == np.float32 else np.complex128
        return ey.astype(complex_type), np.vstack([ex.real, ex.imag]).astype(dtype)

    def at(self, x, y, offset=(0.0, 0.0), linear=None) -> np.ndarray:
        """``I(x, y)`` at any points (the same function as :meth:`render`, point by point)."""
        q, coef = self._waves(offset, linear, 0.0)
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        phase = 2.0 * np.pi * (x[..., None] * q[:, 0] + y[..., None] * q[:, 1])
        return self.mean + (coef * np.exp(1j * phase)).real.sum(axis=-1)


def truth(centre0, offset0, linear0, offset, linear) -> tuple[np.ndarray, np.ndarray]:
    """Where the texture point at ``centre0`` in the frame of ``(offset0, linear0)`` is in the
    frame of ``(offset, linear)``, and the linear part of the map between the two frames:
    ``(o + A A0^-1 (c0 - o0), A A0^-1)``."""
    A0 = np.eye(2) if linear0 is None else np.asarray(linear0, dtype=float)
    A = np.eye(2) if linear is None else np.asarray(linear, dtype=float)
    M = A @ np.linalg.inv(A0)
    c0 = np.asarray(centre0, dtype=float) - np.asarray(offset0, dtype=float)
    return np.asarray(offset, dtype=float) + M @ c0, M


def cover(image: np.ndarray, rect, value: float) -> np.ndarray:
    """``image`` with the pixels of ``rect = (x, y, w, h)`` (rounded, clipped) set to ``value``:
    a flat patch over part of the scene (a copy)."""
    out = np.array(image, dtype=float, copy=True)
    x, y, w, h = (int(round(v)) for v in rect)
    out[max(0, y) : max(0, y + h), max(0, x) : max(0, x + w)] = value
    return out


def quantise(image: np.ndarray) -> np.ndarray:
    """8-bit grey: rounded and clipped to [0, 255]."""
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


@dataclass
class Sequence:
    """Frames and their truth: where the window's centre is (``centres`` (N, 2) [px]) and the
    linear part of the warp from the first frame's window to each frame's (``linears``)."""

    frames: list[np.ndarray]
    centres: np.ndarray
    linears: np.ndarray
    rect: tuple[float, float, float, float]  # the window in the first frame: x, y, w, h [px]

    def __len__(self) -> int:
        return len(self.frames)


def _per_frame(value, n: int) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    return np.broadcast_to(v, (n,)) if v.ndim == 0 else v.reshape(n)


def sequence(
    texture: Texture,
    shape: tuple[int, int],
    rect,
    offsets,
    linears=None,
    *,
    contrast=1.0,  # a of I' = a I + b: a number or one per frame
    brightness=0.0,  # b [grey]: a number or one per frame
    noise_sd: float = 0.0,  # Gaussian noise [grey]
    blur_px: float = 0.0,  # Gaussian blur's standard deviation [px]
    covered=0.0,  # the fraction of the window's width covered from its left edge, per frame
    seed: int = 0,
    eight_bit: bool = True,  # quantise to uint8 (else float64)
) -> Sequence:
    """The frames of ``texture`` moved by ``offsets`` (N, 2) [px] and ``linears`` (N, 2, 2)
    (None: identity), with their truth for the window ``rect = (x, y, w, h)`` of frame 0."""
    offsets = np.asarray(offsets, dtype=float).reshape(-1, 2)
    n = len(offsets)
    A = np.broadcast_to(np.eye(2), (n, 2, 2)) if linears is None else np.asarray(linears)
    x, y, w, h = rect
    c0 = np.array([x + (w - 1) / 2.0, y + (h - 1) / 2.0])
    a, b, cov = _per_frame(contrast, n), _per_frame(brightness, n), _per_frame(covered, n)
    rng = np.random.default_rng(seed)
    frames, centres, lin = [], [], []
    for i in range(n):
        c, M = truth(c0, offsets[0], A[0], offsets[i], A[i])
        img = a[i] * texture.render(shape, offsets[i], A[i], blur_px) + b[i]
        if cov[i] > 0.0:
            img = cover(img, (c[0] - w / 2.0, c[1] - h / 2.0, cov[i] * w, h), texture.mean)
        if noise_sd > 0.0:
            img = img + rng.normal(0.0, noise_sd, shape)
        frames.append(quantise(img) if eight_bit else img)
        centres.append(c)
        lin.append(M)
    return Sequence(frames, np.array(centres), np.array(lin), tuple(rect))


def translating(
    texture: Texture, shape: tuple[int, int], rect, velocity_px, frames: int, **kw
) -> Sequence:
    """The texture translating by ``velocity_px`` (vx, vy) [px/frame] for ``frames`` frames."""
    v = np.asarray(velocity_px, dtype=float).reshape(2)
    return sequence(texture, shape, rect, np.arange(frames)[:, None] * v, None, **kw)
