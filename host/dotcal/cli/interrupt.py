"""Ctrl-C during a live run: the cameras are told to stop, never cut off mid-flash."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any


class CtrlC:
    """While active (in the main thread), Ctrl-C sets `event` instead of raising
    KeyboardInterrupt wherever the main thread happens to be: the cameras see
    the event at their next check, stop their streams and close their ports, and
    a flash under way is never cut short. A second Ctrl-C raises KeyboardInterrupt
    as usual (the operator insists); so does one inside `raising()` (a prompt,
    which waits for the keyboard and checks no event)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self._previous: Any = None
        self._installed = False
        self._raise = False

    def __enter__(self) -> CtrlC:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self._installed = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            previous = self._previous if self._previous is not None else signal.SIG_DFL
            signal.signal(signal.SIGINT, previous)
            self._installed = False

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        again = self.event.is_set()
        self.event.set()
        if again or self._raise:
            raise KeyboardInterrupt

    @contextmanager
    def raising(self) -> Iterator[None]:
        """Ctrl-C raises KeyboardInterrupt here (and sets the event too)."""
        self._raise = True
        try:
            yield
        finally:
            self._raise = False
