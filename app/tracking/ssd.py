"""The area-based tracker of tutorial VI-B (eqs 61-64): a window of grey levels followed from
image to image by discrete search or by continuous SSD, down an image pyramid.

``SsdTracker(image, rect, settings)`` takes the template, the window ``rect = (x, y, w, h)``
(top-left corner and size; centre ``(x + (w-1)/2, y + (h-1)/2)``) of the first image. Each
:meth:`SsdTracker.update` finds the window in a new image, starting at the predicted centre
(given, or from the settings' predictor, or the last position), and returns an
:class:`SsdResult`: the window's centre, the linear part ``A`` of its warp from the template to
the image (identity for a translation), the residual, and why it was lost if it was.

* ``search=discrete``: (61) over the integer displacements within ``range_px``, from the top of
  the pyramid down, candidates ordered from the prediction outwards, stopped at the first
  whose score is ``accept`` or less (0: a complete search), refined to sub-pixel by
  interpolating the scores (:mod:`app.tracking.discrete_search`). Translations only.
* ``search=continuous``: Gauss-Newton on (64) at each level, coarse to fine, the answer of each
  level the seed of the next (:mod:`app.tracking.continuous`), for a translation or an affine
  warp, by inverse composition (the Hessian made once) or forward addition.

* ``robust=huber|tukey`` (continuous only): an M-estimator by iteratively reweighted least
  squares inside the Gauss-Newton of (64), for a window partly covered: the scale
  ``1.4826 median |r|`` re-estimated at every iteration, the weights ``psi(u) / u``, the step
  ``(J^T W J)^-1 J^T W r``; with ``normalise``, ZNCC (or mean removal) over the inliers, the
  light fitted robustly (:mod:`app.tracking.continuous`). The residual is then the RMS over
  the inliers (weight above 0.5), and the result says the fraction of the window's pixels
  rejected. Any model, method, gradient, weighting and number of levels.

A window is **lost** (``ok`` False, ``reason`` says which and why; the tracker keeps its last
good state, and its predictor coasts) when it leaves the image, when the best discrete match is
on the edge of the search range (the motion may be beyond it), when Gauss-Newton moves it more
than ``range_px`` or diverges, when the normal matrix of (64) is singular (too little texture),
when robust weights reject more than ``max_rejected`` of its pixels (too little of the
window left to trust; with the scale a median, at most about half can be rejected: past half
the window covered, the scale is the occluder's, nothing is rejected, and the residual test
loses it), and when the residual is above ``max_residual``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from app.core.choice import Choice
from app.tracking import pyramid
from app.tracking.continuous import (
    Aligner,
    Gradient,
    Method,
    Model,
    Robust,
    warped_window,
    window_inside,
)
from app.tracking.discrete_search import Measure, coarse_to_fine, translated_window
from app.tracking.normalise import Normalise, Weighting, weights
from app.tracking.predict import PredictorKind, make_predictor

__all__ = [
    "Gradient",
    "Measure",
    "Method",
    "Model",
    "Normalise",
    "PredictorKind",
    "Robust",
    "Search",
    "SsdResult",
    "SsdSettings",
    "SsdTracker",
    "TemplateSource",
    "Weighting",
]

MAX_LEVELS = 6
MIN_TOP_PX = 4  # the smallest window side at the top of the pyramid [px]


class Search(Choice):
    """How (61) is minimised."""

    DISCRETE = "discrete", "discrete search over displacements"
    CONTINUOUS = "continuous", "continuous: Gauss-Newton on (64)"


class TemplateSource(Choice):
    """Which window the new one is compared with."""

    FIRST = "first", "the first image's window"
    PREVIOUS = "previous", "the last tracked window (drifts)"


@dataclass(frozen=True)
class SsdSettings:
    """The tracker's settings; every field is a ``vservo track ssd --set`` key."""

    model: Model = Model.TRANSLATION  # the warp estimated: translation (c) or affine (c, A)
    search: Search = Search.CONTINUOUS  # discrete search of (61) or Gauss-Newton on (64)
    levels: int = 1  # pyramid levels including the full resolution (1: none)
    normalise: Normalise = Normalise.NONE  # none, mean (offset b) or zncc (a I + b)
    predictor: PredictorKind = PredictorKind.NONE  # where an update starts (VI-C)
    measure: Measure = Measure.SSD  # discrete: f of (61), ssd or sad
    method: Method = Method.INVERSE_COMPOSITIONAL  # continuous: how the warp is updated
    gradient: Gradient = Gradient.CENTRAL  # continuous: central differences or 2x2 masks
    weighting: Weighting = Weighting.UNIFORM  # w(x) of (61): uniform or gaussian
    range_px: float = 8.0  # [px] largest motion per update (discrete: the search radius)
    accept: float = 0.0  # discrete: stop at a score this low (normalised; 0: search all)
    subpixel: bool = True  # discrete: interpolate the scores about the minimum
    iterations: int = 20  # continuous: Gauss-Newton iterations per level at most
    tolerance_px: float = 0.01  # [px] continuous: stop when an update moves the window less
    max_residual: float = 0.5  # lost above this residual (RMS / template sd)
    template: TemplateSource = TemplateSource.FIRST  # the first image's window or the last
    period_s: float = 0.04  # [s] the image period (the predictor's)
    robust: Robust = Robust.NONE  # continuous: M-estimator weights (IRLS) for a covered patch
    max_rejected: float = 0.5  # robust: lost when more than this fraction of pixels is rejected

    def __post_init__(self) -> None:
        for f in fields(self):
            kind = type(f.default)
            value = getattr(self, f.name)
            if issubclass(kind, Choice):
                try:
                    object.__setattr__(self, f.name, kind(value))
                except ValueError:
                    valid = " | ".join(m.value for m in kind)
                    raise ValueError(f"{f.name}={value!r}: expected {valid}") from None
        if not 1 <= self.levels <= MAX_LEVELS:
            raise ValueError(f"levels={self.levels}: expected 1 to {MAX_LEVELS}")
        if not self.range_px > 0:
            raise ValueError(f"range_px={self.range_px}: expected a positive number of pixels")
        if self.iterations < 1:
            raise ValueError(f"iterations={self.iterations}: expected 1 or more")
        if not self.tolerance_px > 0 or not self.max_residual > 0 or not self.period_s > 0:
            raise ValueError("tolerance_px, max_residual and period_s must be positive")
        if self.accept < 0:
            raise ValueError(f"accept={self.accept}: expected 0 or more")
        if not 0.0 < self.max_rejected <= 1.0:
            raise ValueError(f"max_rejected={self.max_rejected}: expected a fraction in (0, 1]")
        if self.robust != Robust.NONE and self.search == Search.DISCRETE:
            raise ValueError(
                f"robust={self.robust.value} weights the continuous fit: use search=continuous, "
                "or robust=none with search=discrete"
            )
        if self.search == Search.DISCRETE and self.model == Model.AFFINE:
            raise ValueError(
                "search=discrete searches translations only: use model=translation, or "
                "search=continuous for model=affine"
            )


@dataclass
class SsdResult:
    """One update. ``centre`` (2,) [px] and ``linear`` (2, 2) (template -> image) are where the
    search ended (not to be trusted when ``ok`` is False). ``residual``: the RMS of the
    normalised window minus the normalised template, divided by the normalised template's
    standard deviation (1 for zncc) [1]; 0 is a perfect match, about 1.4 an unrelated window.
    With robust weights: that RMS over the inliers only (robust weight above 0.5), and
    ``rejected`` the fraction of the window's pixels that are not inliers."""

    ok: bool
    reason: str  # why the window was lost ("" if not)
    centre: np.ndarray
    linear: np.ndarray
    residual: float
    predicted: np.ndarray  # (2,) [px] where the update started
    iterations: int = 0  # continuous: Gauss-Newton iterations over all levels
    evaluated: int = 0  # discrete: candidates scored over all levels
    candidates: int = 0  # discrete: |D| at the top level
    score: float = math.nan  # discrete: the normalised score of the best candidate
    integer_px: np.ndarray | None = None  # discrete: c - predicted before interpolation
    window: np.ndarray | None = None  # (h, w) the window acquired at the answer, grey
    rejected: float = 0.0  # robust: the fraction of the window's pixels rejected (else 0) [1]
    weights: np.ndarray | None = None  # robust: the weights at the residual's points (h, w)
    aligner: Aligner | None = field(default=None, repr=False)  # the level-0 template's

    @property
    def residual_image(self) -> np.ndarray | None:
        """(h, w) normalised window minus normalised template, in template sds (made when
        asked: an update does not pay for it)."""
        if self.window is None or self.aligner is None:
            return None
        return self.aligner.residual_image(self.window)


class SsdTracker:
    """A window tracked by SSD (VI-B): see the module's docstring."""

    def __init__(self, image: np.ndarray, rect, settings: SsdSettings | None = None):
        self.settings = s = settings or SsdSettings()
        img = _grey(image)
        x, y, w, h = (float(v) for v in rect)
        if w != int(w) or h != int(h) or w < 3 or h < 3:
            raise ValueError(f"window {rect}: w and h must be whole numbers of at least 3 px")
        self.shape = (int(h), int(w))
        H, W = img.shape
        if x < 0 or y < 0 or x + w - 1 > W - 1 or y + h - 1 > H - 1:
            raise ValueError(f"the window {x:g},{y:g},{w:g},{h:g} is not inside the {W}x{H} image")
        top = min(self.shape) >> (s.levels - 1)
        if top < MIN_TOP_PX:
            raise ValueError(
                f"a {int(w)}x{int(h)} window is too small for levels={s.levels}: the top level "
                f"would be {top} px across (at least {MIN_TOP_PX})"
            )
        self.centre = np.array([x + (w - 1) / 2.0, y + (h - 1) / 2.0])
        self.linear = np.eye(2)
        self._take_template(img, self.centre, self.linear)
        self.predictor = make_predictor(s.predictor, self.centre, s.period_s)

    # -- the template ------------------------------------------------------------------------
    def _level_shapes(self) -> list[tuple[int, int]]:
        h, w = self.shape
        return [(h >> lv, w >> lv) for lv in range(self.settings.levels)]

    def _crop(self, img: np.ndarray, centre, linear, margin_px: float):
        """The pyramid of the part of ``img`` the window at (centre, linear) can reach within
        ``margin_px``: ``(images, (ox, oy))`` (:func:`pyramid.crop_build`)."""
        h, w = self.shape
        reach = 0.5 * (abs(linear[0, 0]) * w + abs(linear[0, 1]) * h), 0.5 * (
            abs(linear[1, 0]) * w + abs(linear[1, 1]) * h
        )  # fmt: skip
        pad = margin_px + (2 << self.settings.levels) + 2
        x0, x1 = centre[0] - reach[0] - pad, centre[0] + reach[0] + pad
        y0, y1 = centre[1] - reach[1] - pad, centre[1] + reach[1] + pad
        return pyramid.crop_build(img, self.settings.levels, int(math.floor(x0)),
                                  int(math.floor(y0)), int(math.ceil(x1)) + 1,
                                  int(math.ceil(y1)) + 1)  # fmt: skip

    def _take_template(self, img: np.ndarray, centre, linear) -> None:
        s = self.settings
        A = None if s.model == Model.TRANSLATION else linear
        if s.levels == 1:
            images, offset = [img], (0, 0)
        else:
            images, offset = self._crop(img, centre, linear, 4.0)
        self._aligners = []
        self._templates = []
        for lv, (shape, im) in enumerate(zip(self._level_shapes(), images, strict=True)):
            c = pyramid.to_level(centre, lv) - np.asarray(offset) / (1 << lv)
            self._aligners.append(Aligner(im, c, shape, A, model=s.model, method=s.method,
                                          gradient=s.gradient, normalise=s.normalise,
                                          weighting=s.weighting, clamp=lv > 0,
                                          robust=s.robust))  # fmt: skip
            if s.search == Search.DISCRETE:
                self._templates.append(translated_window(im, c, shape, clamp=True))
        self.template = self._aligners[0].template  # (h, w) grey, for drawing

    def light_bias(self, contrast: float, brightness: float) -> np.ndarray | None:
        """The first-order error of the centre [px] that a light change ``I' = a I + b`` of
        the image causes, the window being where the template is
        (:meth:`Aligner.light_bias` at full resolution; None if it cannot be computed)."""
        bias = self._aligners[0].light_bias(contrast, brightness)
        return None if bias is None else bias[:2]

    # -- an update ---------------------------------------------------------------------------
    def update(self, image: np.ndarray, predicted_centre=None) -> SsdResult:
        """Find the window in ``image``, starting at ``predicted_centre`` (x, y) [px] if given,
        else at the settings' predictor's prediction, else where it was last."""
        s = self.settings
        img = _grey(image)
        prediction = self.predictor.predict() if self.predictor is not None else None
        if predicted_centre is not None:
            start = np.asarray(predicted_centre, dtype=float).reshape(2)
        elif prediction is not None:
            start = np.asarray(prediction, dtype=float).reshape(2)
        else:
            start = self.centre.copy()
        if not np.all(np.isfinite(start)):
            result = self._result(False, "the predicted centre is not a number", start,
                                  self.linear, start)  # fmt: skip
        elif s.search == Search.DISCRETE:
            result = self._discrete(img, start)
        else:
            result = self._continuous(img, start)
        if result.ok and result.rejected > s.max_rejected:
            result.ok = False
            result.reason = (f"{100 * result.rejected:.0f} % of the window's pixels rejected, "
                             f"above {100 * s.max_rejected:g} %")  # fmt: skip
        if result.ok and result.residual > s.max_residual:
            result.ok = False
            result.reason = f"residual {result.residual:.3g} above {s.max_residual:g}"
        if result.ok:
            self.centre, self.linear = result.centre.copy(), result.linear.copy()
            if self.predictor is not None:
                self.predictor.correct(self.centre)
            if s.template == TemplateSource.PREVIOUS:
                self._take_template(img, self.centre, self.linear)
        elif self.predictor is not None:
            self.predictor.coast()
        return result

    def _continuous(self, img: np.ndarray, start: np.ndarray) -> SsdResult:
        s = self.settings
        A = self.linear.copy()
        if s.levels == 1:
            images, offset = [img], np.zeros(2)
        else:
            images, offset = self._crop(img, start, A, s.range_px)
            offset = np.asarray(offset, dtype=float)
        c, total = start.copy(), 0
        reg = None
        for lv in range(s.levels - 1, -1, -1):
            k = float(1 << lv)
            c_l = pyramid.to_level(c, lv) - offset / k if lv or s.levels > 1 else c
            reg = self._aligners[lv].register(images[lv], c_l, A, s.iterations, s.tolerance_px,
                                              s.range_px / k + 1.0)  # fmt: skip
            total += reg.iterations
            c = pyramid.from_level(reg.centre + offset / k, lv) if s.levels > 1 else reg.centre
            A = reg.linear
            moved = math.hypot(*(c - start))
            if not reg.ok and not reg.beyond_range:
                where = f" at pyramid level {lv}" if lv > 0 else ""
                return self._result(False, reg.reason + where, c, A, start, iterations=total)
            if moved > s.range_px or not reg.ok:
                why = f"the window moved {moved:.1f} px, beyond its range of {s.range_px:g} px"
                return self._result(False, why, c, A, start, iterations=total)
        win = reg.window
        if s.robust != Robust.NONE:  # the final window and its weights (register made them)
            if s.levels > 1:
                win = None  # made again from the whole image, and weighted
            return self._finish(img, c, A, start, win, reg.residual if win is not None else None,
                                iterations=total, robust_from=reg)  # fmt: skip
        if s.method == Method.FORWARD_ADDITIVE or s.levels > 1:
            win = None  # the last window was not the answer's at level 0 as it is drawn
        return self._finish(img, c, A, start, win, reg.residual if win is not None else None,
                            iterations=total)  # fmt: skip

    def _discrete(self, img: np.ndarray, start: np.ndarray) -> SsdResult:
        s = self.settings
        if s.levels == 1:
            images, offset = [img], np.zeros(2)
        else:
            images, offset = self._crop(img, start, np.eye(2), s.range_px + 2.0)
            offset = np.asarray(offset, dtype=float)
        wts = [weights(shape, s.weighting) for shape in self._level_shapes()]
        found = coarse_to_fine(images, self._templates, start - offset, s.range_px, (0.0, 0.0),
                               s.measure, s.normalise, wts, s.accept, s.subpixel)  # fmt: skip
        r = found.result
        extra = dict(evaluated=found.evaluated, candidates=found.levels[0].candidates,
                     score=r.score, integer_px=r.integer.astype(float))  # fmt: skip
        if not found.searched:
            return self._result(False, "the window's centre is not a number", start, np.eye(2),
                                start, **extra)  # fmt: skip
        c = start + r.displacement
        if found.on_border:
            top = s.levels - 1
            return self._result(False, f"the best match is on the edge of the ±{s.range_px:g} px "
                                "search range (the motion may be larger)" +
                                (f" at pyramid level {top}" if top else ""), c, np.eye(2),
                                start, **extra)  # fmt: skip
        return self._finish(img, c, np.eye(2), start, None, None, **extra)

    def _finish(self, img, c, A, start, window, residual, robust_from=None,
                **extra) -> SsdResult:  # fmt: skip
        """The result at the answer (c, A): the window there, its residual and image (with
        robust weights, ``robust_from`` the level-0 Registration: its rejected fraction and
        weights, or, for a window made here, the window's own)."""
        lin = None if self.settings.model == Model.TRANSLATION else A
        al = self._aligners[0]
        rejected, wts = 0.0, None
        if robust_from is not None:
            rejected, wts = robust_from.rejected, robust_from.weights
        if window is None:
            if not window_inside(img.shape, c, lin, self.shape):
                return self._result(False, "the window left the image", c, A, start, **extra)
            window = warped_window(img, c, lin, self.shape, clamp=True)
            if robust_from is None:
                residual = al.residual_of(window)
            else:
                residual, rejected, wts = al.robust_residual(window)
        res = self._result(True, "", c, A, start, **extra)
        res.residual = residual
        res.window = window
        res.aligner = al
        res.rejected, res.weights = rejected, wts
        return res

    @staticmethod
    def _result(ok, reason, c, A, start, **extra) -> SsdResult:
        return SsdResult(ok, reason, np.asarray(c, float), np.asarray(A, float), math.inf,
                         start, **extra)  # fmt: skip


def _grey(image) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 2:
        raise ValueError(f"a grey image (2D) is expected, got shape {img.shape}")
    return img
