"""Where a live run's progress goes on a terminal: a rich panel for one camera, a
table with a row per camera for several, or plain lines when not on a terminal.
Any object with `frame` and `state` (the Display protocol) can stand in, such as
a web page's."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Protocol, Self

from rich.console import Console
from rich.live import Live
from rich.table import Table

from dotcal.live.guidance import Guidance, bar, block_map, progress_line


class Display(Protocol):
    """Where one camera's progress goes (a rich Live, plain lines, or a
    several-camera table)."""

    def frame(self, port: str, guidance: Guidance, captured: bool) -> None: ...

    def state(self, port: str, text: str) -> None: ...


def guidance_panel(port: str, g: Guidance) -> Table:
    """The single-camera live display: bars, block map, sharpness, hint."""
    t = Table.grid(padding=(0, 1))
    state = "board found" if g.found else "no board"
    t.add_row("camera", port, "")
    t.add_row("views", f"{g.views} / {g.target_views}", state)
    for name, value in g.coverage.bars.as_dict().items():
        t.add_row(name, bar(value), f"{value:.0%}")
    s = g.sharpness
    t.add_row("sharpness", f"contrast {s.contrast:.0f}, fit residual {s.residual_px:.3f} px", s.quality)
    for i, line in enumerate(block_map(g.coverage.grid, g.coverage.next_image_corner)):
        t.add_row("image" if i == 0 else "", line, "dots seen per region" if i == 0 else "")
    corners = "  ".join(f"{name} {n}" for name, n in g.coverage.image_corners.items())
    t.add_row("corners", corners, "dots in each corner")
    t.add_row("next", f"[bold]{g.hint}[/bold]", "")
    return t


class _LiveDisplay:
    """A rich Live region while on a terminal (None otherwise), started and
    stopped with the display's `with` block."""

    def __init__(self, console: Console, live: Live | None) -> None:
        self.console = console
        self.live = live if console.is_terminal else None

    def __enter__(self) -> Self:
        if self.live is not None:
            self.live.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.live is not None:
            self.live.stop()


class SingleDisplay(_LiveDisplay):
    """One camera: a rich Live panel on a terminal, else one plain line per
    captured view (and per state change)."""

    def __init__(self, console: Console) -> None:
        super().__init__(console, Live(console=console, transient=True, refresh_per_second=8))

    def frame(self, port: str, guidance: Guidance, captured: bool) -> None:
        if self.live is not None:
            self.live.update(guidance_panel(port, guidance))
        elif captured:
            self.console.print(progress_line(port, guidance), highlight=False, soft_wrap=True)

    def state(self, port: str, text: str) -> None:
        if self.live is None:
            self.console.print(f"{port}: {text}", highlight=False, soft_wrap=True)


class MultiDisplay(_LiveDisplay):
    """Several cameras: a rich table with one row per port on a terminal,
    else plain lines prefixed with the port. Threads call frame/state."""

    def __init__(self, console: Console, ports: Sequence[str]) -> None:
        self.rows: dict[str, dict[str, str]] = {p: {"state": "waiting"} for p in ports}
        self.lock = threading.Lock()
        live = Live(self._table(), console=console, transient=True, refresh_per_second=4)
        super().__init__(console, live)

    def _table(self) -> Table:
        t = Table(title="cameras")
        for col in ("port", "state", "views", "X", "Y", "size", "skew", "contrast", "next"):
            t.add_column(col, no_wrap=True, overflow="ellipsis")
        for port, row in self.rows.items():
            t.add_row(
                port, *(row.get(k, "") for k in ("state", "views", "x", "y", "size", "skew", "sharp", "hint"))
            )
        return t

    def frame(self, port: str, guidance: Guidance, captured: bool) -> None:
        c, s = guidance.coverage.bars, guidance.sharpness
        with self.lock:
            self.rows[port].update(
                views=f"{guidance.views}/{guidance.target_views}",
                x=f"{c.x:.0%}",
                y=f"{c.y:.0%}",
                size=f"{c.size:.0%}",
                skew=f"{c.skew:.0%}",
                sharp=f"{s.contrast:.0f}",
                hint=guidance.hint,
            )
            if self.live is not None:
                self.live.update(self._table())
            elif captured:
                self.console.print(progress_line(port, guidance), highlight=False, soft_wrap=True)

    def state(self, port: str, text: str) -> None:
        with self.lock:
            self.rows[port]["state"] = text
            if self.live is not None:
                self.live.update(self._table())
            else:
                self.console.print(f"{port}: {text}", highlight=False, soft_wrap=True)
