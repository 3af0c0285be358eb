"""vservo: an interactive course in visual servo control (the engine, headless)."""

__version__ = "0.1.0"
