"""The viewer of one app: its model, and (when switched on) the viser server and scene."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from .state import ViewerModel

__all__ = ["Viewer"]

logger = logging.getLogger("helidyn.viewer")


@dataclass
class Viewer:
    """The viewer state of an app; ``port`` is viser's port while it runs (None when off)."""

    model: ViewerModel = field(default_factory=ViewerModel.default)
    server: object | None = None
    scene: object | None = None
    port: int | None = None

    def start(self) -> None:
        """Start viser on 127.0.0.1 and a port the OS picks, and draw the model in it."""
        import viser

        from .scene import ViewerScene

        try:
            server = viser.ViserServer(host="127.0.0.1", port=0, label="helidyn", verbose=False)
        except Exception:  # the API goes on without the 3D view
            logger.exception("viewer: viser did not start; /viewer/ is off")
            return
        self.server = server
        self.scene = ViewerScene(server, self.model)
        self.port = server.get_port()
        self.model.live = True

    def stop(self) -> None:
        from .scene import ViewerScene

        self.model.live = False
        self.port = None
        if isinstance(self.scene, ViewerScene):
            self.scene.close()
        self.scene = None
        server, self.server = self.server, None
        if server is not None:
            server.stop()  # type: ignore[attr-defined]
