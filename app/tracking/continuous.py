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

**Robust weights** (``robust = huber | tukey``; issue 13, "a patch partly covered"): an
M-estimator, ``min sum rho(r_i / s)``, by iteratively reweighted least squares inside the
Gauss-Newton of (64) (:meth:`Aligner._register_robust`). At every iteration, from the residual
``r`` of the window acquired there:

* the scale ``s = 1.4826 median |r_i|`` (the median absolute residual, as the sd of Gaussian
  noise), **re-estimated at every iteration**, not fixed after the first: the first residual
  holds the misalignment the iterations are there to remove (a pixel of motion times the
  gradients, as large as an occluder's residuals), so a scale fixed there stays inflated and
  lets the occluder in (tests/test_tracking_ssd.py measures it: 0.05 to 0.23 px off, and lost
  at 1.8 px a frame, where re-estimated it is within 0.03 px); re-estimated, it falls with
  the misalignment to the noise of the inliers. Its breakdown point is 50 %: past half the
  window covered the median is an occluder's, nothing is rejected, and the window is lost by
  its residual; and at most about half the points can be rejected. Floored at
  ``SCALE_FLOOR`` of the template's sd (exactly aligned 8-bit windows have many residuals of
  exactly 0);
* the weights ``w_i = psi(r_i / s) / (r_i / s)`` (:func:`robust_weights`; Huber k = 1.345,
  Tukey c = 4.685: 95 % efficiency on Gaussian noise), times w(x) of (61) if any;
* the step ``dp = (J^T W J)^-1 J^T W r``. With inverse composition J is the template's and only
  W changes: J is stored, ``J^T W J`` made again at every iteration (for a translation three
  dot products of length n and a 2 x 2 solve). Forward addition takes J from the window,
  whose gradients at an occluder's edge are the edge's: a pixel's step weight is the smallest
  of its and its 4 neighbours' (central differences read them).

With ``normalise = mean | zncc`` the residual is ``r = (W - b) / a - T``: the window brought to
the template's light ``W = a T + b``, which is fitted robustly at every iteration
(:func:`robust_light`: least median of squares for a within +-20 % of the last fit's, then
least squares over the band of points it holds; b alone for ``mean``). Fitted by least
squares over a set S of points, ``sum_S r^2 = n var_S(T) (1 - rho_S^2) / rho_S^2``:
minimising it maximises the correlation over S, so this is **ZNCC over the inliers** (mean
removal over them for ``mean``). The statistics are not the whole window's (an occluder
moves its mean and sd: a third of it at 40 grey standardises every inlier wrongly by tenths of
an sd), nor those of the last weights (the occluder's points still partly weighted inflate
the window's sd, which scales every inlier's residual, which inflates s, which lets more of
them in, until the fit is lost: measured). The step's J has the light's directions (1, T)
projected out, so the light's error cannot move the warp, only the weights.

The fit reports the RMS residual over the **inliers** (points whose weight is above
``INLIER_WEIGHT`` = 0.5), in the template's sds, and the **fraction rejected** (the others).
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
    "Robust",
    "robust_light",
    "robust_scale",
    "robust_weights",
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


class Robust(Choice):
    """The M-estimator of the continuous fit: least squares, or reweighted least squares."""

    NONE = "none", "none (least squares)"
    HUBER = "huber", "Huber (k = 1.345 s)"
    TUKEY = "tukey", "Tukey's biweight (c = 4.685 s)"


HUBER_K = 1.345  # Huber's threshold [s]: 95 % efficiency on Gaussian noise
TUKEY_C = 4.685  # Tukey's biweight cut-off [s]: 95 % efficiency on Gaussian noise
MAD_TO_SD = 1.4826  # the median absolute value of a Gaussian times this is its sd
INLIER_WEIGHT = 0.5  # a point whose robust weight is above this is an inlier
SCALE_FLOOR = 0.01  # the robust scale s is at least this fraction of the template's sd [1]
NORMALISE_PASSES = 10  # robust, normalised: passes at most over statistics and weights
SETTLED = 0.01  # robust: weights that changed less than this in a pass have settled


def robust_weights(u: np.ndarray, kind: Robust) -> np.ndarray:
    """The IRLS weights ``w = psi(u) / u`` of standardised residuals ``u = r / s``: Huber
    ``min(1, k / |u|)`` (never 0: outliers are down-weighted, not removed); Tukey's biweight
    ``(1 - (u / c)^2)^2`` for ``|u| < c``, else 0 (rejected); ones for ``none``."""
    a = np.abs(np.asarray(u, dtype=float))
    if kind == Robust.HUBER:
        return np.minimum(1.0, HUBER_K / np.maximum(a, TINY))
    if kind == Robust.TUKEY:
        t = np.minimum(a / TUKEY_C, 1.0)
        return (1.0 - t * t) ** 2
    return np.ones_like(a)


LIGHT_POINTS = 1024  # robust_light's even subsample of the window's points, at most
LIGHT_CONTRASTS = np.exp(np.linspace(math.log(0.2), math.log(5.0), 49))  # a tried (7 % apart)
LIGHT_COARSE_POINTS = 256  # ... of which the whole range of a is tried on at most these
LIGHT_NEAR = np.exp(np.linspace(-0.2, 0.2, 13))  # about the last a: +-20 %, 3.3 % apart
LIGHT_BAND = 2.5  # robust_light's least squares over |W - a T - b| within this many s


def robust_light(
    template: np.ndarray, window: np.ndarray, contrast: bool, near: float | None = None
) -> tuple[float, float]:
    """``(a, b)`` of ``window ~ a template + b`` (both (n,), grey), robust to up to half the
    points being outliers: least median of squares, then one least-squares step. With
    ``contrast``, the ``a`` within +-20 % of ``near`` (3.3 % apart) whose band
    ``|W - a T - b|`` holding half the points is the narrowest, ``b = median(W - a T)``; no
    ``near``: first the best of ``LIGHT_CONTRASTS`` (0.2 to 5, 7 % apart) on at most
    ``LIGHT_COARSE_POINTS`` points. Without ``contrast``, ``a = 1``, ``b = median(W - T)``.
    Then ``(a, b)`` by least squares over the points within ``LIGHT_BAND`` s of that line (s
    = 1.4826 x the band's half-width), once (not iterated: nothing feeds back). On an even
    subsample of at most ``LIGHT_POINTS`` points."""
    t, w = np.asarray(template, dtype=float).ravel(), np.asarray(window, dtype=float).ravel()
    stride = max(1, -(-t.size // LIGHT_POINTS))
    t, w = t[::stride], w[::stride]
    if contrast:
        if near is None:  # the whole range on a quarter of the points, then near its best
            coarse = max(1, -(-t.size // LIGHT_COARSE_POINTS))
            return robust_light(t, w, True, _lmeds_contrast(t[::coarse], w[::coarse],
                                                            LIGHT_CONTRASTS))  # fmt: skip
        grid = near * LIGHT_NEAR
        D = w[None, :] - grid[:, None] * t[None, :]
        b_all = _lower_median(D)
        spread = _lower_median(np.abs(D - b_all[:, None]))
        best = int(np.argmin(spread))
        a, b, half = float(grid[best]), float(b_all[best]), float(spread[best])
    else:
        d = w - t
        a, b = 1.0, float(_lower_median(d))
        half = float(_lower_median(np.abs(d - b)))
    band = np.abs(w - a * t - b) <= LIGHT_BAND * MAD_TO_SD * half
    if int(band.sum()) >= 3:
        tb, wb = t[band], w[band]
        if contrast:
            tc = tb - tb.mean()
            v = float(tc @ tc)
            if v > TINY:
                a_ls = float(tc @ (wb - wb.mean())) / v
                if a_ls > TINY:
                    a = a_ls
        b = float(wb.mean() - a * tb.mean())
    return a, b


def _lmeds_contrast(t: np.ndarray, w: np.ndarray, grid: np.ndarray) -> float:
    """The a of ``grid`` whose band ``|w - a t - median(w - a t)|`` holding half the points
    is the narrowest (least median of squares)."""
    D = w[None, :] - grid[:, None] * t[None, :]
    spread = _lower_median(np.abs(D - _lower_median(D)[:, None]))
    return float(grid[int(np.argmin(spread))])


def _lower_median(x: np.ndarray) -> np.ndarray:
    """The lower median along the last axis (the middle value, by partition: a few times
    faster than np.median's mean of two; the same for a robust estimate)."""
    m = (x.shape[-1] - 1) // 2
    return np.partition(x, m, axis=-1)[..., m]


def robust_scale(r: np.ndarray, floor: float = 0.0) -> float:
    """``s = 1.4826 median |r|``: the scale of residuals whose inliers are Gaussian about 0
    (breakdown point 50 %), at least ``floor``."""
    return max(MAD_TO_SD * float(_lower_median(np.abs(np.ravel(r)))), floor)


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
    # (robust: over the inliers only)
    window: np.ndarray | None  # the last window acquired (h, w), raw grey values
    beyond_range: bool = False  # lost because the warp moved more than range_px
    rejected: float = 0.0  # robust: the fraction of the residual's points rejected [1]
    weights: np.ndarray | None = None  # robust: the weights at the residual's points
    scale: float = math.nan  # robust: the scale s of the residuals [template grey]


def _warp_jacobian(gx: np.ndarray, gy: np.ndarray, u: np.ndarray, v: np.ndarray, model: Model):
    """``grad W . dW/dp`` (n, k): for a translation ``[W_x, W_y]``; affine
    ``[W_x, W_y, u W_x, v W_x, u W_y, v W_y]`` (p = c, a11, a12, a21, a22)."""
    gx, gy = gx.ravel(), gy.ravel()
    if model == Model.TRANSLATION:
        return np.column_stack([gx, gy])
    u, v = u.ravel(), v.ravel()
    return np.column_stack([gx, gy, u * gx, v * gx, u * gy, v * gy])


def _stencil_min(w: np.ndarray) -> np.ndarray:
    """Each pixel's weight and its 4 neighbours' (those inside), the smallest: the central
    difference at a pixel reads its neighbours, so a rejected neighbour (an occluder's edge)
    makes the pixel's gradient, though not its value, an outlier's."""
    out = w.copy()
    np.minimum(out[1:], w[:-1], out=out[1:])
    np.minimum(out[:-1], w[1:], out=out[:-1])
    np.minimum(out[:, 1:], w[:, :-1], out=out[:, 1:])
    np.minimum(out[:, :-1], w[:, 1:], out=out[:, :-1])
    return out


class Aligner:
    """A template and the Gauss-Newton iterations that align it with a new image (one level).

    The template is the window of ``shape = (h, w)`` at ``centre`` with linear part ``linear``
    in ``image`` (eq 60). :meth:`register` moves a warp ``(c, A)`` until the window it
    acquires matches the template (eqs 61-64) as ``normalise`` says. With
    ``inverse-compositional`` the Jacobian, the normal matrix of (64) and its inverse are made
    here, once; ``forward-additive`` makes them at every iteration from the current window.
    With ``robust`` (Huber, Tukey) the fit is reweighted at every iteration (see the module's
    docstring): the inverse-compositional Jacobian is still made once, the normal matrix
    ``J^T W J`` at every iteration.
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
        robust: Robust = Robust.NONE,
    ):
        self.robust = Robust(robust)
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
        d = T - weighted_mean(T, self._pixel_weight())
        # [grey] the template's sd: the unit of a robust residual (in the template's grey)
        self._grey_sd = max(math.sqrt(weighted_mean(d * d, self._pixel_weight())), TINY)
        self.condition = 1.0
        self._template_raw = self._points(T).ravel()  # at the residual's points, not normalised
        if self.method == Method.INVERSE_COMPOSITIONAL:
            J = _warp_jacobian(gx, gy, pu, pv, self.model)
            if self.robust != Robust.NONE:
                self._J_raw = J  # (n, k): the light projected out with each iteration's W
            J = jacobian(J, self._template_raw, self.normalise, self._wflat)
            self.condition, self._G = self._solver(J)
        self._half = math.hypot(h - 1, w - 1) / 2.0  # [px] centre to corner
        # robust, normalised: the contrast a of the last registration's light, near which the
        # next one's search starts (the template's own light at first: 1)
        self.light_contrast = 1.0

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
        if self.robust != Robust.NONE:
            return self._register_robust(image, centre, linear, iterations, tolerance_px,
                                         range_px)  # fmt: skip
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
            else:
                r = self._points(self._normalised(win)) - self.template_pts
                dp = G @ r.ravel()
            c, A, step = self._updated(c, A, dp, fa)
            stop = self._stopped(c, c_start, A, it, step, range_px, win)
            if stop is not None:
                return stop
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

    def _updated(self, c, A, dp, forward: bool):
        """The warp after the step ``dp`` and how far it moved the window's farthest pixel
        [px]: forward-additive ``p <- p + dp``, or inverse-compositional
        ``W(x; p) <- W(W(x; dp)^-1; p)``: ``A <- A (I + dA)^-1``, ``c <- c - A dc``."""
        affine = self.model == Model.AFFINE
        if forward:
            c = c + dp[:2]
            if affine:
                A = A + dp[2:].reshape(2, 2)
        elif affine:
            A = A @ np.linalg.inv(np.eye(2) + dp[2:].reshape(2, 2))
            c = c - A @ dp[:2]
        else:
            c = c - dp
        step = math.hypot(dp[0], dp[1])
        if affine:
            step += self._half * float(np.abs(dp[2:]).max())
        return c, A, step

    def _stopped(self, c, c_start, A, it: int, step: float, range_px: float, win):
        """The lost registration when the iterations diverged or carried the window beyond
        ``range_px`` from its start; None while they may go on."""
        if not np.isfinite(step):
            return self._lost(c_start, A, it, "the iterations diverged", win)
        moved = math.hypot(*(c - c_start))
        if moved > range_px:
            lost = self._lost(c, A, it, f"the window moved {moved:.1f} px, beyond its range "
                              f"of {range_px:g} px", win)  # fmt: skip
            lost.beyond_range = True
            return lost
        return None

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

    # -- robust: iteratively reweighted least squares ----------------------------------------
    def _reweight(self, points: np.ndarray, previous: float | None):
        """The residual of a window's values ``points`` (n,) at the residual's points, its
        scale and weights: ``(r, s, rw, total, a)``; rw the robust weights, total = rw w(x)
        (the step's), a the light's contrast (1 without it). A str (why) if the light cannot
        be fitted or every point is rejected.

        Without normalisation ``r = W - T``. With it, ``r = (W - b) / a - T``: the window
        brought to the template's light, in the template's grey, the light ``W = a T + b``
        fitted robustly (:func:`robust_light`; b alone for ``mean``) with a within +-20 % of
        ``previous``, the last iteration's (or registration's) a. Not over the whole range
        of a: least median of squares finds the densest half of the points, and before the
        window is aligned a flat occluder of 40 % (with a few inliers of its grey) can be
        denser than the inliers (spread by the misalignment): its line, a ~ 0, must not be a
        candidate; the light changes little from one image (or iteration) to the next.
        Over a set S of points, with the light fitted by least squares,
        ``sum r^2 = n var_S(T) (1 - rho^2) / rho^2``, so minimising it maximises the
        correlation over S: ZNCC over the inliers (mean removal over them for ``mean``).
        The light is fitted afresh at every iteration, robustly, and not from the last
        weights nor by standardising each window over them: an occluder's points that are
        still partly weighted inflate the window's sd (and pull a fitted slope), which
        scales every inlier's residual, which inflates s, which lets more of them in, until
        the fit is lost. An error of the light of the form ``alpha T + beta`` cannot move
        the step, whose J has the light's directions projected out
        (:meth:`_project_light`); it matters only to the weights."""
        k, T = self.normalise, self._template_raw
        a = 1.0
        if k == Normalise.NONE:
            r = points - T
        else:
            a, b = robust_light(T, points, k == Normalise.ZNCC, previous)
            r = (points - b) / a - T
        s = robust_scale(r, SCALE_FLOOR * self._grey_sd)
        rw = robust_weights(r / s, self.robust)
        total = rw if self._wflat is None else rw * self._wflat
        if not float(total.sum()) > TINY:
            return "every pixel of the window was rejected"
        return r, s, rw, total, a

    def _project_light(self, J: np.ndarray, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        """J (n, k) less its parts along the light's directions at the values x (n,),
        weighted by w: the constant (b), and for ``zncc`` x's deviation from its mean (a);
        the Gauss-Newton step of the warp with the light fitted (variable projection)."""
        if self.normalise == Normalise.NONE:
            return J
        sw = float(w.sum())
        J = J - (w @ J) / sw
        if self.normalise == Normalise.ZNCC:
            xc = x - float(w @ x) / sw
            v = float((w * xc) @ xc)
            if v > TINY:
                J = J - np.outer(xc, (w * xc) @ J / v)
        return J

    def _weighted_step(self, J: np.ndarray, total: np.ndarray, r: np.ndarray):
        """``(J^T W J)^-1 J^T W r`` (W the total weights), or None if the weighted normal
        matrix is singular (scaled as :meth:`_solver`)."""
        JW = J.T * total
        H = JW @ J
        if len(H) == 2:  # a translation: the 2 x 2 in closed form
            h11, h12, h22 = float(H[0, 0]), float(H[0, 1]), float(H[1, 1])
            half = 0.5 * (h11 + h22)
            root = math.hypot(0.5 * (h11 - h22), h12)
            det = h11 * h22 - h12 * h12
            if not (half - root) > RCOND * (half + root) or not det > 0.0:
                return None
            b1, b2 = (JW @ r).tolist()
            return np.array([(h22 * b1 - h12 * b2) / det, (h11 * b2 - h12 * b1) / det])
        sc = np.ones(len(H))
        sc[2:] = self._half_size()
        if _rcond(H / np.outer(sc, sc)) < RCOND:
            return None
        return np.linalg.solve(H, JW @ r)

    def _robust_figures(self, r: np.ndarray, rw: np.ndarray) -> tuple[float, float]:
        """``(residual, rejected)``: the RMS of r over the inliers (weight above
        INLIER_WEIGHT; weighted by w(x) if any) / the template's sd, and the fraction of the
        points that are not inliers."""
        inlier = rw > INLIER_WEIGHT
        n_in = int(inlier.sum())
        rejected = 1.0 - n_in / rw.size
        if n_in == 0:
            return math.inf, rejected
        f = r[inlier]
        if self._wflat is None:
            rms = math.sqrt(float(f @ f) / n_in)
        else:
            wi = self._wflat[inlier]
            rms = math.sqrt(float((f * wi) @ f) / float(wi.sum()))
        return rms / self._grey_sd, rejected

    def robust_residual(self, window: np.ndarray) -> tuple[float, float, np.ndarray | None]:
        """``(residual, rejected, robust weights (points_shape))`` of a window (h, w) against
        the template, its scale and weights from its own residual (:meth:`_reweight`): the
        RMS over the inliers / the template's sd, and the fraction rejected. ``(inf, 1.0,
        None)`` if every point is rejected."""
        fit = self._reweight(self._points(np.asarray(window, dtype=float)).ravel(),
                             self.light_contrast)  # fmt: skip
        if isinstance(fit, str):
            return math.inf, 1.0, None
        r, _, rw, _, _ = fit
        res, rejected = self._robust_figures(r, rw)
        return res, rejected, rw.reshape(self.points_shape)

    def _register_robust(self, image, centre, linear, iterations, tolerance_px, range_px):
        """:meth:`register` with robust weights (IRLS): at each iteration the residual of
        the window, its scale and weights (:meth:`_reweight`), and the weighted step
        ``(J^T W J)^-1 J^T W r``; J the template's (inverse composition, made once) or the
        window's (forward addition)."""
        fa = self.method == Method.FORWARD_ADDITIVE
        affine = self.model == Model.AFFINE
        c = np.array(centre, dtype=float).reshape(2)
        A = np.eye(2) if linear is None or not affine else np.array(linear, dtype=float)
        c_start = c.copy()
        if not fa and self._G is None:
            why = f"the template's normal matrix (64) is singular (rcond {self.condition:.1e})"
            return self._lost(c, A, 0, why + ": too little texture", None)
        border = fa and self.gradient == Gradient.CENTRAL
        step, it, win, light_a = math.inf, 0, None, self.light_contrast
        while it < iterations:
            win = self._acquire(image, c, A, border)
            if win is None:
                return self._lost(c, A, it, "the iterations diverged", None)
            it += 1
            inner = win[1:-1, 1:-1] if border else win
            points = self._points(inner).ravel()
            fit = self._reweight(points, light_a)
            if isinstance(fit, str):
                return self._lost(c, A, it, fit, win)
            r, _, rw, total, a = fit
            light_a = a
            if fa:
                if self.gradient == Gradient.CENTRAL:
                    gx, gy = central_gradients(win)
                else:
                    gx, gy = mask_gradients(win)
                if affine:  # window-coordinate gradients to image ones: g A^-1
                    Ai = np.linalg.inv(A)
                    gx, gy = gx * Ai[0, 0] + gy * Ai[1, 0], gx * Ai[0, 1] + gy * Ai[1, 1]
                J = _warp_jacobian(gx, gy, self._pu, self._pv, self.model)
                J = self._project_light(J / a, points, total)  # d/dp of (W - b) / a
                wstep = total
                if self.gradient == Gradient.CENTRAL:  # an occluder's edge in a gradient
                    wstep = _stencil_min(total.reshape(self.points_shape)).ravel()
                dp = self._weighted_step(J, wstep, -r)  # -r = template - window
            else:
                J = self._project_light(self._J_raw, self._template_raw, total)
                dp = self._weighted_step(J, total, r)
            if dp is None:
                return self._lost(c, A, it, "the weighted normal matrix (64) is singular: too "
                                  "little texture among the inliers", win)  # fmt: skip
            c, A, step = self._updated(c, A, dp, fa)
            stop = self._stopped(c, c_start, A, it, step, range_px, win)
            if stop is not None:
                return stop
            if step < tolerance_px:
                break
        lin = None if not affine else A
        if not self.clamp and not window_inside(image.shape, c, lin, self.shape):
            return self._lost(c, A, it, "the window left the image", win)
        final = self._acquire(image, c, A, False)
        if final is None:
            return self._lost(c, A, it, "the iterations diverged", win)
        fit = self._reweight(self._points(final).ravel(), light_a)
        if isinstance(fit, str):
            return self._lost(c, A, it, fit, final)
        r, s, rw, _, self.light_contrast = fit
        res, rejected = self._robust_figures(r, rw)
        A_out = A if affine else _EYE.copy()
        return Registration(True, "", c, A_out, it, step < tolerance_px, res, final,
                            rejected=rejected, weights=rw.reshape(self.points_shape),
                            scale=s)  # fmt: skip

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
        """(normalised window - normalised template) at the pixels, in template sds; with
        robust weights and a normalisation, the window brought to the template's light
        fitted robustly (as the fit does: not over the whole window, which an occluder
        biases)."""
        if self.robust != Robust.NONE and self.normalise != Normalise.NONE:
            W = np.asarray(window, dtype=float)
            a, b = robust_light(self.template.ravel(), W.ravel(),
                                self.normalise == Normalise.ZNCC, self.light_contrast)  # fmt: skip
            return ((W - b) / a - self.template) / self._grey_sd
        return (self._normalised(window) - self.template_n) / self.scale

    def _lost(self, c, A, it: int, reason: str, win) -> Registration:
        return Registration(False, reason, c, A, it, False, math.inf, win)
