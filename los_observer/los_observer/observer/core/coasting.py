"""Coasting: predicting through samples that no sensor reported (pure; time as arguments).

The observer predicts without updates through each silent sample; once it has coasted for
``max_coast_ns`` it withholds commands, and both end with the next sample that has detections.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Coasting:
    """Since when the observer coasts (None: it does not) and whether it may still command."""

    max_coast_ns: int
    since_ns: int | None = None

    @property
    def active(self) -> bool:
        return self.since_ns is not None

    def silent_sample(self, stamp_ns: int) -> tuple[bool, bool]:
        """A sample with no detection: (coasting starts with it, a command may be sent for it)."""
        since_ns = self.since_ns
        started = since_ns is None
        if since_ns is None:
            since_ns = self.since_ns = stamp_ns
        return started, stamp_ns - since_ns < self.max_coast_ns

    def detections(self, stamp_ns: int) -> int | None:
        """A sample with detections ends coasting; how long it lasted [ns], or None if it did not coast."""
        if self.since_ns is None:
            return None
        lasted, self.since_ns = stamp_ns - self.since_ns, None
        return lasted

    def withholding(self, now_ns: int) -> bool:
        """True while commands are withheld: coasting for max_coast_ns or longer at ``now_ns``."""
        return self.since_ns is not None and now_ns - self.since_ns >= self.max_coast_ns
