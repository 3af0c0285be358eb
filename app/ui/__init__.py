"""The browser front (viser). Only this package imports viser."""
