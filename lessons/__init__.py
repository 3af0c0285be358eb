"""The lessons: one module per lesson id, each declaring ``LESSON`` (see app/course/lesson.py)."""
