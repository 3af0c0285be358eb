"""What the browser shows of the shared loops, as :class:`~app.course.view.View` data."""
