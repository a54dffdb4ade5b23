"""helidyn: vibration dynamics of helical-gear power-combining stages."""

from .backlash import NonlinearBranch, NonlinearSteadyState, NonlinearSweep, nonlinear_steady_state, nonlinear_sweep
from .errors import ConvergenceError, HelidynError, ModelError
from .modal import ModalResult, modal_analysis
from .parameters import PARAMETERS as STUDY_PARAMETERS
from .parameters import apply_parameter, apply_parameters
from .phasing import mesh_phases_deg, with_tooth_phasing
from .presets import PRESETS, four_pinion_stage, preset, reference_stage, three_pinion_stage
from .response import ForcedResponse, StaticResponse, TimeHistory, forced_response, static_response
from .simulate import simulate
from .stability import StabilityMap, floquet_stability
from .studies import CampbellDiagram, StudyResult, campbell, study
from .system import COORDINATES, Gear, GearSystem, Mesh, SupportStiffness, TEHarmonic

__version__ = "0.1.0"

__all__ = [
    "COORDINATES",
    "PRESETS",
    "STUDY_PARAMETERS",
    "CampbellDiagram",
    "ConvergenceError",
    "ForcedResponse",
    "Gear",
    "GearSystem",
    "HelidynError",
    "Mesh",
    "ModalResult",
    "ModelError",
    "NonlinearBranch",
    "NonlinearSteadyState",
    "NonlinearSweep",
    "StabilityMap",
    "StaticResponse",
    "StudyResult",
    "SupportStiffness",
    "TEHarmonic",
    "TimeHistory",
    "__version__",
    "apply_parameter",
    "apply_parameters",
    "campbell",
    "floquet_stability",
    "forced_response",
    "four_pinion_stage",
    "mesh_phases_deg",
    "modal_analysis",
    "nonlinear_steady_state",
    "nonlinear_sweep",
    "preset",
    "reference_stage",
    "simulate",
    "static_response",
    "study",
    "three_pinion_stage",
    "with_tooth_phasing",
]
