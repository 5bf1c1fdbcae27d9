"""Layer 1: HPC inlet particle dose, Eq. (dose).

``C_HPC,in = beta_F beta_L sum_i (m_core,i / rho_air,i) C_p(a, s, z_i) dt_i``.

Integration rule, shared by the profile path and the streaming integrator:
the inputs are held signals, each interval ``[t_i, t_i+1)`` is integrated at the
rate of the values held at its start (zero-order hold, left end point), and
its dose is credited to the phase held at its start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .atmosphere import isa_density
from .engine_flow import MassFlowModel, SurrogateMassFlow
from .environment import AirportEnvironment
from .flight_profile import PHASES, FlightProfile
from .parameters import EngineParameters

__all__ = ['FlightDose', 'dose_rate_kg_s', 'flight_dose', 'integrate_held']

KG_TO_MG = 1e6


def dose_rate_kg_s(engine: EngineParameters, flow: MassFlowModel, airport: AirportEnvironment,
                   season: str | int, altitude_m: ArrayLike, mach: ArrayLike,
                   n1_pct: ArrayLike) -> np.ndarray:
    """Instantaneous HPC inlet dose rate [kg/s], the summand of Eq. (dose).

    Parameters
    ----------
    altitude_m : array_like
        Height above the airport [m]; the ISA density and the mass flow are taken at
        this altitude, the concentration at this height of the airport's profile.
    mach : array_like
        Flight Mach number [-].
    n1_pct : array_like
        Low-pressure spool speed [% of reference].
    """
    tr = engine.transmission
    core = flow.total_flow_kg_s(altitude_m, mach, n1_pct) / (1.0 + tr.bypass_ratio)
    return (tr.fan_transmission * tr.lpc_transmission * core / isa_density(altitude_m)
            * airport.concentration(season, altitude_m))


def integrate_held(time_s: ArrayLike, rate_kg_s: ArrayLike, phase: list[str],
                   ) -> dict[str, float]:
    """Zero-order-hold integral of ``rate_kg_s`` per phase [kg] (the rule in the module doc)."""
    t = np.asarray(time_s, dtype=float)
    contrib = np.asarray(rate_kg_s, dtype=float)[:-1] * np.diff(t)
    out: dict[str, float] = {}
    names = np.asarray(phase[:-1])
    for name in PHASES:
        mask = names == name
        if mask.any():
            out[name] = float(contrib[mask].sum())
    return out


@dataclass(frozen=True)
class FlightDose:
    """Dose of one flight: total and per phase [mg]."""

    airport: str
    season: str
    dose_mg: float
    phases_mg: dict[str, float]


def flight_dose(engine: EngineParameters, airport: AirportEnvironment, season: str,
                profile: FlightProfile, *, flow: MassFlowModel | None = None,
                period_s: float = 1.0) -> FlightDose:
    """Per-flight HPC inlet dose of one return flight at ``airport`` in ``season``.

    The profile is sampled every ``period_s`` (1 s, as a flight data recorder logs)
    and integrated with the same hold rule as the live node.
    """
    flow = flow or SurrogateMassFlow(engine.mass_flow)
    s = profile.sample(airport, period_s)
    rate = dose_rate_kg_s(engine, flow, airport, season, s.altitude_m, s.mach, s.n1_pct)
    phases = {k: v * KG_TO_MG for k, v in integrate_held(s.time_s, rate, s.phase).items()}
    return FlightDose(airport.code, season, float(sum(phases.values())), phases)
