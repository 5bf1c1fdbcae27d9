"""Fleet-scale chain: Layers 2-4 for many engines per numpy pass (issue 6).

:class:`FleetKernel` is the fused, allocation-free form of one flight of the
chain (Eqs. stator, clip, rotor, throughdose, fprogress, bridge, chi_eta,
chi_zeta, fouled_*, Tout, etaHPC) on a block of engines; :class:`Fleet` holds
the state of E engines, advances all of them one flight per call, tracks the
first-crossing milestones N25..N90 on the fly (memory independent of the
number of flights) and optionally keeps the per-flight history.

Results equal the single-engine path (:meth:`HpcFoulingModel.advance`) to
round-off: masses and eta_HPC to ~1e-15 relative, ``d_overall`` to ~1e-13
absolute (it is a difference of two efficiencies near 0.9 divided by 0.00325).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..chain.parameters import EngineParameters
from ..errors import HpcFoulError, check_finite_array, check_range
from .model import N_STAGES, ChainModel, EngineState, Performance
from .scenarios import MILESTONE_LEVELS

__all__ = ['DEFAULT_BLOCK', 'MILESTONE_LEVELS', 'Fleet', 'FleetKernel', 'FleetSummary',
           'SeasonWindowDoses']

DEFAULT_BLOCK = 16384  # engines per pass; ~30 work vectors of <= 128 KiB each


class FleetKernel:
    """Precomputed constants and work buffers for one flight on a block of engines.

    State arrays use the stage-major layout (4, B): row j is stage j+1 of every
    engine in the block, so every ufunc runs on a contiguous vector.

    Parameters
    ----------
    chain : ChainModel
        Parameter set (its Layer-2 constants, bridge exponent, chi and stacking baseline).
    block : int
        Largest number of engines per call (work-buffer length).

    Notes
    -----
    Layer 2 follows :func:`deposition_step` operation by operation (Eqs. stator, clip,
    rotor, throughdose; the stator increment n_s (M - m_s)(1 - exp(-C/n_s tau)) written
    with expm1), so the state matches it to the last bit.
    Layers 3-4 are fused algebraically, not approximated:

    - Eq. (chi_eta)/(fouled_eta): eta'*_j = C_eta - (C_eta - 1)(1 + (chi_eta,inf - 1) d_j)
      = 1 + b_j d_j with b_j = -(C_eta - 1)(chi_eta,inf,j - 1); likewise zeta'*_j = 1 + a_j d_j
      (Eqs. chi_zeta, fouled_zeta), psi'*_j = zeta'*_j eta'*_j (Eq. fouled_psi).
    - Eq. (Tout): T_j+1 = T_j + dt0_j zeta'*_j, dt0_j = zeta_0,j U_j^2 / (2 c_p).
    - pi_j = B_j^(gamma/(gamma-1)) with B_j = 1 + p0_j psi'*_j / T_j, p0_j = psi_0,j U_j^2/(2 c_p),
      so Eq. (etaHPC) needs no power at all: (prod pi)^((gamma-1)/gamma) = prod B_j and
      eta = T_t25 (prod B_j - 1) / (T_10 - T_t25).
    - Stages 5-9 are clean, so with x = T_5: T_k = x + c_k and B_k = (x + c_k + p0_k)/(x + c_k);
      their product is a fixed rational function of the stage-5 inlet temperature, and
      T_10 = x + sum_k dt0_k. Numerators and denominators are multiplied separately and
      divided once.
    """

    def __init__(self, chain: ChainModel, block: int = DEFAULT_BLOCK) -> None:
        self.block = int(check_range('block', block, 1, 1e9))
        e = chain.engine
        k = chain.constants
        self.n_stages = N_STAGES
        # Layer 2 constants (as floats, so scalar-array ufuncs stay float64).
        self.ns = [float(x) for x in k.stator_count]
        self.nr = [float(x) for x in k.rotor_count]
        self.ms_inf = [float(x) for x in k.stator_saturation_kg]
        self.mr_inf = [float(x) for x in k.rotor_saturation_kg]
        self.neg_kernel = [-float(x) for x in k.kernel_scale_kg]
        self.gamma_rs = float(k.rotor_stator_ratio)
        # Eq. (fprogress): f = ns/M m_s + nr/M m_r.
        self.f_s = [float(a / m) for a, m in zip(k.stator_count, k.model_saturation_kg)]
        self.f_r = [float(a / m) for a, m in zip(k.rotor_count, k.model_saturation_kg)]
        self.beta = float(e.bridge.exponent)
        base = e.stacking
        cp = base.cp_j_kg_k
        half_u2 = 0.5 * np.asarray(base.blade_speed_m_s, float) ** 2
        zeta0 = np.asarray(base.zeta0, float)
        eta0 = np.asarray(base.eta0, float)
        dt0 = zeta0 * half_u2 / cp
        p0 = base.psi0 * half_u2 / cp
        chi_e = e.deterioration.chi_eta_inf
        chi_z = e.deterioration.chi_zeta_inf
        a = -(2.0 / zeta0 - 1.0) * (chi_z - 1.0)
        b = -(1.0 / eta0 - 1.0) * (chi_e - 1.0)
        K = N_STAGES
        self.dt0 = dt0[:K].tolist()
        self.dt0_a = (dt0[:K] * a[:K]).tolist()
        self.p0 = p0[:K].tolist()
        self.p0_a = (p0[:K] * a[:K]).tolist()
        self.b = b[:K].tolist()
        self.t25 = float(base.t25_k)
        c = np.concatenate([[0.0], np.cumsum(dt0[K:])[:-1]])  # T_k - T_5, clean stages
        self.clean_den = c.tolist()
        self.clean_num = (c + p0[K:]).tolist()
        self.clean_rise = float(dt0[K:].sum())  # T_10 - T_5
        self._alloc(self.block)
        clean = self._clean_eta()
        self.eta_clean = clean
        self.delta_eta_inf = float(chain.delta_eta_inf)

    def _alloc(self, n: int) -> None:
        self.c = np.empty(n)
        self.t = np.empty(n)
        self.a = np.empty(n)
        self.u = np.empty(n)
        self.f = np.empty((N_STAGES, n))
        self.d = np.empty((N_STAGES, n))
        self.temp = np.empty(n)
        self.num = np.empty(n)
        self.den = np.empty(n)

    def _clean_eta(self) -> float:
        z = np.zeros((N_STAGES, 1))
        eta = np.empty(1)
        self.performance(z, z, eta)
        return float(eta[0])

    def deposition(self, s: np.ndarray, r: np.ndarray, dose_kg: np.ndarray) -> np.ndarray:
        """Advance stage-major states ``s``, ``r`` (4, B) in place by one flight.

        Returns the dose leaving stage 4, (B,) [kg] (a view of a work buffer).
        Eqs. (stator), (clip), (rotor), (throughdose), same operations as
        :func:`hpcfoul_ros.core.chain.deposition.deposition_step`.
        """
        n = dose_kg.shape[0]
        c, t, a = self.c[:n], self.t[:n], self.a[:n]
        c[...] = dose_kg
        for j in range(N_STAGES):
            ns, ms_inf = self.ns[j], self.ms_inf[j]
            m_s = s[j]
            np.divide(c, self.neg_kernel[j], out=t)          # -C_j / (n_s tau)
            np.expm1(t, out=t)
            np.subtract(m_s, ms_inf, out=a)                  # Eq. (stator) minus m_s:
            a *= ns                                          # n_s (M - m_s)(1 - exp(.))
            a *= t
            np.maximum(a, 0.0, out=a)                        # Eq. (clip)
            np.minimum(a, c, out=a)
            c -= a
            a /= ns
            m_s += a
            nr = self.nr[j]
            m_r = r[j]
            np.multiply(m_s, self.gamma_rs, out=a)           # Eq. (rotor)
            np.minimum(a, self.mr_inf[j], out=a)
            a -= m_r
            a *= nr
            np.maximum(a, 0.0, out=a)
            np.minimum(a, c, out=a)
            c -= a                                           # Eq. (throughdose)
            a /= nr
            m_r += a
        return c

    def performance(self, s: np.ndarray, r: np.ndarray, eta: np.ndarray,
                    f: np.ndarray | None = None, d: np.ndarray | None = None) -> None:
        """Overall eta_HPC of stage-major states (4, B) into ``eta`` (B,).

        ``f`` and ``d`` (4, B), when given, receive f_j and d_j; otherwise work buffers
        are used. Eqs. (fprogress), (bridge), (chi_*), (fouled_*), (Tout), (etaHPC); see
        the class Notes for the algebra.
        """
        n = eta.shape[0]
        f = self.f[:, :n] if f is None else f
        d = self.d[:, :n] if d is None else d
        t, u, temp = self.t[:n], self.u[:n], self.temp[:n]
        num, den = self.num[:n], self.den[:n]
        for j in range(N_STAGES):
            fj, dj = f[j], d[j]
            np.multiply(s[j], self.f_s[j], out=fj)           # Eq. (fprogress)
            np.multiply(r[j], self.f_r[j], out=t)
            fj += t
            np.minimum(fj, 1.0, out=fj)
            with np.errstate(divide='ignore'):
                np.log(fj, out=dj)                           # Eq. (bridge): f ** beta*
            dj *= self.beta
            np.exp(dj, out=dj)
        # Stage 1: T_1 = T_t25 (a scalar).
        self._stage(0, d[0], None, temp, num, den, t, u)
        for j in range(1, N_STAGES):
            self._stage(j, d[j], temp, temp, num, den, t, u)
        x = temp  # T_5, inlet of the first clean stage
        np.add(x, self.clean_rise - self.t25, out=eta)       # (T_10 - T_t25)
        for cn, cd in zip(self.clean_num, self.clean_den):
            np.add(x, cn, out=t)
            num *= t
            if cd == 0.0:
                den *= x
            else:
                np.add(x, cd, out=t)
                den *= t
        num /= den                                           # prod B_j
        num -= 1.0
        num *= self.t25
        np.divide(num, eta, out=eta)                         # Eq. (etaHPC)

    def _stage(self, j: int, dj: np.ndarray, temp_in: np.ndarray | None, temp_out: np.ndarray,
               num: np.ndarray, den: np.ndarray, t: np.ndarray, u: np.ndarray) -> None:
        # zeta'*: dt = dt0 (1 + a d); psi'* p0 = p0 (1 + a d)(1 + b d); B = (T + p0 psi'*)/T.
        np.multiply(dj, self.p0_a[j], out=t)
        t += self.p0[j]
        np.multiply(dj, self.b[j], out=u)
        u += 1.0
        t *= u                                               # p0 psi'*
        if temp_in is None:
            t += self.t25
            np.multiply(t, 1.0 / self.t25, out=num)
            den.fill(1.0)
            np.multiply(dj, self.dt0_a[j], out=u)
            np.add(u, self.dt0[j] + self.t25, out=temp_out)
            return
        t += temp_in
        num *= t
        den *= temp_in
        np.multiply(dj, self.dt0_a[j], out=u)
        u += self.dt0[j]
        np.add(temp_in, u, out=temp_out)                     # Eq. (Tout)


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
        Milestone levels n [%]: first cycle with d_overall >= n/100 (DESIGN.md s.3).
    stator_kg, rotor_kg : array_like, optional
        Initial per-blade masses (E, 4) [kg]; default clean.
    block : int
        Engines per numpy pass (cache blocking).

    Notes
    -----
    Milestones are detected while stepping: each engine carries the threshold of its
    lowest level not yet reached, so a flight costs one comparison for all engines
    and the rare crossings are resolved for the few engines concerned. Because
    the levels are increasing, the first crossing of a higher level can never come
    before that of a lower one, so this equals :func:`scenarios.milestones` on the
    full history.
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
        lv = [int(check_range('levels', x, 0, 100, low_inclusive=False)) for x in levels]
        if lv != sorted(set(lv)):
            raise HpcFoulError(f'levels: expected strictly increasing values in (0, 100], '
                               f'got {list(levels)!r}')
        self.levels = tuple(lv)
        self._thresholds = np.array([x / 100.0 for x in lv] + [np.inf])
        self.kernel = FleetKernel(self.chain, min(int(block), self.n_engines))
        E = self.n_engines
        self._s = self._initial('stator_kg', stator_kg, self.chain.constants.stator_saturation_kg)
        self._r = self._initial('rotor_kg', rotor_kg, self.chain.constants.rotor_saturation_kg)
        self.cycles = 0
        self.inlet_dose_kg = np.zeros(E)
        self.exit_dose_kg = np.zeros(E)
        self.eta_hpc = np.empty(E)
        self.f = np.empty((N_STAGES, E))
        self.d = np.empty((N_STAGES, E))
        self._refresh()
        self.delta_eta = self.eta_hpc - self.kernel.eta_clean
        self.d_overall = self.delta_eta / self.kernel.delta_eta_inf
        self._milestones = np.zeros((E, len(lv)), dtype=np.int64)
        self._next = np.zeros(E, dtype=np.int64)  # index of the lowest level not reached
        self._next_thr = np.full(E, self._thresholds[0])
        self._update_milestones()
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
        return self._milestones.copy()

    def performance(self) -> Performance:
        """f, d (E, 4), eta_hpc, delta_eta, d_overall (E,) of the current state."""
        return Performance(self.f.T.copy(), self.d.T.copy(), self.eta_hpc.copy(),
                           self.delta_eta.copy(), self.d_overall.copy())

    # -- stepping ------------------------------------------------------------------------
    def _blocks(self) -> Iterable[slice]:
        B = self.kernel.block
        return (slice(a, min(a + B, self.n_engines)) for a in range(0, self.n_engines, B))

    def _refresh(self) -> None:
        k = self.kernel
        for sl in self._blocks():
            k.performance(self._s[:, sl], self._r[:, sl], self.eta_hpc[sl],
                          self.f[:, sl], self.d[:, sl])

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
        exit_all = np.empty(self.n_engines) if hist is not None else None
        for sl in self._blocks():
            s, r = self._s[:, sl], self._r[:, sl]
            c = k.deposition(s, r, dose[sl])
            self.exit_dose_kg[sl] += c
            if exit_all is not None:
                exit_all[sl] = c
            k.performance(s, r, self.eta_hpc[sl], self.f[:, sl], self.d[:, sl])
        self.inlet_dose_kg += dose
        np.subtract(self.eta_hpc, k.eta_clean, out=self.delta_eta)
        np.divide(self.delta_eta, k.delta_eta_inf, out=self.d_overall)
        self.cycles += 1
        self._update_milestones()
        if hist is not None:
            hist['stator_kg'].append(self._s.T.copy())
            hist['rotor_kg'].append(self._r.T.copy())
            hist['exit_kg'].append(exit_all)
            hist['eta_hpc'].append(self.eta_hpc.copy())
            hist['delta_eta'].append(self.delta_eta.copy())
            hist['d_overall'].append(self.d_overall.copy())

    def _update_milestones(self) -> None:
        hit = self.d_overall >= self._next_thr
        if not hit.any():
            return
        idx = np.flatnonzero(hit)
        d = self.d_overall[idx]
        nxt = self._next[idx]
        thr = self._thresholds
        while True:
            reached = d >= thr[nxt]
            if not reached.any():
                break
            rows, cols = idx[reached], nxt[reached]
            self._milestones[rows, cols] = self.cycles
            nxt[reached] += 1
        self._next[idx] = nxt
        self._next_thr[idx] = thr[nxt]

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
        sel = slice(None) if engines is None else np.asarray(engines, dtype=np.int64)
        k = self.chain.constants
        before = (k.stator_count @ self._s[:, sel] + k.rotor_count @ self._r[:, sel])
        self._s[:, sel] *= 1.0 - frac
        self._r[:, sel] *= 1.0 - frac
        after = (k.stator_count @ self._s[:, sel] + k.rotor_count @ self._r[:, sel])
        self._refresh()
        np.subtract(self.eta_hpc, self.kernel.eta_clean, out=self.delta_eta)
        np.divide(self.delta_eta, self.kernel.delta_eta_inf, out=self.d_overall)
        return before - after

    # -- results -------------------------------------------------------------------------
    def summary(self) -> FleetSummary:
        """Current per-engine state, read-out and milestones (copies)."""
        return FleetSummary(self.cycles, self._s.T.copy(), self._r.T.copy(),
                            self.eta_hpc.copy(), self.delta_eta.copy(), self.d_overall.copy(),
                            self._milestones.copy(), self.levels, self.inlet_dose_kg.copy(),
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


class SeasonWindowDoses:
    """Per-flight inlet doses of engines each flying its own season window (DESIGN.md s.3).

    Engine e starts in season ``start[e]`` and cycles DJF -> MAM -> JJA -> SON,
    ``flights_per_season`` flights each, with the return-flight dose of its airport
    in that season. Doses are produced one flight at a time, so a long horizon
    needs no (E, N) array.

    Parameters
    ----------
    dose_by_season_mg : array_like
        (E, 4) per-flight dose of each engine in each season, SEASONS order [mg].
    start : array_like of int
        (E,) index into SEASONS of each engine's first season.
    flights_per_season : int
        Flights per season (default 360 = 4 cycles/day x 90 days).
    """

    def __init__(self, dose_by_season_mg: np.ndarray, start: np.ndarray,
                 flights_per_season: int = 360) -> None:
        table = check_finite_array('dose_by_season_mg', dose_by_season_mg, 0.0)
        if table.ndim != 2 or table.shape[1] != 4:
            raise HpcFoulError(f'dose_by_season_mg: expected shape (E, 4), got {table.shape}')
        st = np.asarray(start)
        if st.shape != (table.shape[0],) or not np.issubdtype(st.dtype, np.integer) \
                or np.any((st < 0) | (st > 3)):
            raise HpcFoulError('start: expected one season index in 0..3 per engine')
        self.flights_per_season = int(check_range('flights_per_season', flights_per_season,
                                                  1, 1e7))
        self.table_kg = table * 1e-6
        self.start = st.astype(np.int64)
        self._rows = np.arange(table.shape[0])
        self._season = -1
        self._dose = np.empty(table.shape[0])

    @property
    def n_engines(self) -> int:
        return self.table_kg.shape[0]

    def season_index(self, flight: int) -> np.ndarray:
        """(E,) SEASONS index of 0-based ``flight`` for every engine."""
        return (self.start + flight // self.flights_per_season) % 4

    def dose_kg(self, flight: int) -> np.ndarray:
        """(E,) inlet dose of 0-based ``flight`` [kg] (a reused buffer; copy to keep)."""
        block = flight // self.flights_per_season
        if block != self._season:
            self._dose[:] = self.table_kg[self._rows, (self.start + block) % 4]
            self._season = block
        return self._dose

    def flights(self, n_flights: int, first: int = 0) -> Iterable[np.ndarray]:
        """Per-flight dose arrays for flights ``first .. first + n_flights - 1``."""
        for n in range(first, first + int(n_flights)):
            yield self.dose_kg(n)
