"""Layer 1: HPC inlet particle dose, Eq. (dose) of the paper.

Paper: "A Forward Model for Route- and Season-Dependent High-Pressure Compressor
Efficiency Deterioration in Turbofan Engines", Sec. 3.1 (HPC Inlet Particle Dose),
Eq. (dose):

``C_HPC,in = beta_F beta_L sum_i (m_core,i / rho_air,i) C_p(a, s, z_i) dt_i``,

with ``m_core = m_total / (1 + BPR)`` and ``rho_air`` the ISA density at ``z_i``
(Sec. 2.4 for the transmission factors ``beta_F``, ``beta_L``).

:func:`dose_rate_kg_s` is the one implementation of the summand: vectorised over
samples, for any mass-flow model (the surrogate, a user deck, a subclass). Every dose
in the product -- the profile path (:func:`flight_dose`), the streaming tracker and the
columnar bag replay -- is a sum of its values times held durations.

Integration rule, shared by the profile path and the streaming integrator:
the inputs are held signals, each interval ``[t_i, t_i+1)`` is integrated at the
rate of the values held at its start (zero-order hold, left end point), and
its dose is credited to the phase held at its start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..units import MG_PER_KG
from .atmosphere import isa_density
from .engine_flow import MassFlowModel, SurrogateMassFlow
from .environment import AirportEnvironment
from .flight_profile import PHASES, FlightProfile
from .parameters import EngineParameters

__all__ = ['FlightDose', 'dose_rate_kg_s', 'flight_dose', 'integrate_held',
           'transmitted_core_fraction']



def transmitted_core_fraction(engine: EngineParameters) -> float:
    """``beta_F beta_L / (1 + BPR)``: share of the total flow's dust reaching the HPC [-].

    Parameters
    ----------
    engine : EngineParameters
        Its ``transmission`` holds ``fan_transmission`` (beta_F) [-],
        ``lpc_transmission`` (beta_L) [-] and ``bypass_ratio`` (BPR) [-].

    Notes
    -----
    The constant factor of Eq. (dose) in the paper, with ``m_core = m_total/(1+BPR)``.
    """
    tr = engine.transmission
    return tr.fan_transmission * tr.lpc_transmission / (1.0 + tr.bypass_ratio)


def dose_rate_kg_s(engine: EngineParameters, flow: MassFlowModel, airport: AirportEnvironment,
                   season: str | int, altitude_m: ArrayLike, mach: ArrayLike,
                   n1_pct: ArrayLike) -> np.ndarray:
    """Instantaneous HPC inlet dose rate [kg/s], the summand of Eq. (dose).

    Parameters
    ----------
    engine : EngineParameters
        Transmission factors and bypass ratio (:func:`transmitted_core_fraction`).
    flow : MassFlowModel
        Any model with ``total_flow_kg_s(altitude_m, mach, n1_pct)`` [kg/s].
    airport : AirportEnvironment
        Concentration profile ``C_p(a, s, z)`` [kg/m^3].
    season : str or int
        Season name (DJF, MAM, JJA, SON) or its index in ``SEASONS``.
    altitude_m : array_like
        Height above the airport [m]; the ISA density and the mass flow are taken at
        this altitude, the concentration at this height of the airport's profile.
    mach : array_like
        Flight Mach number [-].
    n1_pct : array_like
        Low-pressure spool speed [% of reference].

    Returns
    -------
    numpy.ndarray
        ``beta_F beta_L m_total / ((1 + BPR) rho_air) C_p`` [kg/s], broadcast shape of
        the inputs; 0 above the profile top.

    Notes
    -----
    Eq. (dose) in the paper (its summand without ``dt_i``). Vectorised: one call per
    batch of samples costs a few numpy operations, whatever the batch size.
    """
    h = np.asarray(altitude_m, dtype=float)
    total = flow.total_flow_kg_s(h, mach, n1_pct)
    return (transmitted_core_fraction(engine) * total / isa_density(h)
            * airport.concentration(season, h))


def integrate_held(time_s: ArrayLike, rate_kg_s: ArrayLike, phase: list[str],
                   ) -> dict[str, float]:
    """Zero-order-hold integral of ``rate_kg_s`` per phase [kg] (the rule in the module doc).

    Parameters
    ----------
    time_s : array_like
        Sample times [s], increasing.
    rate_kg_s : array_like
        Dose rate at each sample [kg/s] (:func:`dose_rate_kg_s`).
    phase : list of str
        Phase held from each sample on.

    Returns
    -------
    dict
        Phase name -> dose [kg] of the intervals that start in that phase.

    Notes
    -----
    The sum of Eq. (dose) in the paper with ``dt_i = t_i+1 - t_i``.
    """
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
    """Dose of one flight: total and per phase [kg]; the ``*_mg`` views are for the edges."""

    airport: str
    season: str
    dose_kg: float
    phases_kg: dict[str, float]

    @property
    def dose_mg(self) -> float:
        """Total dose [mg] (edge view, :data:`~..units.MG_PER_KG`)."""
        return self.dose_kg * MG_PER_KG

    @property
    def phases_mg(self) -> dict[str, float]:
        """Dose per phase [mg] (edge view)."""
        return {k: v * MG_PER_KG for k, v in self.phases_kg.items()}


def flight_dose(engine: EngineParameters, airport: AirportEnvironment, season: str,
                profile: FlightProfile, *, flow: MassFlowModel | None = None,
                period_s: float = 1.0) -> FlightDose:
    """Per-flight HPC inlet dose of one return flight at ``airport`` in ``season``.

    Parameters
    ----------
    engine : EngineParameters
        Engine (transmission factors, bypass ratio, mass-flow surrogate parameters).
    airport : AirportEnvironment
        Airport profile and taxi times.
    season : str
        DJF, MAM, JJA or SON.
    profile : FlightProfile
        Return-flight profile (paper Table flight_profile).
    flow : MassFlowModel, optional
        Mass-flow model; default the surrogate of ``engine.mass_flow``.
    period_s : float
        Sampling period of the profile [s] (1 s, as a flight data recorder logs).

    Returns
    -------
    FlightDose
        Total and per-phase dose [kg].

    Notes
    -----
    Eq. (dose) in the paper, integrated with the same hold rule as the live node.
    """
    flow = flow or SurrogateMassFlow(engine.mass_flow)
    s = profile.sample(airport, period_s)
    rate = dose_rate_kg_s(engine, flow, airport, season, s.altitude_m, s.mach, s.n1_pct)
    phases = integrate_held(s.time_s, rate, s.phase)
    return FlightDose(airport.code, season, float(sum(phases.values())), phases)
