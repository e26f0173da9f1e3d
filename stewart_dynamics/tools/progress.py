"""A one-line progress indicator on stderr, shown only when the stream is a terminal."""

from __future__ import annotations

import sys
from typing import Optional, TextIO

__all__ = ['Progress']


class Progress:
    """
    Report ``n`` of ``total`` as ``label: n/total (pct%)`` on one line, rewritten in place.

    ``stream`` defaults to stderr; nothing is written unless it is a terminal (``isatty``), so
    logs and captured output stay clean.
    """

    def __init__(self, label: str, total: int, stream: Optional[TextIO] = None):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, 'isatty', lambda: False)()) and total > 0
        self.label, self.total, self._last = label, total, -1

    def update(self, n: int) -> None:
        """Show ``n`` done (rewritten only when the percentage changes)."""
        if not self.enabled:
            return
        pct = int(100 * n / self.total)
        if pct != self._last:
            self._last = pct
            self.stream.write(f'\r{self.label}: {n}/{self.total} ({pct}%)')
            self.stream.flush()

    def done(self) -> None:
        """Erase the line."""
        if self.enabled:
            self.stream.write('\r' + ' ' * (len(self.label) + 30) + '\r')
            self.stream.flush()
