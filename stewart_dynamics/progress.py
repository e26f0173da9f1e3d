"""A one-line progress bar on stderr, shown only when the stream is a terminal."""

from __future__ import annotations

import sys
import time
from typing import Optional, TextIO, Tuple

__all__ = ['Progress']

_WIDTH = 24


class Progress:
    """
    Report ``n`` of ``total`` as a bar with the rate, on one line rewritten in place.

    ``label: [#####.....] n/total (pct%) 12,345/s 4.2 MB/s`` (and a second count with its rate,
    e.g. the setpoints of a bar over bags); with ``total`` 0 (unknown, e.g. an
    unfinished bag without an index) the count and the rates only. ``stream`` defaults to stderr;
    nothing is written unless it is a terminal (``isatty``), so logs and captured output stay
    clean. Redrawn at most ten times a second.
    """

    def __init__(self, label: str, total: int, stream: Optional[TextIO] = None):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, 'isatty', lambda: False)())
        self.label, self.total = label, int(total)
        self._t0 = time.monotonic()
        self._last = -1.0
        self._width = 0

    def update(
        self, n: int, nbytes: Optional[int] = None, items: Optional[Tuple[int, str]] = None
    ) -> None:
        """
        Show ``n`` done (and ``nbytes`` read, for the MB/s).

        ``items``: a second count and its name, shown with its rate (``(setpoints, 'setpoints')``
        on a bar over bags).
        """
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < 0.1 and not (self.total and n >= self.total):
            return
        self._last = now
        dt = max(now - self._t0, 1e-9)
        if self.total > 0:
            frac = min(1.0, n / self.total)
            fill = int(round(frac * _WIDTH))
            text = (
                f'{self.label}: [{"#" * fill}{"." * (_WIDTH - fill)}] {n}/{self.total} '
                f'({int(100 * frac)}%)'
            )
        else:
            text = f'{self.label}: {n}'
        text += f' {n / dt:,.0f}/s'
        if items is not None:
            text += f' {items[0]:,} {items[1]} ({items[0] / dt:,.0f}/s)'
        if nbytes is not None:
            text += f' {nbytes / 1e6 / dt:.1f} MB/s'
        self._width = max(self._width, len(text))
        self.stream.write('\r' + text.ljust(self._width))
        self.stream.flush()

    def done(self) -> None:
        """Erase the line."""
        if self.enabled and self._width:
            self.stream.write('\r' + ' ' * self._width + '\r')
            self.stream.flush()
