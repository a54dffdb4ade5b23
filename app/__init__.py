"""helidyn's web layer: a FastAPI service over the library (installed as ``helidyn_app``).

It only translates HTTP into library calls and results into JSON; the physics
lives in :mod:`helidyn`.
"""

from .main import create_app
from .settings import Settings

__all__ = ["Settings", "create_app"]
