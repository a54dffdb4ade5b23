"""helidyn: vibration dynamics of helical-gear power-combining stages."""

from .errors import ConvergenceError, HelidynError, ModelError
from .modal import ModalResult, modal_analysis
from .presets import PRESETS, four_pinion_stage, preset, reference_stage, three_pinion_stage
from .response import ForcedResponse, StaticResponse, TimeHistory, forced_response, static_response
from .simulate import simulate
from .stability import StabilityMap, floquet_stability
from .system import COORDINATES, Gear, GearSystem, Mesh, SupportStiffness

__version__ = "0.1.0"

__all__ = [
    "COORDINATES",
    "PRESETS",
    "ConvergenceError",
    "ForcedResponse",
    "Gear",
    "GearSystem",
    "HelidynError",
    "Mesh",
    "ModalResult",
    "ModelError",
    "StabilityMap",
    "StaticResponse",
    "SupportStiffness",
    "TimeHistory",
    "__version__",
    "floquet_stability",
    "forced_response",
    "four_pinion_stage",
    "modal_analysis",
    "preset",
    "reference_stage",
    "simulate",
    "static_response",
    "three_pinion_stage",
]
