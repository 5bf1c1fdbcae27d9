"""hpcfoul model core: the paper's four-layer chain in numpy/scipy (no ROS imports).

Layers: :mod:`.dose` (1), :mod:`.deposition` (2), :mod:`.bridge` (3),
:mod:`.stacking` (4); :mod:`.model` holds state; :mod:`.scenarios` orchestrates.
"""

from .environment import SEASONS, default_environments, load_environments
from .errors import HpcFoulError
from .flight_profile import PHASES, default_flight_profile, load_flight_profile
from .model import ChainModel, EngineState, FlightResult, HpcFoulingModel
from .parameters import EngineParameters, default_engine, load_engine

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
