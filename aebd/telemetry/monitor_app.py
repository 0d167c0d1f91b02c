"""``aebd monitor``'s terminal dashboard (Textual): state, TTC* with a sparkline, the lead,
the command, fault flags, the last events, per-message rates and error counts.

A reader thread feeds the :class:`~aebd.telemetry.monitor_model.MonitorModel` (from the
telemetry stream or the ICD bus); the app redraws from it every :data:`REFRESH_S`. It
sends nothing anywhere: keys only change the view (``q`` quit, ``p`` pause, ``c`` clear
the events).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, ClassVar, Final

from textual.app import App, ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.widgets import Footer, Sparkline, Static

from aebd.telemetry.monitor_model import MonitorModel

REFRESH_S: Final = 0.05

#: A source: fills the model until the stop event is set (runs in its own thread); returns
#: a one-line reason when it ends on its own (server gone, bus error).
Source = Callable[[MonitorModel, threading.Event], str | None]


class MonitorApp(App[None]):
    """See the module docstring."""

    TITLE = "aebd monitor"
    CSS = """
    #state { text-style: bold; padding: 0 1; background: $primary-background; }
    #ttc { height: 3; margin: 0 1; }
    .box { padding: 0 1; }
    #events { height: 14; border: round $secondary; padding: 0 1; }
    #rates { border: round $secondary; padding: 0 1; }
    """
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("q", "quit", "quit"),
        Binding("p", "pause", "pause/resume"),
        Binding("c", "clear", "clear events"),
    ]

    def __init__(self, model: MonitorModel, source: Source) -> None:
        super().__init__()
        self.model = model
        self._source = source
        self._stop = threading.Event()
        self.paused = False
        self.ended: str | None = None
        self._thread: threading.Thread | None = None

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static("", id="state")
            yield Sparkline([], id="ttc", summary_function=min)
            for name in ("lead", "ego", "command", "faults"):
                yield Static("", id=name, classes="box")
            yield Static("", id="events")
            yield Static("", id="rates")
            yield Static("", id="source", classes="box")
        yield Footer()

    def on_mount(self) -> None:
        self._thread = threading.Thread(target=self._read, name="aebd-monitor", daemon=True)
        self._thread.start()
        self.set_interval(REFRESH_S, self._redraw)

    def _read(self) -> None:
        try:
            self.ended = self._source(self.model, self._stop)
        except Exception as exc:  # shown on screen, not a traceback
            self.ended = f"{type(exc).__name__}: {exc}"

    def _redraw(self) -> None:
        if self.paused:
            self.query_one("#source", Static).update("PAUSED (p resumes)")
            return
        lines = self.model.lines()
        for name, text in lines.items():
            if name == "source" and self.ended:
                text = f"{text}   ended: {self.ended}"
            self.query_one(f"#{name}", Static).update(text)
        self.query_one("#ttc", Sparkline).data = list(self.model.ttc_history)

    def action_pause(self) -> None:
        self.paused = not self.paused

    def action_clear(self) -> None:
        self.model.events.clear()

    def on_unmount(self) -> None:
        self._stop.set()


def run_app(model: MonitorModel, source: Source, **kwargs: Any) -> None:
    MonitorApp(model, source).run(**kwargs)
