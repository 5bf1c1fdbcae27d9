"""One engine's HPC fouling as a NASA ProgPy ``PrognosticsModel`` (docs/design.md s.8).

Time is counted in flights (one ProgPy time unit = one flight cycle). The state
is the 8 per-blade deposit masses of the first four stages and ``log_exposure``,
the log of a multiplier on the nominal per-flight HPC inlet dose (a slow random
walk). The physics is the core chain kernel (Layers 2-4), called, never copied:
:meth:`next_state` applies one flight of dose ``exp(log_exposure) * dose_kg``
through the kernel's deposition step and :meth:`output` reads ``delta_eta``
from the kernel's performance read-out. A wash is a state jump
(:meth:`HpcFoulingPrognosticsModel.wash`).

The model is vectorised (``is_vectorized``): every method accepts a state
container whose rows hold many samples, so ProgPy's particle filter propagates
all particles in one kernel call.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from progpy import PrognosticsModel

from ..core.chain.deposition import washed_deposit
from ..core.chain.parameters import EngineParameters
from ..core.constants import N_DEPOSITION_STAGES
from ..core.drivers.model import ChainModel
from ..core.drivers.threshold import wash_due
from ..core.errors import HpcFoulError, check_range
from ..core.streaming.settings import TrackerConfig

__all__ = [
    'DEFAULT_EXPOSURE_WALK_SD',
    'DEFAULT_THRESHOLD_DELTA_ETA',
    'MASS_STATES',
    'HpcFoulingPrognosticsModel',
    'KernelAdapter',
]

N_STAGES = N_DEPOSITION_STAGES  # stages with deposition (core.constants)
MASS_STATES = tuple([f'stator_kg_{j}' for j in range(1, N_STAGES + 1)]
                    + [f'rotor_kg_{j}' for j in range(1, N_STAGES + 1)])
# Node default of ``wash_threshold_delta_eta`` (docs/design.md s.8), from its one place.
DEFAULT_THRESHOLD_DELTA_ETA = TrackerConfig.wash_threshold_delta_eta
# Random-walk sd of log_exposure per flight [-]. Assumption: the exposure level of
# an engine (route mix, dust climate, flow differences) drifts slowly; 0.002 per
# flight is 4 % over 400 flights (one year at 1-2 cycles/day), small against the
# prior spread, so the filter can follow a real drift without forgetting the
# history it learned from. Range for sensitivity: 0.0005-0.005 (docs/prognostics.md).
DEFAULT_EXPOSURE_WALK_SD = 0.002


class KernelAdapter:
    """The Layers 2-4 kernel as this package uses it: step and read-out on (E, 4) arrays.

    The single place where the prognostics package touches the chain; it calls
    :meth:`ChainKernel.step` (Eqs. stator, clip, rotor, throughdose) and
    :meth:`ChainModel.performance` (Eqs. fprogress, bridge, chi_*, fouled_*, etaHPC).
    """

    def __init__(self, engine: EngineParameters | None = None,
                 chain: ChainModel | None = None) -> None:
        self.chain = chain or ChainModel(engine)
        k = self.chain.constants
        self.stator_saturation_kg = np.asarray(k.stator_saturation_kg, float)
        self.rotor_saturation_kg = np.asarray(k.rotor_saturation_kg, float)
        self.delta_eta_inf = float(self.chain.delta_eta_inf)

    def step(self, stator_kg: np.ndarray, rotor_kg: np.ndarray, dose_kg: np.ndarray,
             ) -> tuple[np.ndarray, np.ndarray]:
        """One flight for every row: new (stator, rotor) per-blade masses [kg], (E, 4)."""
        s = np.array(np.asarray(stator_kg, float).T, order='C')
        r = np.array(np.asarray(rotor_kg, float).T, order='C')
        self.chain.kernel.step(s, r, np.asarray(dose_kg, float).reshape(-1))
        return s.T, r.T

    def delta_eta(self, stator_kg: np.ndarray, rotor_kg: np.ndarray) -> np.ndarray:
        """eta_HPC - eta_clean (<= 0) of every row [-], shape (E,)."""
        return self.chain.performance(stator_kg, rotor_kg).delta_eta


def _as_rows(v: Any) -> np.ndarray:
    return np.atleast_1d(np.asarray(v, dtype=float))


class HpcFoulingPrognosticsModel(PrognosticsModel):
    """HPC fouling of one engine for ProgPy's simulation, estimators and predictors.

    Inputs: ``dose_kg``, the nominal per-flight HPC inlet dose [kg].
    States: ``stator_kg_1..4``, ``rotor_kg_1..4`` per-blade deposit masses [kg] and
    ``log_exposure`` [-] (the flight's actual dose is ``exp(log_exposure) * dose_kg``).
    Output: ``delta_eta`` = eta_HPC - eta_clean [-] (negative when fouled).
    Event: ``wash_due`` when ``delta_eta <= -wash_threshold_delta_eta``
    (:func:`hpcfoul_ros.core.drivers.threshold.wash_due`, the one definition).

    Parameters (keyword arguments, ProgPy style)
    --------------------------------------------
    engine : EngineParameters, optional
        Engine parameter set (default: the shipped CFM56-7B-like engine).
    wash_threshold_delta_eta : float
        Efficiency loss at which a wash is due [-], default 0.0025.
    process_noise : dict
        Per-flight sd of each state's random walk; masses 0 (the deposition is the
        physics), ``log_exposure`` :data:`DEFAULT_EXPOSURE_WALK_SD`.
    measurement_noise : dict
        sd of a measured ``delta_eta`` [-]; 1e-3 (gas-path analysis scatter, docs/design.md s.8).

    Notes
    -----
    Eqs. (stator), (clip), (rotor), (throughdose) advance the masses, Eqs. (fprogress),
    (bridge), (chi_eta), (chi_zeta), (fouled_*), (Tout), (etaHPC) give the output; both
    through :class:`KernelAdapter`. ``dt`` is a whole number of flights; ``dt = k``
    applies k flights of the same dose.
    """

    inputs = ['dose_kg']  # noqa: RUF012 - ProgPy reads these class attributes
    states = [*MASS_STATES, 'log_exposure']  # noqa: RUF012
    outputs = ['delta_eta']  # noqa: RUF012
    events = ['wash_due']  # noqa: RUF012
    is_vectorized = True
    default_parameters = {  # noqa: RUF012
        'x0': {**{k: 0.0 for k in MASS_STATES}, 'log_exposure': 0.0},
        'process_noise': {**{k: 0.0 for k in MASS_STATES},
                          'log_exposure': DEFAULT_EXPOSURE_WALK_SD},
        'measurement_noise': {'delta_eta': 1e-3},
        'wash_threshold_delta_eta': DEFAULT_THRESHOLD_DELTA_ETA,
    }

    def __init__(self, engine: EngineParameters | None = None,
                 kernel: KernelAdapter | None = None, **kwargs: Any) -> None:
        self.kernel = kernel or KernelAdapter(engine)
        super().__init__(**kwargs)
        thr = check_range('wash_threshold_delta_eta', self['wash_threshold_delta_eta'], 0.0,
                          1.0, low_inclusive=False)
        if thr >= -self.kernel.delta_eta_inf:
            # Reachable only asymptotically: every forecast would run to the horizon.
            raise HpcFoulError(f'wash_threshold_delta_eta: {thr:g} is outside the valid '
                               f'range (0, {-self.kernel.delta_eta_inf:g}) (the asymptotic '
                               'loss, Sec. 4.3)')

    # -- state layout -------------------------------------------------------------------
    @staticmethod
    def split(x: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(stator (E, 4), rotor (E, 4), log_exposure (E,)) views of a state container."""
        m = np.asarray(x.matrix, dtype=float)
        return m[:N_STAGES].T, m[N_STAGES:2 * N_STAGES].T, m[2 * N_STAGES]

    def join(self, stator_kg: np.ndarray, rotor_kg: np.ndarray, log_exposure: np.ndarray):
        """A state container from (E, 4), (E, 4), (E,) arrays."""
        return self.StateContainer(np.vstack([stator_kg.T, rotor_kg.T,
                                              np.atleast_2d(log_exposure)]))

    # -- ProgPy model equations -----------------------------------------------------------
    def next_state(self, x: Any, u: Any, dt: float):
        """Apply ``dt`` flights (whole number; <= 0: none) of dose exp(log_exposure)*dose_kg."""
        n = int(round(float(dt)))
        if abs(float(dt) - n) > 1e-9:
            raise HpcFoulError(f'dt: {dt!r} is outside the valid range: a whole number of '
                               'flights')
        s, r, le = self.split(x)
        if n <= 0:  # no flight (ProgPy probes next_state with a non-positive dt)
            return self.join(s.copy(), r.copy(), le.copy())
        dose = _as_rows(u['dose_kg']) * np.exp(le)
        for _ in range(n):
            s, r = self.kernel.step(s, r, dose)
        return self.join(s, r, le.copy())

    def output(self, x: Any):
        s, r, _ = self.split(x)
        return self.OutputContainer(np.atleast_2d(self.kernel.delta_eta(s, r)))

    def event_state(self, x: Any) -> dict[str, Any]:
        """``wash_due`` progress: 1 clean, 0 at the threshold loss (linear in the loss)."""
        s, r, _ = self.split(x)
        loss = -self.kernel.delta_eta(s, r)
        es = np.clip(1.0 - loss / self['wash_threshold_delta_eta'], 0.0, 1.0)
        return {'wash_due': es if es.size > 1 else float(es[0])}

    def threshold_met(self, x: Any) -> dict[str, Any]:
        s, r, _ = self.split(x)
        met = wash_due(self.kernel.delta_eta(s, r), self['wash_threshold_delta_eta'])
        return {'wash_due': met if met.size > 1 else bool(met[0])}

    # -- washes ---------------------------------------------------------------------------
    def wash(self, x: Any, recovery_fraction: float):
        """The state after a wash: every blade keeps ``1 - recovery_fraction`` of its deposit.

        The same rule as :meth:`HpcFoulingModel.wash` (the node's ``~/record_wash``).
        """
        frac = check_range('wash_recovery_fraction', recovery_fraction, 0.0, 1.0)
        s, r, le = self.split(x)
        return self.join(washed_deposit(s, frac), washed_deposit(r, frac), le.copy())

    @staticmethod
    def wash_matrix(recovery_fraction: float) -> np.ndarray:
        """The wash as the linear map x -> A x on the 9-state vector (for Gaussian filters)."""
        keep = washed_deposit(1.0, check_range('wash_recovery_fraction', recovery_fraction,
                                               0.0, 1.0))
        return np.diag([keep] * (2 * N_STAGES) + [1.0])

    def initial_state(self, stator_kg: Any = None, rotor_kg: Any = None,
                      log_exposure: float = 0.0):
        """A single-sample state container (clean engine by default)."""
        s = np.zeros((1, N_STAGES)) if stator_kg is None else np.asarray([stator_kg], float)
        r = np.zeros((1, N_STAGES)) if rotor_kg is None else np.asarray([rotor_kg], float)
        if not math.isfinite(log_exposure):
            raise HpcFoulError(f'log_exposure: {log_exposure!r} is not finite')
        return self.join(s, r, np.array([log_exposure]))
