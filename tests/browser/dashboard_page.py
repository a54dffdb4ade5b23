"""The dashboard page as the browser tests drive it: waits, traces, console errors, opening a page."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

WAIT_MS = 30_000  # the longest any single wait may take
VIEWPORT = {"width": 1440, "height": 900}
DEFAULT_OUTPUTS = ["z2", "u2", "y2", "wy2"]
#: Answers the browser logs as console errors although nothing is wrong: the viewer is optional.
OPTIONAL_PATHS = ("/viewer/", "/api/viewer/state")


@dataclass
class Dashboard:
    page: Any
    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)

    def hook(self, expression: str) -> Any:
        return self.page.evaluate(f"() => window.helidyn.{expression}")

    def wait(self, condition: str) -> None:
        self.page.wait_for_function(
            f"() => {{ const h = window.helidyn; return !!(h && ({condition})); }}", timeout=WAIT_MS
        )

    def wait_render_after(self, count: int, condition: str = "true") -> None:
        """Wait until the sweep plot was drawn again (after ``count`` draws) and ``condition`` holds."""
        self.wait(f"h.renderCount > {count} && ({condition})")

    def traces(self) -> dict[str, dict[str, Any]]:
        data = self.page.evaluate(
            "() => document.getElementById('sweep-plot').data"
            ".map(t => ({name: t.name, x: Array.from(t.x), y: Array.from(t.y)}))"
        )
        return {trace["name"]: trace for trace in data}

    def trace_of(self, dof: str) -> dict[str, Any]:
        matches = [t for name, t in self.traces().items() if name.split()[0] == dof]
        assert len(matches) == 1, f"one trace named after {dof}: {list(self.traces())}"
        return matches[0]

    def set_value(self, selector: str, value: str) -> None:
        self.page.fill(selector, value)

    def until(self, predicate: Callable[[], bool], what: str) -> None:
        """Poll a Python-side condition (route handlers run while playwright waits), bounded."""
        deadline = time.monotonic() + WAIT_MS / 1000
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            self.page.wait_for_timeout(20)


def unexpected(errors: list[str]) -> list[str]:
    return [e for e in errors if not any(path in e for path in OPTIONAL_PATHS)]


@contextlib.contextmanager
def open_dashboard(context: Any, url: str, ready: str) -> Iterator[Dashboard]:
    """A new page of ``context`` at ``url``/, its console errors collected, once ``ready`` holds."""
    page = context.new_page()
    page.set_default_timeout(WAIT_MS)
    board = Dashboard(page)

    def on_console(message: Any) -> None:
        if message.type == "error":
            board.console_errors.append(f"{message.text} @ {message.location.get('url', '')}")

    page.on("console", on_console)
    page.on("pageerror", lambda error: board.page_errors.append(str(error)))
    try:
        page.goto(url + "/", timeout=WAIT_MS)
        board.wait(ready)
        yield board
    finally:
        page.close()
