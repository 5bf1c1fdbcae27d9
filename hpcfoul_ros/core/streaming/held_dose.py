"""Streaming Layer 1: held-signal intervals integrated in batches with Eq. (dose).

The per-sample tracker (:mod:`.tracker`) and the columnar bag replay (:mod:`.columnar`)
both reduce a stream of held input values to *intervals*: a duration ``dt_i`` [s] and
the values held at its start (airport, season, phase, altitude, Mach, N1). Neither
evaluates a dose rate itself: :class:`HeldDoseIntegrator` evaluates the one vectorised
dose-rate function :func:`hpcfoul_ros.core.chain.dose.dose_rate_kg_s` over a whole batch
of intervals (a flight, a bag chunk) and credits each increment to its phase.

Increments are added to the running totals one after the other, in stream order
(:func:`accumulate_mg`), exactly as a per-sample loop would, so where a batch is cut
(touchdown, checkpoint, a dose read, a chunk boundary) never changes a single bit of
the result.
"""

from __future__ import annotations

import numpy as np

from ..chain.dose import dose_rate_kg_s
from ..chain.engine_flow import MassFlowModel
from ..chain.environment import SEASONS, EnvironmentSet
from ..chain.flight_profile import PHASES, FlightProfile
from ..chain.parameters import EngineParameters
from ..units import MG_PER_KG

__all__ = ['PHASE_INDEX', 'HeldDoseIntegrator', 'accumulate_mg', 'add_phase_doses']

#: Phase name -> index in :data:`~hpcfoul_ros.core.chain.flight_profile.PHASES`.
PHASE_INDEX: dict[str, int] = {p: i for i, p in enumerate(PHASES)}
_N_SEASONS = len(SEASONS)


def accumulate_mg(start: float, increments: np.ndarray) -> float:
    """``start + inc_0 + inc_1 + ...`` added strictly left to right [mg].

    Parameters
    ----------
    start : float
        Running total before the batch [mg].
    increments : numpy.ndarray
        Interval doses in stream order [mg].

    Returns
    -------
    float
        The new running total [mg], bit-identical to a per-sample ``total += inc`` loop
        (``numpy.add.accumulate`` is sequential; ``sum`` would be pairwise).
    """
    if increments.size == 0:
        return start
    buf = np.empty(increments.size + 1)
    buf[0] = start
    buf[1:] = increments
    return float(np.add.accumulate(buf)[-1])


def add_phase_doses(phase_dose_mg: dict[str, float], phase_idx: np.ndarray,
                    increments: np.ndarray) -> None:
    """Add each increment to its phase's running total, in stream order, in place.

    Parameters
    ----------
    phase_dose_mg : dict
        Phase name -> dose so far [mg]; updated.
    phase_idx : numpy.ndarray
        Index in ``PHASES`` of the phase held at the start of each interval.
    increments : numpy.ndarray
        Interval doses [mg], same length.
    """
    if increments.size == 0:
        return
    first = int(phase_idx[0])
    if (phase_idx == first).all():
        name = PHASES[first]
        phase_dose_mg[name] = accumulate_mg(phase_dose_mg[name], increments)
        return
    for k in np.unique(phase_idx).tolist():
        name = PHASES[k]
        phase_dose_mg[name] = accumulate_mg(phase_dose_mg[name], increments[phase_idx == k])


class HeldDoseIntegrator:
    """Dose of held-signal intervals by Eq. (dose), one vectorised call per batch.

    Parameters
    ----------
    engine : EngineParameters
        Transmission factors and bypass ratio.
    environments : EnvironmentSet
        Airports; ``airport_idx`` below indexes ``environments.codes()``.
    profile : FlightProfile
        Source of the default Mach of a phase where no Mach is held.
    flow : MassFlowModel
        Any mass-flow model (surrogate, user deck, a subclass): all take this path.

    Attributes
    ----------
    airports : list of str
        Airport codes in index order.
    airport_index : dict
        Airport code -> index.
    """

    def __init__(self, engine: EngineParameters, environments: EnvironmentSet,
                 profile: FlightProfile, flow: MassFlowModel) -> None:
        self.engine = engine
        self.environments = environments
        self.profile = profile
        self.flow = flow
        self.airports: list[str] = environments.codes()
        self.airport_index: dict[str, int] = {c: i for i, c in enumerate(self.airports)}

    def rates_kg_s(self, airport_idx: np.ndarray, season_idx: np.ndarray,
                   phase_idx: np.ndarray, altitude_m: np.ndarray, mach: np.ndarray,
                   n1_pct: np.ndarray) -> np.ndarray:
        """Dose rate of each interval's held values [kg/s].

        Parameters
        ----------
        airport_idx, season_idx, phase_idx : numpy.ndarray of int
            Held airport (index in :attr:`airports`), season (index in ``SEASONS``) and
            phase (index in ``PHASES``).
        altitude_m : numpy.ndarray
            Held altitude [m above the airport].
        mach : numpy.ndarray
            Held Mach [-]; NaN where none is held (the phase's profile value is used,
            :meth:`FlightProfile.default_mach`).
        n1_pct : numpy.ndarray
            Held N1 [% of reference].

        Returns
        -------
        numpy.ndarray
            :func:`~hpcfoul_ros.core.chain.dose.dose_rate_kg_s` of each interval [kg/s].
        """
        missing = np.isnan(mach)
        if missing.any():
            mach = mach.copy()
            for k in np.unique(phase_idx[missing]).tolist():
                sel = missing & (phase_idx == k)
                mach[sel] = self.profile.default_mach(PHASES[k], altitude_m[sel])
        group = airport_idx * _N_SEASONS + season_idx
        g0 = int(group[0])
        airports = self.environments.airports
        if (group == g0).all():
            env = airports[self.airports[g0 // _N_SEASONS]]
            return dose_rate_kg_s(self.engine, self.flow, env, g0 % _N_SEASONS, altitude_m,
                                  mach, n1_pct)
        rate = np.empty(altitude_m.size)
        for g in np.unique(group).tolist():
            sel = group == g
            env = airports[self.airports[g // _N_SEASONS]]
            rate[sel] = dose_rate_kg_s(self.engine, self.flow, env, g % _N_SEASONS,
                                       altitude_m[sel], mach[sel], n1_pct[sel])
        return rate

    def interval_doses_mg(self, airport_idx: np.ndarray, season_idx: np.ndarray,
                          phase_idx: np.ndarray, altitude_m: np.ndarray, mach: np.ndarray,
                          n1_pct: np.ndarray, dt_s: np.ndarray) -> np.ndarray:
        """Dose of each interval, ``rate * dt * MG_PER_KG`` [mg].

        Parameters are those of :meth:`rates_kg_s` plus ``dt_s``, each interval's
        duration [s]. Returns an empty array for no intervals.

        Notes
        -----
        One summand of Eq. (dose) in the paper per interval (zero-order hold).
        """
        if dt_s.size == 0:
            return np.empty(0)
        rate = self.rates_kg_s(airport_idx, season_idx, phase_idx, altitude_m, mach, n1_pct)
        return rate * dt_s * MG_PER_KG
