"""The progress bar of ``vswim run`` and ``vswim sweep``: one tqdm bar on stderr.

Shown only when stderr is a terminal (tqdm's ``disable=None``) and the command is not quiet;
otherwise nothing is printed at all. Until the first update it says what it waits for (the
first step or chunk compiles for seconds), with its clock kept ticking by a small thread; a
stage line (``stage(text)``) then says what comes after the bar (the final simulation, the
figures), with its own clock, until :meth:`Bar.close`.
"""

from __future__ import annotations

import sys
import threading
from typing import Any

from tqdm import tqdm

__all__ = ["Bar"]

#: Seconds between two redraws of a waiting line.
TICK = 0.5

#: How a line that waits (compiling, or a stage) is drawn: what, and for how long.
WAITING = "{desc} [{elapsed}]"


class _Ticker:
    """Redraws a tqdm bar every :data:`TICK` seconds (its elapsed time moves) until stopped."""

    def __init__(self, bar: Any) -> None:
        self.bar, self.done = bar, threading.Event()
        self.thread = threading.Thread(target=self._run, name="vswim-progress", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.done.wait(TICK):
            self.bar.refresh()

    def stop(self) -> None:
        self.done.set()
        self.thread.join()


class Bar:
    """A tqdm bar on stderr that says ``waiting`` (e.g. ``"compiling"``) until the first
    :meth:`update`, then ``desc``; :meth:`stage` shows what follows, :meth:`close` ends it."""

    def __init__(
        self,
        *,
        desc: str,
        waiting: str,
        unit: str,
        total: int | None = None,
        done: int = 0,
        quiet: bool = False,
        unit_scale: bool = False,
    ) -> None:
        self.desc, self.quiet = desc, quiet
        self.bar: Any = tqdm(
            total=total, initial=done, desc=f"{desc} ({waiting})", unit=unit,
            unit_scale=unit_scale, file=sys.stderr, disable=True if quiet else None,
            dynamic_ncols=True, bar_format=WAITING,
        )  # fmt: skip
        self.shown = not self.bar.disable
        self._ticker: _Ticker | None = _Ticker(self.bar) if self.shown else None
        self._stage: Any = None
        self._stage_ticker: _Ticker | None = None

    def _stop_waiting(self) -> None:
        if self._ticker is not None:
            self._ticker.stop()
            self._ticker = None
            self.bar.set_description_str(self.desc, refresh=False)
            self.bar.bar_format = None

    def update(self, n: int = 1, postfix: str | None = None, total: int | None = None) -> None:
        """``n`` more done (the first update ends the waiting text); ``postfix`` after the
        counts; ``total`` where it became known."""
        self._stop_waiting()
        if total is not None:
            self.bar.total = total
        if postfix is not None:
            self.bar.set_postfix_str(postfix, refresh=False)
        self.bar.update(n)

    def finish_bar(self) -> None:
        """End the bar (the stage line may follow); when it stopped short of its total, at
        100% of what was done."""
        self._stop_waiting()
        if self.bar.total is not None and 0 < self.bar.n < self.bar.total:
            self.bar.total = self.bar.n
            self.bar.refresh()
        self.bar.close()

    def stage(self, text: str) -> None:
        """Show ``text`` (what is being done now) on a line of its own, with its clock."""
        if not self.shown:
            return
        if self._stage is None:
            self._stage = tqdm(
                total=None, desc=text, bar_format=WAITING, file=sys.stderr,
                dynamic_ncols=True,
            )  # fmt: skip
            self._stage_ticker = _Ticker(self._stage)
        else:
            self._stage.set_description_str(text)

    def close(self) -> None:
        """End the bar and the stage line."""
        self.finish_bar()
        if self._stage_ticker is not None:
            self._stage_ticker.stop()
            self._stage_ticker = None
        if self._stage is not None:
            self._stage.close()
            self._stage = None
