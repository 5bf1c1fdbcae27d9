"""International Standard Atmosphere (ISA) troposphere and lower stratosphere.

References
----------
ISO 2533:1975, Standard Atmosphere.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    'GAMMA_AIR',
    'R_AIR',
    'SEA_LEVEL_DENSITY',
    'SEA_LEVEL_PRESSURE',
    'SEA_LEVEL_TEMPERATURE',
    'isa_density',
    'isa_pressure',
    'isa_temperature',
    'total_pressure',
    'total_temperature',
]

R_AIR = 287.05287  # specific gas constant of dry air [J/(kg K)]
GAMMA_AIR = 1.4  # ratio of specific heats of ambient air [-]
G0 = 9.80665  # standard gravity [m/s^2]
SEA_LEVEL_TEMPERATURE = 288.15  # [K]
SEA_LEVEL_PRESSURE = 101325.0  # [Pa]
SEA_LEVEL_DENSITY = SEA_LEVEL_PRESSURE / (R_AIR * SEA_LEVEL_TEMPERATURE)  # [kg/m^3]
LAPSE_RATE = 0.0065  # troposphere lapse rate [K/m]
TROPOPAUSE_M = 11000.0  # [m]
_T11 = SEA_LEVEL_TEMPERATURE - LAPSE_RATE * TROPOPAUSE_M  # [K]
_TROPO_EXPONENT = G0 / (R_AIR * LAPSE_RATE)  # g0 / (R L) [-]
_P11 = SEA_LEVEL_PRESSURE * (_T11 / SEA_LEVEL_TEMPERATURE) ** _TROPO_EXPONENT


def isa_temperature(altitude_m: ArrayLike) -> np.ndarray:
    """Static temperature [K] at geopotential altitude ``altitude_m`` [m] (valid to 20 km)."""
    h = np.asarray(altitude_m, dtype=float)
    return np.where(h < TROPOPAUSE_M, SEA_LEVEL_TEMPERATURE - LAPSE_RATE * h, _T11)


def isa_pressure(altitude_m: ArrayLike) -> np.ndarray:
    """Static pressure [Pa] at geopotential altitude ``altitude_m`` [m] (valid to 20 km).

    The stratospheric branch (exponential decay above the tropopause) is evaluated only
    where it applies.
    """
    h = np.asarray(altitude_m, dtype=float)
    t = SEA_LEVEL_TEMPERATURE - LAPSE_RATE * np.minimum(h, TROPOPAUSE_M)
    p = SEA_LEVEL_PRESSURE * (t / SEA_LEVEL_TEMPERATURE) ** _TROPO_EXPONENT
    strato = h >= TROPOPAUSE_M
    if strato.any():
        p = np.where(strato, _P11 * np.exp(-G0 * (h - TROPOPAUSE_M) / (R_AIR * _T11)), p)
    return p


def isa_density(altitude_m: ArrayLike) -> np.ndarray:
    """Static density [kg/m^3] at geopotential altitude ``altitude_m`` [m]."""
    return isa_pressure(altitude_m) / (R_AIR * isa_temperature(altitude_m))


def total_temperature(static_temperature_k: ArrayLike, mach: ArrayLike) -> np.ndarray:
    """Stagnation temperature [K] from static temperature [K] and flight Mach number [-]."""
    m = np.asarray(mach, dtype=float)
    return np.asarray(static_temperature_k, dtype=float) * (1.0 + 0.5 * (GAMMA_AIR - 1.0) * m * m)


def total_pressure(static_pressure_pa: ArrayLike, mach: ArrayLike) -> np.ndarray:
    """Stagnation pressure [Pa] from static pressure [Pa] and flight Mach number [-]."""
    m = np.asarray(mach, dtype=float)
    ratio = 1.0 + 0.5 * (GAMMA_AIR - 1.0) * m * m
    return np.asarray(static_pressure_pa, dtype=float) * ratio ** (GAMMA_AIR / (GAMMA_AIR - 1.0))
