"""hpcfoul model core: the paper's four-layer chain in numpy/scipy (no ROS imports).

Sub-packages, in dependency order: :mod:`.chain` (the physics: Layer 1 dose, Layer 2
deposition, Layer 3 bridge, Layer 4 stacking), :mod:`.drivers` (one engine, a fleet,
scenarios, calibration), :mod:`.streaming` (sample-by-sample tracker, state files, health
levels) and :mod:`.data` (user data readers, phase detection, flight synthesis).
Foundations used by all: :mod:`.errors`, :mod:`.configio`, :mod:`.units` (the one mg/kg
constant). :mod:`.model_setup` builds the one setup object (engine, environments, flight
profile, mass flow, user profile) that the CLI, the node and replay share. Anything in
``hpcfoul_ros`` may import core; core imports only numpy, scipy and PyYAML.
"""

from .chain.environment import SEASONS, default_environments, load_environments
from .chain.flight_profile import PHASES, default_flight_profile, load_flight_profile
from .chain.parameters import EngineParameters, default_engine, load_engine
from .drivers.model import ChainModel, EngineState, FlightResult, HpcFoulingModel
from .errors import HpcFoulError

__all__ = [
    'PHASES',
    'SEASONS',
    'ChainModel',
    'EngineParameters',
    'EngineState',
    'FlightResult',
    'HpcFoulError',
    'HpcFoulingModel',
    'default_engine',
    'default_environments',
    'default_flight_profile',
    'load_engine',
    'load_environments',
    'load_flight_profile',
]
