"""The damping core's own error type; the service boundary turns it into HTTP 422."""

from __future__ import annotations


class DampingError(ValueError):
    """A domain error: the input cannot be planned safely.

    ``field`` names the offending input (dotted path, e.g. ``"wrench.samples"``) so that the
    service can report it; ``reason`` is a sentence a user can act on.
    """

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
