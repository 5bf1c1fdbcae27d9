"""Fleet-scale chain: the state of E engines advanced one flight per call (issue 6).

:class:`Fleet` holds the stage-major state of E engines, advances all of them with the
one Layers 2-4 kernel (:class:`~hpcfoul_ros.core.chain.kernel.ChainKernel`, paper Eqs.
stator .. etaHPC), tracks the first-crossing milestones N25..N90 on the fly with
:class:`~.scenarios.MilestoneTracker` (memory independent of the number of flights) and
optionally keeps the per-flight history. The single-engine path
(:meth:`HpcFoulingModel.advance`) runs the same kernel with E = 1, so both give the
same numbers.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..chain.kernel import DEFAULT_BLOCK, ChainKernel
from ..chain.parameters import EngineParameters
from ..errors import HpcFoulError, check_finite_array, check_range
from .model import N_STAGES, ChainModel, EngineState, Performance
from .scenarios import MILESTONE_LEVELS, MilestoneTracker

__all__ = ['DEFAULT_BLOCK', 'MILESTONE_LEVELS', 'Fleet', 'FleetSummary']

@dataclass(frozen=True)
class FleetSummary:
    """Per-engine result of a fleet run (arrays over engines)."""

    cycles: int
    stator_kg: np.ndarray  # (E, 4) per blade
    rotor_kg: np.ndarray  # (E, 4) per blade
    eta_hpc: np.ndarray  # (E,)
    delta_eta: np.ndarray  # (E,)
    d_overall: np.ndarray  # (E,)
    milestones: np.ndarray  # (E, L) first cycle with d_overall >= level/100, 0 if never
    levels: tuple[int, ...]
    inlet_dose_kg: np.ndarray  # (E,)
    exit_dose_kg: np.ndarray  # (E,)


class Fleet:
    """E engines of one parameter set advanced together, one flight per :meth:`step`.

    Parameters
    ----------
    n_engines : int
        Number of engines E.
    engine : EngineParameters, optional
        Parameter set (default: the shipped engine); ignored when ``chain`` is given.
    chain : ChainModel, optional
        Reuse an existing chain.
    history : bool
        Keep every flight's state and read-out (memory grows with the number of
        flights); without it memory is constant.
    levels : sequence of int
        Milestone levels n [%]: first cycle with d_overall >= n/100 (docs/design.md s.3).
    stator_kg, rotor_kg : array_like, optional
        Initial per-blade masses (E, 4) [kg]; default clean.
    block : int
        Engines per numpy pass (cache blocking).

    Notes
    -----
    Milestones are detected while stepping by :class:`~.scenarios.MilestoneTracker`
    (the same detector as :func:`~.scenarios.milestones` on a full history).
    """

    def __init__(self, n_engines: int, engine: EngineParameters | None = None, *,
                 chain: ChainModel | None = None, history: bool = False,
                 levels: Sequence[int] = MILESTONE_LEVELS,
                 stator_kg: np.ndarray | None = None, rotor_kg: np.ndarray | None = None,
                 block: int = DEFAULT_BLOCK) -> None:
        if isinstance(n_engines, bool) or not isinstance(n_engines, (int, np.integer)) \
                or n_engines < 1:
            raise HpcFoulError(f'n_engines: expected an integer >= 1, got {n_engines!r}')
        self.n_engines = int(n_engines)
        self.chain = chain or ChainModel(engine)
        self._tracker = MilestoneTracker(self.n_engines, levels)
        self.levels = self._tracker.levels
        block = min(int(check_range('block', block, 1, 1e9)), self.n_engines)
        self.kernel = (self.chain.kernel if block == self.chain.kernel.block
                       else ChainKernel(self.chain.engine, block=block))
        E = self.n_engines
        self._s = self._initial('stator_kg', stator_kg, self.chain.constants.stator_saturation_kg)
        self._r = self._initial('rotor_kg', rotor_kg, self.chain.constants.rotor_saturation_kg)
        self.cycles = 0
        self.inlet_dose_kg = np.zeros(E)
        self.exit_dose_kg = np.zeros(E)
        self.eta_hpc = np.empty(E)
        self._exit = np.empty(E)
        self.f = np.empty((N_STAGES, E))
        self.d = np.empty((N_STAGES, E))
        self.delta_eta = np.empty(E)
        self.d_overall = np.empty(E)
        self._refresh()
        self._tracker.observe(self.d_overall)
        self._history: dict[str, list[np.ndarray]] | None = (
            {k: [] for k in ('stator_kg', 'rotor_kg', 'exit_kg', 'eta_hpc', 'delta_eta',
                             'd_overall')} if history else None)

    def _initial(self, name: str, value: np.ndarray | None, saturation: np.ndarray) -> np.ndarray:
        if value is None:
            return np.zeros((N_STAGES, self.n_engines))
        arr = check_finite_array(name, value, 0.0)
        if arr.shape != (self.n_engines, N_STAGES):
            raise HpcFoulError(f'{name}: expected shape ({self.n_engines}, {N_STAGES}), '
                               f'got {arr.shape}')
        if np.any(arr > saturation * (1 + 1e-9)):
            raise HpcFoulError(f'{name}: a blade mass exceeds its saturation mass M_inf '
                               '(Table depcap)')
        return np.ascontiguousarray(arr.T)

    @classmethod
    def from_states(cls, states: Sequence[EngineState], engine: EngineParameters | None = None,
                    **kwargs) -> Fleet:
        """A fleet starting from single-engine states (cycles must agree)."""
        if not states:
            raise HpcFoulError('states: expected at least one engine state')
        cyc = {int(s.cycles) for s in states}
        if len(cyc) != 1:
            raise HpcFoulError('states: every engine state must have the same cycles count')
        fl = cls(len(states), engine, stator_kg=np.array([s.stator_kg for s in states]),
                 rotor_kg=np.array([s.rotor_kg for s in states]), **kwargs)
        fl.cycles = cyc.pop()
        fl.inlet_dose_kg[:] = [s.inlet_dose_kg for s in states]
        fl.exit_dose_kg[:] = [s.exit_dose_kg for s in states]
        return fl

    # -- state views ---------------------------------------------------------------------
    @property
    def stator_kg(self) -> np.ndarray:
        """Per-blade stator masses (E, 4) [kg] (a read-only view of the state)."""
        v = self._s.T
        v.flags.writeable = False
        return v

    @property
    def rotor_kg(self) -> np.ndarray:
        """Per-blade rotor masses (E, 4) [kg] (a read-only view of the state)."""
        v = self._r.T
        v.flags.writeable = False
        return v

    @property
    def milestones(self) -> np.ndarray:
        """(E, L): first cycle with d_overall >= level/100, 0 if not yet reached."""
        return self._tracker.milestones

    def performance(self) -> Performance:
        """f, d (E, 4), eta_hpc, delta_eta, d_overall (E,) of the current state."""
        return Performance(self.f.T.copy(), self.d.T.copy(), self.eta_hpc.copy(),
                           self.delta_eta.copy(), self.d_overall.copy())

    # -- stepping ------------------------------------------------------------------------
    def _refresh(self) -> None:
        self.kernel.performance(self._s, self._r, self.eta_hpc, self.f, self.d, self.delta_eta)
        self.kernel.d_overall_of(self.delta_eta, out=self.d_overall)

    def step(self, dose_kg: np.ndarray | float) -> None:
        """Apply one flight to every engine.

        Parameters
        ----------
        dose_kg : array_like or float
            HPC inlet dose of this flight per engine, shape (E,) or a scalar [kg],
            finite and >= 0.
        """
        dose = np.asarray(dose_kg, dtype=float)
        if dose.ndim == 0:
            dose = np.full(self.n_engines, float(dose))
        if dose.shape != (self.n_engines,):
            raise HpcFoulError(f'dose_kg: expected shape ({self.n_engines},), got {dose.shape}')
        lo, hi = dose.min(), dose.max()
        if not (lo >= 0.0 and np.isfinite(hi)):
            bad = int(np.flatnonzero(~np.isfinite(dose) | (dose < 0))[0])
            raise HpcFoulError(f'dose_kg: engine {bad} = {dose[bad]!r} is outside the valid '
                               'range [0, inf) (finite)')
        k = self.kernel
        hist = self._history
        exit_all = self._exit if hist is None else np.empty(self.n_engines)
        k.advance(self._s, self._r, dose, exit_all, self.eta_hpc, self.f, self.d,
                  self.delta_eta)
        self.exit_dose_kg += exit_all
        self.inlet_dose_kg += dose
        k.d_overall_of(self.delta_eta, out=self.d_overall)
        self.cycles += 1
        self._tracker.update(self.d_overall)
        if hist is not None:
            hist['stator_kg'].append(self._s.T.copy())
            hist['rotor_kg'].append(self._r.T.copy())
            hist['exit_kg'].append(exit_all)
            hist['eta_hpc'].append(self.eta_hpc.copy())
            hist['delta_eta'].append(self.delta_eta.copy())
            hist['d_overall'].append(self.d_overall.copy())

    def run(self, doses_kg: np.ndarray | Iterable[np.ndarray],
            progress: object | None = None) -> FleetSummary:
        """Apply a dose sequence: (E, N) array, or an iterable of (E,) per-flight arrays [kg].

        ``progress``, if given, has an ``update(n)`` method called once per flight
        (e.g. a tqdm bar). Returns :meth:`summary`.
        """
        if isinstance(doses_kg, np.ndarray):
            arr = np.asarray(doses_kg, dtype=float)
            if arr.ndim != 2 or arr.shape[0] != self.n_engines:
                raise HpcFoulError(f'doses_kg: expected shape ({self.n_engines}, N), '
                                   f'got {arr.shape}')
            flights: Iterable[np.ndarray] = (arr[:, n] for n in range(arr.shape[1]))
        else:
            flights = doses_kg
        for dose in flights:
            self.step(dose)
            if progress is not None:
                progress.update(1)
        return self.summary()

    def wash(self, recovery_fraction: float = 1.0,
             engines: np.ndarray | Sequence[int] | None = None) -> np.ndarray:
        """Remove ``recovery_fraction`` of the deposit of the selected engines (all by default).

        Returns the mass removed per selected engine [kg]. Milestones already reached
        keep their first-crossing cycle.
        """
        frac = check_range('wash_recovery_fraction', recovery_fraction, 0.0, 1.0)
        removed = self.kernel.wash(self._s, self._r, frac, engines)
        self._refresh()
        return removed

    # -- results -------------------------------------------------------------------------
    def summary(self) -> FleetSummary:
        """Current per-engine state, read-out and milestones (copies)."""
        return FleetSummary(self.cycles, self._s.T.copy(), self._r.T.copy(),
                            self.eta_hpc.copy(), self.delta_eta.copy(), self.d_overall.copy(),
                            self._tracker.milestones, self.levels, self.inlet_dose_kg.copy(),
                            self.exit_dose_kg.copy())

    def history(self) -> dict[str, np.ndarray]:
        """Per-flight arrays since construction, keyed as :meth:`ChainModel.run` keys them.

        ``stator_kg``, ``rotor_kg`` (E, N, 4) per blade [kg]; ``exit_kg`` [kg],
        ``eta_hpc``, ``delta_eta``, ``d_overall`` (E, N). (``f`` and ``d`` are not kept;
        :meth:`ChainModel.performance` of the stored masses gives them.) Only with
        ``history=True``.
        """
        if self._history is None:
            raise HpcFoulError('history: this fleet was created with history=False')
        h = self._history
        n = len(h['eta_hpc'])
        out = {}
        for key, vals in h.items():
            if key in ('stator_kg', 'rotor_kg'):
                out[key] = (np.stack(vals, axis=1) if n
                            else np.empty((self.n_engines, 0, N_STAGES)))
            else:
                out[key] = np.stack(vals, axis=1) if n else np.empty((self.n_engines, 0))
        return out

    def states(self) -> list[EngineState]:
        """Each engine's state as an :class:`EngineState` (washes are not itemised)."""
        return [EngineState(self.cycles, self._s[:, e].tolist(), self._r[:, e].tolist(),
                            float(self.inlet_dose_kg[e]), float(self.exit_dose_kg[e]))
                for e in range(self.n_engines)]
