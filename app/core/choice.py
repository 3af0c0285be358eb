"""Named choices: an enum whose member values are keys and whose labels are shown."""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Choice"]


class Choice(StrEnum):
    """The choices of a ``choice`` parameter, as an enum: a member's *value* is its key (what
    ``--set`` takes, what the code compares, what a trace records), its *label* is what the
    browser shows (the value unless given)::

        class EstimatedCamera(Choice):
            ERROR_SLIDERS = "error sliders"
            CALIBRATED = "calibrated", "calibrated (2e)"

    Members are strings (``EstimatedCamera.CALIBRATED == "calibrated"``), so a value read from
    a file or the command line compares equal to its member.
    """

    def __new__(cls, value: str, label: str | None = None):
        member = str.__new__(cls, value)
        member._value_ = value
        member.label = label or value
        return member
