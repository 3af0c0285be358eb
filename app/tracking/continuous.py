"""Continuous SSD (tutorial VI-B, eqs 62-64): Gauss-Newton on the warp of a window.

**The tutorial's step.** Expanding the window to first order, ``W(x; c + d, t + tau) ~
W(x; c, t) + W_x dx + W_y dy + W_t tau``, makes the SSD (61) quadratic in ``d`` (62, 63), and
its minimum solves the 2 x 2 system (64)

    ``[sum_x g(x) g(x)^T] d = sum_x h(x) g(x)``,  ``g = sqrt(w) [W_x, W_y]^T``,
    ``h = sqrt(w) (W(x; c, t) - W(x; c, t + tau))``.

Two things the printed equations leave implicit, made explicit here: minimising (63) gives
``[sum g g^T] d = -tau sum h g`` with ``h tau = W(t + tau) - W(t)``; with h taken as the
template minus the current window (tau absorbed) it reads as printed. And the masks as printed
sum two differences (``W_x``, ``W_y``) and four values (``W_t``): they give ``2 W_x`` and
``4 W_t``, which would double ``d``; :func:`mask_gradients` divides them by 2, 2 and 4.

**Which derivatives are exact** (tests/test_tracking_ssd.py holds each):

* ``masks`` (the tutorial's 2 x 2 masks, normalised): the derivative at the centre of each
  2 x 2 cell of pixels, and ``W_t`` the mean of the cell. Exact for any quadratic image
  ``a + b x + c y + d x^2 + e x y + f y^2`` at the cell centres. On a wave of ``f`` cycles/px
  along x the gain is ``sinc(f)`` (``sin(pi f) / (pi f)``), times ``cos(pi f)`` from the
  average across the other axis.
* ``central``: ``(W(x + 1) - W(x - 1)) / 2`` at the pixel centres, exact for any quadratic
  image; on a wave its gain is ``sin(2 pi f) / (2 pi f)``.

Both leave the answer of an iterated solve where it was: the iterations stop where the
residual has no component along the gradients, which is where it vanishes for an exact match.

**Gauss-Newton on a warp.** The window's warp maps window coordinates ``x = (u, v)`` (centred,
:func:`app.tracking.window.grid`) to the image: ``c + A x`` (eq 60 with an affine ``A``). The
model ``translation`` estimates ``c`` (A stays the identity); ``affine`` estimates ``c`` and ``A``.
Two ways of iterating, which converge to the same warp (the test shows it):

* ``forward-additive`` (Lucas-Kanade): ``p <- p + dp`` with the gradients of the current
  window, recomputed at every iteration;
* ``inverse-compositional`` (Baker-Matthews): ``W(x; p) <- W(W(x; dp)^-1; p)`` with the
  gradients of the template, so the Jacobian, the normal matrix of (64) and its inverse are
  computed once, when the template is taken. For a translation its first step is exactly the
  tutorial's (64) with ``c+ = c- + d``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from app.core.choice import Choice
from app.tracking.discrete_search import clamped_sample, translated_window
from app.tracking.normalise import (
    TINY,
    Normalise,
    Weighting,
    jacobian,
    weighted_mean,
    weights,
)
from app.tracking.window import grid

__all__ = [
    "Aligner",
    "Gradient",
    "Method",
    "Model",
    "Registration",
    "central_gradients",
    "mask_gradients",
    "mask_mean",
    "solve_64",
    "warped_window",
    "window_inside",
]

_EYE = np.eye(2)
RCOND = 1e-7  # a normal matrix less well conditioned than this (scaled) is singular


class Model(Choice):
    """The warp of the window from the template to the image."""

    TRANSLATION = "translation", "translation (c)"
    AFFINE = "affine", "affine (c, A)"


class Method(Choice):
    """How the Gauss-Newton iterations update the warp."""

    INVERSE_COMPOSITIONAL = "inverse-compositional"
    FORWARD_ADDITIVE = "forward-additive"


class Gradient(Choice):
    """The spatial derivatives W_x, W_y."""

    CENTRAL = "central", "central differences"
    MASKS = "masks", "the tutorial's 2x2 masks"


# --- the derivatives ------------------------------------------------------------------------


def mask_gradients(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``W_x, W_y`` by the tutorial's masks ``[1 -1; 1 -1]`` and ``[1 1; -1 -1]`` (as a
    convolution), divided by 2: the derivatives at the centres of the (h-1, w-1) cells of 2 x 2
    pixels. Exact for quadratic images."""
    dx = W[:, 1:] - W[:, :-1]
    dy = W[1:, :] - W[:-1, :]
    return 0.5 * (dx[:-1] + dx[1:]), 0.5 * (dy[:, :-1] + dy[:, 1:])


def mask_mean(D: np.ndarray) -> np.ndarray:
    """``D * [1 1; 1 1] / 4``: the mean of each 2 x 2 cell (the tutorial's mask for ``W_t``,
    divided by 4), on the cell centres."""
    return 0.25 * (D[:-1, :-1] + D[:-1, 1:] + D[1:, :-1] + D[1:, 1:])


def central_gradients(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``W_x, W_y`` by central differences on the interior (h-2, w-2) pixels. Exact for
    quadratic images."""
    return 0.5 * (W[1:-1, 2:] - W[1:-1, :-2]), 0.5 * (W[2:, 1:-1] - W[:-2, 1:-1])


def solve_64(
    reference: np.ndarray,
    current: np.ndarray,
    weight: np.ndarray | None = None,
    gradient: Gradient = Gradient.MASKS,
) -> np.ndarray | None:
    """One step of eq (64) between two windows acquired at the same ``c`` (the reference at
    t, the current one at t + tau): the displacement ``d`` (dx, dy) [px] that moves the window
    onto the reference's pattern (``c+ = c- + d``), with the spatial derivatives of the
    reference; None if ``sum g g^T`` is singular. ``weight``: w(x) on the residual's points
    (the cells for ``masks``, the interior for ``central``)."""
    R, C = np.asarray(reference, dtype=float), np.asarray(current, dtype=float)
    if gradient == Gradient.MASKS:
        gx, gy = mask_gradients(R)
        h = mask_mean(R - C)
    else:
        gx, gy = central_gradients(R)
        h = (R - C)[1:-1, 1:-1]
    if weight is not None:
        s = np.sqrt(weight)
        gx, gy, h = gx * s, gy * s, h * s
    G = np.array([[np.sum(gx * gx), np.sum(gx * gy)], [np.sum(gx * gy), np.sum(gy * gy)]])
    b = np.array([np.sum(h * gx), np.sum(h * gy)])
    if _rcond(G) < RCOND:
        return None
    return np.linalg.solve(G, b)


def _rcond(H: np.ndarray) -> float:
    """Reciprocal condition number (smallest over largest eigenvalue) of a symmetric H."""
    ev = np.linalg.eigvalsh(H)
    return float(ev[0] / ev[-1]) if ev[-1] > TINY else 0.0


# --- windows --------------------------------------------------------------------------------


def warped_window(
    image: np.ndarray,
    centre,
    linear: np.ndarray | None,
    shape: tuple[int, int],
    clamp: bool = False,
) -> np.ndarray | None:
    """``W(x) = I(c + A x)`` (eq 60), bilinear, ``(h, w)``; None if a sample falls outside the
    image, unless ``clamp`` (such samples take the nearest border pixel). A translation
    (``linear`` None) takes :func:`translated_window`'s slices; otherwise only the region the
    window covers is converted and sampled."""
    if linear is None:
        return translated_window(image, centre, shape, clamp)
    u, v = _grid(*shape)
    x = centre[0] + linear[0, 0] * u + linear[0, 1] * v
    y = centre[1] + linear[1, 0] * u + linear[1, 1] * v
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        return None
    if not clamp and not _inside(image.shape, x, y):
        return None
    return clamped_sample(image, x, y)


@functools.lru_cache(maxsize=16)
def _grid(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`grid`, kept (read-only) for the shapes in use."""
    u, v = grid(h, w)
    u.flags.writeable = v.flags.writeable = False
    return u, v


def _inside(shape, x, y) -> bool:
    H, W = shape
    return bool(x.min() >= 0.0 and y.min() >= 0.0 and x.max() <= W - 1 and y.max() <= H - 1)


INSIDE_PX = 0.5  # [px] a window's pixel centres may reach this far past the outer pixels'


def window_inside(image_shape, centre, linear, shape, margin_px: float = INSIDE_PX) -> bool:
    """Whether every pixel centre of the window ``c + A x`` of ``shape`` lies on the image:
    within ``margin_px`` of its outer pixels' centres (half a pixel: the image's edge; the
    samples there repeat the border pixels)."""
    h, w = shape
    hu, hv = (w - 1) / 2.0, (h - 1) / 2.0
    A = np.eye(2) if linear is None else np.asarray(linear, dtype=float)
    corners = np.asarray(centre, float) + np.array([[-hu, -hv], [hu, -hv], [hu, hv],
                                                    [-hu, hv]]) @ A.T  # fmt: skip
    if not np.all(np.isfinite(corners)):
        return False
    H, W = image_shape
    x, y = corners[:, 0], corners[:, 1]
    m = margin_px
    return bool(x.min() >= -m and y.min() >= -m and x.max() <= W - 1 + m and
                y.max() <= H - 1 + m)  # fmt: skip


# --- Gauss-Newton ---------------------------------------------------------------------------


@dataclass
class Registration:
    """The outcome of Gauss-Newton at one level (coordinates of the image given)."""

    ok: bool
    reason: str
    centre: np.ndarray  # (2,) [px]
    linear: np.ndarray  # (2, 2)
    iterations: int
    converged: bool  # the last update moved the window less than the tolerance
    residual: float  # RMS of the normalised residual / the normalised template's sd [1]
    window: np.ndarray | None  # the last window acquired (h, w), raw grey values
    beyond_range: bool = False  # lost because the warp moved more than range_px


def _warp_jacobian(gx: np.ndarray, gy: np.ndarray, u: np.ndarray, v: np.ndarray, model: Model):
    """``grad W . dW/dp`` (n, k): for a translation ``[W_x, W_y]``; affine
    ``[W_x, W_y, u W_x, v W_x, u W_y, v W_y]`` (p = c, a11, a12, a21, a22)."""
    gx, gy = gx.ravel(), gy.ravel()
    if model == Model.TRANSLATION:
        return np.column_stack([gx, gy])
    u, v = u.ravel(), v.ravel()
    return np.column_stack([gx, gy, u * gx, v * gx, u * gy, v * gy])


class Aligner:
    """A template and the Gauss-Newton iterations that align it with a new image (one level).

    The template is the window of ``shape = (h, w)`` at ``centre`` with linear part ``linear``
    in ``image`` (eq 60). :meth:`register` moves a warp ``(c, A)`` until the window it
    acquires matches the template (eqs 61-64) as ``normalise`` says. With
    ``inverse-compositional`` the Jacobian, the normal matrix of (64) and its inverse are made
    here, once; ``forward-additive`` makes them at every iteration from the current window.
    """

    def __init__(
        self,
        image: np.ndarray,
        centre,
        shape: tuple[int, int],
        linear: np.ndarray | None = None,
        *,
        model: Model = Model.TRANSLATION,
        method: Method = Method.INVERSE_COMPOSITIONAL,
        gradient: Gradient = Gradient.CENTRAL,
        normalise: Normalise = Normalise.NONE,
        weighting: Weighting = Weighting.UNIFORM,
        clamp: bool = False,
    ):
        self.shape = (int(shape[0]), int(shape[1]))
        self.clamp = clamp  # a coarse level: the window may stick out (clamped samples)
        self.model, self.method = Model(model), Method(method)
        self.gradient, self.normalise = Gradient(gradient), Normalise(normalise)
        h, w = self.shape
        if h < 3 or w < 3:
            raise ValueError(f"a window needs at least 3 x 3 pixels, got {h} x {w}")
        A0 = np.eye(2) if linear is None else np.asarray(linear, dtype=float)
        central = self.gradient == Gradient.CENTRAL
        # the template; with central differences, one more pixel all round (for its gradient)
        big = (h + 2, w + 2) if central else (h, w)
        c0 = np.asarray(centre, float)
        lin = None if linear is None else A0
        if clamp or window_inside(image.shape, c0, lin, (h, w), 0.0):
            T = np.asarray(warped_window(image, c0, lin, big, clamp=True), dtype=np.float64)
        else:
            raise ValueError(
                f"the {w}x{h} window at ({centre[0]:.1f}, {centre[1]:.1f}) is not inside the "
                f"{image.shape[1]}x{image.shape[0]} image"
            )
        u, v = grid(h, w)
        if central:
            gx, gy = central_gradients(T)
            T = T[1:-1, 1:-1]
            pu, pv = u, v  # the residual's points: the pixels
        else:
            gx, gy = mask_gradients(T)
            pu, pv = u[:-1, :-1] + 0.5, v[:-1, :-1] + 0.5  # the cells' centres
        self.template = T  # (h, w) raw grey values
        self.points_shape = gx.shape
        self._pu, self._pv = pu, pv
        self.weight = weights(self.points_shape, weighting)
        self._wflat = None if self.weight is None else self.weight.ravel()
        self.template_n = self._normalised(T)
        self.template_pts = self._points(self.template_n)
        self.scale = self._residual_scale()
        self.condition = 1.0
        if self.method == Method.INVERSE_COMPOSITIONAL:
            J = _warp_jacobian(gx, gy, pu, pv, self.model)
            J = jacobian(J, self._points(T).ravel(), self.normalise, self._wflat)
            self.condition, self._G = self._solver(J)
        self._half = math.hypot(h - 1, w - 1) / 2.0  # [px] centre to corner

    # -- pieces ------------------------------------------------------------------------------
    def _normalised(self, W: np.ndarray) -> np.ndarray:
        """The window normalised as the settings say (statistics over its pixels)."""
        k = self.normalise
        if k == Normalise.NONE:
            return W
        wgt = self._pixel_weight()
        d = W - weighted_mean(W, wgt)
        if k == Normalise.MEAN:
            return d
        sd = math.sqrt(weighted_mean(d * d, wgt))
        return d / sd if sd > TINY else np.zeros_like(d)

    def _pixel_weight(self):
        if self.weight is None or self.gradient == Gradient.CENTRAL:
            return self.weight
        return None  # cell weights do not fit the pixel grid: plain statistics there

    def _points(self, Wn: np.ndarray) -> np.ndarray:
        """A window's values at the residual's points (the cells' means for the masks)."""
        return Wn if self.gradient == Gradient.CENTRAL else mask_mean(Wn)

    def _residual_scale(self) -> float:
        if self.normalise == Normalise.ZNCC:
            return 1.0
        d = self.template - weighted_mean(self.template, self._pixel_weight())
        return max(math.sqrt(weighted_mean(d * d, self._pixel_weight())), TINY)

    def _solver(self, J: np.ndarray) -> tuple[float, np.ndarray | None]:
        """``(rcond, (J^T w J)^-1 J^T w)``; None if the normal matrix of (64) is singular."""
        JW = J.T if self._wflat is None else J.T * self._wflat
        H = JW @ J
        s = np.ones(len(H))
        s[2:] = self._half_size()  # compare the affine columns in pixels at the window's edge
        rc = _rcond(H / np.outer(s, s))
        if rc < RCOND:
            return rc, None
        return rc, np.linalg.solve(H, JW)

    def _half_size(self) -> float:
        return max(self.shape) / 2.0

    def _acquire(self, image, c, A, border: bool, clamp: bool = True):
        """The window at (c, A) (with a 1 px border for central differences), clamped at
        the image's edges: on the way, a window may stick out (only the answer may not)."""
        h, w = self.shape
        shape = (h + 2, w + 2) if border else (h, w)
        lin = None if self.model == Model.TRANSLATION else A
        return warped_window(image, c, lin, shape, clamp=clamp)

    # -- the iterations ----------------------------------------------------------------------
    def register(
        self,
        image: np.ndarray,
        centre,
        linear: np.ndarray | None = None,
        iterations: int = 20,
        tolerance_px: float = 0.01,
        range_px: float = math.inf,
    ) -> Registration:
        """Gauss-Newton from the warp ``(centre, linear)`` in ``image``: at most
        ``iterations`` updates, until one moves the window (its farthest pixel) by less than
        ``tolerance_px``. Lost (``ok`` False) if the window leaves the image, the normal
        matrix is singular, or the warp moves more than ``range_px`` from where it started."""
        fa = self.method == Method.FORWARD_ADDITIVE
        if not fa and self.model == Model.TRANSLATION and self._G is not None:
            return self._translation_ic(image, centre, iterations, tolerance_px, range_px)
        c = np.array(centre, dtype=float).reshape(2)
        A = np.eye(2) if linear is None or self.model == Model.TRANSLATION else np.array(
            linear, dtype=float
        )  # fmt: skip
        c_start = c.copy()
        border = fa and self.gradient == Gradient.CENTRAL
        G = None if fa else self._G
        if not fa and G is None:
            why = f"the template's normal matrix (64) is singular (rcond {self.condition:.1e})"
            return self._lost(c, A, 0, why + ": too little texture", None)
        step, it, win = math.inf, 0, None
        affine = self.model == Model.AFFINE
        while it < iterations:
            win = self._acquire(image, c, A, border)
            if win is None:
                return self._lost(c, A, it, "the iterations diverged", None)
            it += 1
            if fa:
                G, r = self._forward_step(win, A)
                if G is None:
                    return self._lost(c, A, it, "the normal matrix (64) is singular: too "
                                      "little texture in the window", win)  # fmt: skip
                dp = G @ r
                c = c + dp[:2]
                if affine:
                    A = A + dp[2:].reshape(2, 2)
            else:
                r = self._points(self._normalised(win)) - self.template_pts
                dp = G @ r.ravel()
                if affine:
                    # W(x; p) <- W(W(x; dp)^-1; p): A <- A (I + dA)^-1, c <- c - A dc
                    A = A @ np.linalg.inv(np.eye(2) + dp[2:].reshape(2, 2))
                    c = c - A @ dp[:2]
                else:
                    c = c - dp
            step = math.hypot(dp[0], dp[1])
            if affine:
                step += self._half * float(np.abs(dp[2:]).max())
            if not np.isfinite(step):
                return self._lost(c_start, A, it, "the iterations diverged", win)
            if math.hypot(*(c - c_start)) > range_px:
                lost = self._lost(
                    c, A, it, f"the window moved {math.hypot(*(c - c_start)):.1f} px, beyond "
                    f"its range of {range_px:g} px", win)  # fmt: skip
                lost.beyond_range = True
                return lost
            if step < tolerance_px:
                break
        lin = None if self.model == Model.TRANSLATION else A
        if not self.clamp and not window_inside(image.shape, c, lin, self.shape):
            return self._lost(c, A, it, "the window left the image", win)
        final = self._acquire(image, c, A, False)
        if final is None:
            return self._lost(c, A, it, "the iterations diverged", win)
        res = self.residual_of(final)
        return Registration(True, "", c, A, it, step < tolerance_px, res, final)

    def _translation_ic(self, image, centre, iterations: int, tolerance_px: float, range_px):
        """:meth:`register` for a translation by inverse composition: per iteration one
        window, one difference and one (2, n) x (n,) product (the rest was made once)."""
        cx0, cy0 = float(centre[0]), float(centre[1])
        cx, cy = cx0, cy0
        G, T, shape = self._G, self.template_pts, self.shape
        plain = self.normalise == Normalise.NONE and self.gradient == Gradient.CENTRAL
        step, it, win, r = math.inf, 0, None, None
        while it < iterations:
            win = translated_window(image, (cx, cy), shape)
            if win is None:  # sticking out on the way: the image's border pixels repeated
                win = translated_window(image, (cx, cy), shape, clamp=True)
                if win is None:
                    return self._lost(np.array([cx, cy]), np.eye(2), it, "the iterations "
                                      "diverged", None)  # fmt: skip
            it += 1
            r = (win - T) if plain else (self._points(self._normalised(win)) - T)
            dx, dy = (G @ r.ravel()).tolist()
            cx, cy = cx - dx, cy - dy
            step = math.hypot(dx, dy)
            moved = math.hypot(cx - cx0, cy - cy0)
            if not moved <= range_px:
                why = (f"the window moved {moved:.1f} px, beyond its range of {range_px:g} px"
                       if math.isfinite(moved) else "the iterations diverged")  # fmt: skip
                lost = self._lost(np.array([cx, cy]), np.eye(2), it, why, win)
                lost.beyond_range = math.isfinite(moved)
                return lost
            if step < tolerance_px:
                break
        H, W = image.shape
        hu, hv, m = (shape[1] - 1) / 2.0, (shape[0] - 1) / 2.0, INSIDE_PX
        if not self.clamp and not (-m <= cx - hu and cx + hu <= W - 1 + m and -m <= cy - hv
                                   and cy + hv <= H - 1 + m):  # fmt: skip
            return self._lost(np.array([cx, cy]), np.eye(2), it, "the window left the image",
                              win)  # fmt: skip
        # the residual of the last window: the update after it moved less than the tolerance
        res = self._rms(r) / self.scale
        return Registration(True, "", np.array([cx, cy]), _EYE.copy(), it, step < tolerance_px,
                            res, win)  # fmt: skip

    def _forward_step(self, win: np.ndarray, A: np.ndarray):
        """FA: ``((J^T w J)^-1 J^T w, r)`` with J from the current window's gradients
        (in image coordinates) and r = template - window (both normalised)."""
        if self.gradient == Gradient.CENTRAL:
            gx, gy = central_gradients(win)
            win = win[1:-1, 1:-1]
        else:
            gx, gy = mask_gradients(win)
        if self.model == Model.AFFINE:  # window-coordinate gradients to image ones: g A^-1
            Ai = np.linalg.inv(A)
            gx, gy = gx * Ai[0, 0] + gy * Ai[1, 0], gx * Ai[0, 1] + gy * Ai[1, 1]
        J = _warp_jacobian(gx, gy, self._pu, self._pv, self.model)
        J = jacobian(J, self._points(win).ravel(), self.normalise, self._wflat)
        _, G = self._solver(J)
        return G, (self.template_pts - self._points(self._normalised(win))).ravel()

    def residual_of(self, window: np.ndarray) -> float:
        """The residual of a window (h, w) against the template: the RMS over the residual's
        points of (normalised window - normalised template), weighted by w(x), divided by the
        normalised template's standard deviation (1 for zncc): 0 is a perfect match."""
        r = self._points(self._normalised(window)) - self.template_pts
        return self._rms(r) / self.scale

    def _rms(self, r: np.ndarray) -> float:
        f = r.ravel()
        if self._wflat is None:
            return math.sqrt(float(f @ f) / f.size)
        return math.sqrt(float((f * self._wflat) @ f) / float(self._wflat.sum()))

    def light_bias(self, contrast: float, brightness: float) -> np.ndarray | None:
        """The first-order error of the warp (dp: dc, and dA for affine) that a light change
        ``I' = a I + b`` causes at the truth: the first inverse-compositional step from the
        truth, ``-(J^T w J)^-1 J^T w (N(a T + b) - N(T))``. Without normalisation and for a
        translation it is ``-[sum g g^T]^-1 sum g ((a - 1) T + b)`` (to first order; divided
        by a exactly), which is not 0 unless the window's gradients sum to 0; mean removal
        leaves the ``(a - 1) T`` part, ZNCC nothing. None if the normal matrix is singular or
        the method is forward-additive."""
        if self.method != Method.INVERSE_COMPOSITIONAL or self._G is None:
            return None
        lit = contrast * self.template + brightness
        r = self._points(self._normalised(lit)) - self.template_pts
        return -(self._G @ r.ravel())

    def residual_image(self, window: np.ndarray) -> np.ndarray:
        """(normalised window - normalised template) at the pixels, in template sds."""
        return (self._normalised(window) - self.template_n) / self.scale

    def _lost(self, c, A, it: int, reason: str, win) -> Registration:
        return Registration(False, reason, c, A, it, False, math.inf, win)
