"""A plain-text progress bar on stderr (no dependency).

On a terminal it redraws one line with ``\\r``; otherwise (a log, a pipe) it
prints a line each time another tenth of the work is done, so logs stay short.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Count ``total`` units of work labelled ``label``.

    Parameters
    ----------
    total : int
        Units of work (for the Monte Carlo: closed-loop runs).
    label : str
    stream : file, optional
        Default ``sys.stderr``; ``None`` silences it.
    width : int
        Characters of the bar.
    """

    def __init__(self, total: int, label: str, stream=sys.stderr, width: int = 30):
        self.total = max(1, int(total))
        self.label = label
        self.stream = stream
        self.width = width
        self.done = 0
        self._t0 = time.perf_counter()
        self._tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self._last_tenth = -1
        self.lines_written = 0
        self._draw()

    def update(self, units: int) -> None:
        """Add ``units`` of completed work and redraw."""
        self.done = min(self.total, self.done + int(units))
        self._draw()

    def close(self) -> None:
        """Finish the bar (a newline on a terminal)."""
        if self.stream is not None and self._tty:
            self.stream.write("\n")
            self.stream.flush()

    def line(self) -> str:
        """The bar as text, e.g. ``monte carlo [#######.......]  500/2000 runs  4.1 s``."""
        filled = int(round(self.width * self.done / self.total))
        elapsed = time.perf_counter() - self._t0
        return (f"{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                f"{self.done:>{len(str(self.total))}}/{self.total} runs  {elapsed:5.1f} s")

    def _draw(self) -> None:
        if self.stream is None:
            return
        if self._tty:
            self.stream.write("\r" + self.line())
        else:
            tenth = (10 * self.done) // self.total
            if tenth == self._last_tenth:
                return
            self._last_tenth = tenth
            self.stream.write(self.line() + "\n")
        self.lines_written += 1
        self.stream.flush()
