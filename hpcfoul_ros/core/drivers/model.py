"""The chain model: Layers 2-4 on a deposition state, for one engine or many.

Paper: "A Forward Model for Route- and Season-Dependent High-Pressure Compressor
Efficiency Deterioration in Turbofan Engines", Eqs. (stator) .. (etaHPC), evaluated by
the one kernel :class:`~hpcfoul_ros.core.chain.kernel.ChainKernel`.
:class:`ChainModel` holds one parameter set and its kernel, for engine-major (E, 4)
arrays and whole dose sequences. :class:`EngineState` is one engine's state as plain,
serialisable data (SI) and :class:`HpcFoulingModel` advances it flight by flight through
the kernel with E = 1 (what the node, replay and the CLI use).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..chain.kernel import ChainKernel
from ..chain.parameters import EngineParameters, default_engine
from ..constants import N_DEPOSITION_STAGES
from ..errors import HpcFoulError, check_finite_array, check_range
from ..units import MG_PER_KG

__all__ = ['ChainModel', 'EngineState', 'FlightResult', 'HpcFoulingModel', 'Performance']

N_STAGES = N_DEPOSITION_STAGES  # stages with deposition (core.constants)


@dataclass(frozen=True)
class Performance:
    """Layers 2-4 read-out of a deposition state (arrays over leading engine axes)."""

    f: np.ndarray  # normalised deposition, (..., 4)
    d: np.ndarray  # deterioration driver, (..., 4)
    eta_hpc: np.ndarray  # overall fouled isentropic efficiency, (...)
    delta_eta: np.ndarray  # eta_hpc - eta_clean (<= 0), (...)
    d_overall: np.ndarray  # delta_eta / delta_eta_inf in [0, 1], (...)


class ChainModel:
    """Layers 2-4 for one engine parameter set, over engine-major (E, 4) arrays.

    A thin view of :class:`~hpcfoul_ros.core.chain.kernel.ChainKernel` (``.kernel``) for
    callers holding (..., 4) arrays and whole dose sequences.

    Parameters
    ----------
    engine : EngineParameters, optional
        Parameter set (default: the shipped engine).
    """

    def __init__(self, engine: EngineParameters | None = None) -> None:
        self.engine = engine or default_engine()
        self.kernel = ChainKernel(self.engine)
        self.constants = self.kernel.constants
        self.eta_clean = self.kernel.eta_clean
        self.delta_eta_inf = self.kernel.delta_eta_inf

    def performance(self, stator_kg: np.ndarray, rotor_kg: np.ndarray) -> Performance:
        """f, d, overall efficiency and normalised deterioration of a state.

        Parameters
        ----------
        stator_kg, rotor_kg : numpy.ndarray
            Per-blade masses, shape (..., 4) [kg].

        Returns
        -------
        Performance
            ``f``, ``d`` (..., 4) [-]; ``eta_hpc``, ``delta_eta``, ``d_overall`` (...) [-].
        """
        s = np.asarray(stator_kg, float)
        lead = s.shape[:-1]
        sm = np.ascontiguousarray(s.reshape(-1, N_STAGES).T)
        rm = np.ascontiguousarray(np.asarray(rotor_kg, float).reshape(-1, N_STAGES).T)
        f = np.empty_like(sm)
        d = np.empty_like(sm)
        delta = np.empty(sm.shape[1])
        eta = self.kernel.performance(sm, rm, None, f, d, delta)
        return Performance(f.T.reshape(lead + (N_STAGES,)), d.T.reshape(lead + (N_STAGES,)),
                           eta.reshape(lead), delta.reshape(lead),
                           self.kernel.d_overall_of(delta).reshape(lead))

    def run(self, doses_kg: np.ndarray, stator_kg: np.ndarray | None = None,
            rotor_kg: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Apply a dose sequence to each engine and record every flight.

        Parameters
        ----------
        doses_kg : numpy.ndarray
            Shape (E, N): engine e's inlet dose on flight n [kg].
        stator_kg, rotor_kg : numpy.ndarray, optional
            Initial per-blade masses (E, 4) [kg]; default clean.

        Returns
        -------
        dict
            ``stator_kg``, ``rotor_kg`` (E, N, 4) per blade [kg]; ``exit_kg`` (E, N) [kg];
            ``eta_hpc``, ``delta_eta``, ``d_overall`` (E, N) [-]; ``f``, ``d`` (E, N, 4) [-].
        """
        doses = np.atleast_2d(np.asarray(doses_kg, dtype=float))
        n_eng, n_fl = doses.shape
        s, r = self.kernel.clean_state(n_eng)
        if stator_kg is not None:
            s[...] = np.asarray(stator_kg, float).T
        if rotor_kg is not None:
            r[...] = np.asarray(rotor_kg, float).T
        hist_s = np.empty((n_eng, n_fl, N_STAGES))
        hist_r = np.empty_like(hist_s)
        exit_kg = np.empty((n_eng, n_fl))
        col = np.empty(n_eng)
        for n in range(n_fl):
            col[:] = doses[:, n]
            self.kernel.step(s, r, col, col)
            hist_s[:, n] = s.T
            hist_r[:, n] = r.T
            exit_kg[:, n] = col
        perf = self.performance(hist_s, hist_r)
        return {'stator_kg': hist_s, 'rotor_kg': hist_r, 'exit_kg': exit_kg,
                'eta_hpc': perf.eta_hpc, 'delta_eta': perf.delta_eta,
                'd_overall': perf.d_overall, 'f': perf.f, 'd': perf.d}


@dataclass(frozen=True)
class FlightResult:
    """One applied flight (cycle) and the state it left, in SI.

    Attributes
    ----------
    cycle : int
        Flights applied so far [-].
    dose_kg, exit_dose_kg : float
        HPC inlet dose of the flight and the dose leaving stage 4 [kg].
    stator_kg, rotor_kg : tuple of float
        Per-blade masses of the four stages [kg].
    f, d : tuple of float
        Normalised deposition and deterioration driver per stage [-].
    eta_hpc, delta_eta, d_overall : float
        Overall efficiency, its change from clean, normalised deterioration [-].

    The ``*_mg`` properties are the milligram views the edges (diagnostics keys, CSV,
    CLI tables) print, via the one conversion constant :data:`~..units.MG_PER_KG`.
    """

    cycle: int
    dose_kg: float
    exit_dose_kg: float
    stator_kg: tuple[float, ...]  # per blade
    rotor_kg: tuple[float, ...]  # per blade
    f: tuple[float, ...]
    d: tuple[float, ...]
    eta_hpc: float
    delta_eta: float
    d_overall: float

    @property
    def dose_mg(self) -> float:
        """HPC inlet dose of the flight [mg] (edge view)."""
        return self.dose_kg * MG_PER_KG

    @property
    def exit_dose_mg(self) -> float:
        """Dose leaving stage 4 [mg] (edge view)."""
        return self.exit_dose_kg * MG_PER_KG

    @property
    def stator_mg(self) -> tuple[float, ...]:
        """Per-blade stator masses [mg] (edge view)."""
        return tuple(x * MG_PER_KG for x in self.stator_kg)

    @property
    def rotor_mg(self) -> tuple[float, ...]:
        """Per-blade rotor masses [mg] (edge view)."""
        return tuple(x * MG_PER_KG for x in self.rotor_kg)


@dataclass
class EngineState:
    """One engine's fouling state as plain data (what the state file stores).

    Masses per blade [kg]; doses [kg]. ``captured_kg`` + ``exit_dose_kg`` equals
    ``inlet_dose_kg`` (mass conservation) less what washes removed.
    """

    cycles: int = 0
    stator_kg: list[float] = field(default_factory=lambda: [0.0] * N_STAGES)
    rotor_kg: list[float] = field(default_factory=lambda: [0.0] * N_STAGES)
    inlet_dose_kg: float = 0.0
    exit_dose_kg: float = 0.0
    washed_kg: float = 0.0
    washes: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {'cycles': self.cycles, 'stator_kg': list(self.stator_kg),
                'rotor_kg': list(self.rotor_kg), 'inlet_dose_kg': self.inlet_dose_kg,
                'exit_dose_kg': self.exit_dose_kg, 'washed_kg': self.washed_kg,
                'washes': [dict(w) for w in self.washes]}

    @classmethod
    def from_dict(cls, data: Any, model: ChainModel | None = None) -> EngineState:
        """Validate and build a state; ``model`` bounds the masses by saturation."""
        if not isinstance(data, dict):
            raise HpcFoulError('engine state: expected a mapping')
        try:
            cycles = data['cycles']
            stator = check_finite_array('engine state.stator_kg', data['stator_kg'], 0.0)
            rotor = check_finite_array('engine state.rotor_kg', data['rotor_kg'], 0.0)
            inlet = check_range('engine state.inlet_dose_kg', data['inlet_dose_kg'], 0.0)
            exit_ = check_range('engine state.exit_dose_kg', data['exit_dose_kg'], 0.0)
            washed = check_range('engine state.washed_kg', data.get('washed_kg', 0.0), 0.0)
            washes = data.get('washes', [])
        except KeyError as err:
            raise HpcFoulError(f'engine state: missing field {err.args[0]}') from err
        if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 0:
            raise HpcFoulError(f'engine state.cycles: expected an integer >= 0, got {cycles!r}')
        if stator.shape != (N_STAGES,) or rotor.shape != (N_STAGES,):
            raise HpcFoulError(f'engine state.stator_kg/rotor_kg: expected {N_STAGES} values each')
        if model is not None:
            k = model.constants
            tol = 1e-9
            if np.any(stator > k.stator_saturation_kg * (1 + tol)) or np.any(
                    rotor > k.rotor_saturation_kg * (1 + tol)):
                raise HpcFoulError('engine state: a blade mass exceeds its saturation mass '
                                   'M_inf (Table depcap)')
        if not isinstance(washes, list):
            raise HpcFoulError('engine state.washes: expected a list')
        return cls(cycles, stator.tolist(), rotor.tolist(), inlet, exit_, washed,
                   [dict(w) for w in washes])


class HpcFoulingModel:
    """One engine: apply flights and washes to an :class:`EngineState`."""

    def __init__(self, engine: EngineParameters | None = None,
                 state: EngineState | None = None, chain: ChainModel | None = None) -> None:
        self.chain = chain or ChainModel(engine)
        self.state = state or EngineState()
        self._perf_cache: tuple[Any, ...] | None = None  # (chain, state key, Performance)

    @property
    def engine(self) -> EngineParameters:
        return self.chain.engine

    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The state as stage-major (4, 1) arrays [kg] for the kernel."""
        return (np.array(self.state.stator_kg, float).reshape(N_STAGES, 1),
                np.array(self.state.rotor_kg, float).reshape(N_STAGES, 1))

    def _store(self, s: np.ndarray, r: np.ndarray) -> None:
        self.state.stator_kg = s[:, 0].tolist()
        self.state.rotor_kg = r[:, 0].tolist()

    def performance(self) -> Performance:
        """Layers 2-4 read-out of the current state.

        The result is cached against the state's contents (and the chain), so the
        many read-outs between two flights (diagnostics at 1 Hz, services) cost a
        tuple comparison instead of a full stack; the arrays returned are copies.
        """
        key = (tuple(self.state.stator_kg), tuple(self.state.rotor_kg))
        cached = self._perf_cache
        if cached is None or cached[0] is not self.chain or cached[1] != key:
            s, r = self._arrays()
            cached = self._read_out(s, r, key, None)
        p = cached[2]
        return Performance(p.f.copy(), p.d.copy(), p.eta_hpc, p.delta_eta, p.d_overall)

    def _read_out(self, s: np.ndarray, r: np.ndarray, key: tuple[Any, ...],
                  dose_kg: np.ndarray | None) -> tuple[Any, ...]:
        """Kernel read-out of (4, 1) arrays (after one flight of ``dose_kg`` if given)."""
        f = np.empty((N_STAGES, 1))
        d = np.empty((N_STAGES, 1))
        de = np.empty(1)
        kern = self.chain.kernel
        if dose_kg is None:
            eta = kern.performance(s, r, None, f, d, de)
        else:
            eta = kern.advance(s, r, dose_kg, dose_kg, None, f, d, de)[1]
            key = (tuple(s[:, 0].tolist()), tuple(r[:, 0].tolist()))
        delta = float(de[0])
        cached = (self.chain, key, Performance(f[:, 0], d[:, 0], float(eta[0]), delta,
                                               float(kern.d_overall_of(de)[0])))
        self._perf_cache = cached
        return cached

    def result(self, dose_kg: float = 0.0, exit_dose_kg: float = 0.0) -> FlightResult:
        """The current state as a :class:`FlightResult` for the last cycle.

        Parameters
        ----------
        dose_kg, exit_dose_kg : float
            The last flight's inlet and exit dose to report [kg].

        Returns
        -------
        FlightResult
            Cycle count, state [kg] and read-out [-].
        """
        p = self.performance()
        return FlightResult(
            self.state.cycles, dose_kg, exit_dose_kg,
            tuple(self.state.stator_kg), tuple(self.state.rotor_kg),
            tuple(p.f.tolist()), tuple(p.d.tolist()), float(p.eta_hpc),
            float(p.delta_eta), float(p.d_overall))

    def advance(self, dose_kg: float) -> FlightResult:
        """Apply one flight through the kernel (E = 1); the state is kept on error.

        Parameters
        ----------
        dose_kg : float
            HPC inlet dose of the flight [kg], finite and >= 0.

        Returns
        -------
        FlightResult
            The flight and the state it left.
        """
        dose_kg = check_range('dose_kg', dose_kg, 0.0)
        s, r = self._arrays()
        c = np.array([dose_kg])
        key = self._read_out(s, r, (), c)[1]  # one kernel pass: flight, then read-out
        self.state.stator_kg, self.state.rotor_kg = list(key[0]), list(key[1])
        self.state.cycles += 1
        self.state.inlet_dose_kg += dose_kg
        self.state.exit_dose_kg += float(c[0])
        return self.result(dose_kg, float(c[0]))

    def captured_kg(self) -> float:
        """Total mass on all blades of the four stages [kg]."""
        s, r = self._arrays()
        return float(self.chain.kernel.captured_kg(s, r)[0])

    def wash(self, recovery_fraction: float = 1.0, stamp_ns: int | None = None) -> float:
        """Remove ``recovery_fraction`` of every blade's deposit; returns the mass removed [kg]."""
        frac = check_range('wash_recovery_fraction', recovery_fraction, 0.0, 1.0)
        s, r = self._arrays()
        removed = float(self.chain.kernel.wash(s, r, frac)[0])
        self._store(s, r)
        self.state.washed_kg += removed
        entry: dict[str, Any] = {'cycle': self.state.cycles, 'recovery_fraction': frac,
                                 'removed_mg': removed * MG_PER_KG}  # state-file field (edge)
        if stamp_ns is not None:
            entry['stamp_ns'] = int(stamp_ns)
        self.state.washes.append(entry)
        return removed
