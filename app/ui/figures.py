"""The figure column: a lesson's images, readout and live plots in a panel docked at the left.

Made for one lesson and removed with it (a new lesson makes its own, as wide as its images
need, :func:`~app.ui.layout.figure_column_width`). Top to bottom: the images, the readout,
then the plots in a folder of their own, so that a lesson with one camera image shows the
image and its plots together beside the guide. An image is sent only when the view hands a
new array; images the view adds later go after the others, ones it drops are removed.
"""

from __future__ import annotations

from typing import Any

from app.course.view import ImagePanel, Plot, View
from app.ui.layout import figure_column_width
from app.ui.plots import LivePlots
from app.ui.retire import retire

__all__ = ["TITLE", "FigureColumn"]

TITLE = "Figures"  # the column's header
PLOTS = "Plots"  # the folder of the live plots
NO_PLOT_YET = "*The plots draw as the run goes.*"  # in the folder while it has no chart


class FigureColumn:
    """The images, readout and plots of a lesson whose first view is ``first``, in a new
    panel of ``gui``. :attr:`plots` is None until a view has plots."""

    def __init__(self, gui, first: View):
        self.gui = gui
        self.panel = gui.add_panel()
        self.tab = self.panel.add_tab(TITLE)
        self.width = figure_column_width([p.image_rgb.shape for p in first.images])
        self.panel.dock_left()
        self.panel.set_width(self.width)
        self.images: dict[str, Any] = {}  # panel name -> its image handle
        self._sent: dict[str, Any] = {}  # panel name -> the array its handle shows
        with self.tab:
            for panel in first.images:
                self.images[panel.name] = self._add_image(panel)
                self._sent[panel.name] = panel.image_rgb
            self.readout = gui.add_markdown(first.readout, visible=bool(first.readout))
        self.plots: LivePlots | None = None
        self._no_plot_yet = None  # the folder's line while no chart is drawn
        if first.plots:
            self._add_plots()

    def _add_image(self, panel: ImagePanel, order: float | None = None):
        label = panel.caption or panel.name
        return self.gui.add_image(panel.image_rgb, label=label, format="jpeg", order=order)

    def _add_plots(self) -> None:
        with self.tab:
            folder = self.gui.add_folder(PLOTS)
            with folder:
                self._no_plot_yet = self.gui.add_markdown(NO_PLOT_YET, order=-1.0)
            self.plots = LivePlots(self.gui, folder)

    def show_plots(self, plots: list[Plot]) -> None:
        """Draw ``plots`` (at the plots' own rate); the folder says so while none is drawn."""
        if self.plots is None:
            return
        self.plots.update(plots)
        waiting = not self.plots.charts
        if self._no_plot_yet.visible != waiting:
            self._no_plot_yet.visible = waiting

    def update(self, view: View) -> None:
        """Show ``view``'s images and readout, and make the plots' folder when the first plot
        comes (the plots themselves are drawn by :meth:`show_plots`, at their own rate)."""
        for panel in view.images:
            handle = self.images.get(panel.name)
            label = panel.caption or panel.name
            if handle is None:  # a panel the first view did not have: after the others
                last = max((h.order for h in self.images.values()), default=0.0)
                with self.tab:
                    handle = self.images[panel.name] = self._add_image(
                        panel, order=(min(last, self.readout.order) + self.readout.order) / 2
                    )
            elif self._sent.get(panel.name) is not panel.image_rgb:  # unchanged: not sent
                handle.image = panel.image_rgb
            if handle.label != label:
                handle.label = label
            self._sent[panel.name] = panel.image_rgb
        shown = {panel.name for panel in view.images}
        for name in [n for n in self.images if n not in shown]:  # a panel the view dropped
            self._sent.pop(name, None)
            retire([self.images.pop(name)])
        if view.readout != self.readout.content:
            self.readout.content = view.readout
            self.readout.visible = bool(view.readout)
        if view.plots and self.plots is None:
            self._add_plots()

    def remove(self) -> None:
        """Remove the panel and everything in it (hidden now, removed a little later)."""
        retire([self.panel])
        self.images.clear()
        self._sent.clear()
