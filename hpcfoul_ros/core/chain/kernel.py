"""The Layers 2-4 kernel: one flight, and the efficiency read-out, for many engines in place.

Paper: "A Forward Model for Route- and Season-Dependent High-Pressure Compressor
Efficiency Deterioration in Turbofan Engines", Eqs. (stator), (clip), (rotor),
(throughdose), (fprogress) [Layer 2], (bridge), (chi_eta), (chi_zeta) [Layer 3],
(fouled_eta), (fouled_zeta), (fouled_psi), (Tout), (isentropic_relation), (etaHPC)
[Layer 4].

This is the only place the chain is evaluated flight by flight; the single-engine model,
the fleet, calibration, ``cycles_to_threshold`` and the prognostics model call it. State
arrays are stage-major: ``stator_kg`` and ``rotor_kg`` have shape (4, E) (row j = stage
j+1 of every engine, per-blade mass [kg]); doses and read-outs have shape (E,). One engine
is simply E = 1. Typical use::

    kernel = ChainKernel(engine)                 # constants, once per parameter set
    s, r = kernel.clean_state(n_engines)         # (4, E) zeros [kg]
    exit_kg = kernel.step(s, r, dose_kg)         # one flight, s and r updated in place
    loss = -kernel.delta_eta(s, r)               # (E,) efficiency loss [-]
    removed_kg = kernel.wash(s, r, 0.8)          # a wash is a jump of the state

Coefficients are obtained by calling the equation functions, never re-derived: Layer 2
is :func:`.deposition.deposit` itself; Eq. (fprogress) uses
:func:`.deposition.fprogress_coefficients`; Eq. (bridge) is
:func:`.bridge.deterioration_driver`; Layer 4 evaluates the fouled stage coefficients
returned by :func:`.bridge.correction_factors` and :func:`.stacking.fouled_coefficients`
at d = 0 and d = 1 (Eqs. chi_* and fouled_eta/zeta are affine in d, Eq. fouled_psi is their
product), scaled by :func:`.stacking.stage_temperature_scale_k`, and ends in
:func:`.stacking.isentropic_efficiency`. ``test/core/test_kernel.py`` checks the kernel
against a literal transcription of the equations.

Not thread-safe: a kernel owns work buffers; use one kernel per thread.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from fractions import Fraction

import numpy as np

from .bridge import correction_factors, deterioration_driver
from .deposition import DepositionConstants, deposit, normalised_deposition, washed_deposit
from .parameters import N_DEPOSITION_STAGES, EngineParameters
from .stacking import fouled_coefficients, stage_temperature_scale_k

__all__ = ['DEFAULT_BLOCK', 'ChainKernel']

_ONE = np.ones(1)


def _poly_product(roots_shift: list[Fraction]) -> list[Fraction]:
    """Coefficients (ascending) of prod_k (c_k + tau) in tau, exact."""
    out = [Fraction(1)]
    for ck in roots_shift:
        nxt = [Fraction(0)] * (len(out) + 1)
        for i, v in enumerate(out):
            nxt[i] += v * ck
            nxt[i + 1] += v
        out = nxt
    return out

DEFAULT_BLOCK = 16384  # engines per pass; ~12 work vectors of <= 128 KiB each
_N_WORK = 26  # t, f (4; row 1 is Layer-2 scratch) | d (4) | u, -, q, dv | pi (4) | tau (5) | x (4)


class ChainKernel:
    """Layers 2-4 of one parameter set (or one set per engine) over (4, E) state arrays.

    Parameters
    ----------
    engine : EngineParameters
        Parameter set: deposition, bridge exponent, deterioration and stacking baseline.
    block : int
        Engines per numpy pass (cache blocking); larger E is processed in blocks.
    constants : DepositionConstants, optional
        Layer-2 constants; default from ``engine.deposition``. Per-engine constants
        ((4, E) arrays, :meth:`DepositionConstants.per_engine`) fix E.
    exponent : float or numpy.ndarray, optional
        beta_star [-], default ``engine.bridge.exponent``; an (E,) array fixes E.

    Attributes
    ----------
    eta_clean : float
        eta_HPC of the clean engine (all f = 0) [-].
    eta_saturated : float
        eta_HPC with every fouled stage saturated (all f = 1) [-].
    delta_eta_inf : float
        eta_saturated - eta_clean [-] (negative).
    n_engines : int or None
        E fixed by per-engine constants, else None (any E).
    """

    n_stages = N_DEPOSITION_STAGES

    def __init__(self, engine: EngineParameters, *, block: int = DEFAULT_BLOCK,
                 constants: DepositionConstants | None = None,
                 exponent: float | np.ndarray | None = None) -> None:
        self.engine = engine
        self.constants = (DepositionConstants.from_parameters(engine.deposition)
                          if constants is None else constants)
        beta = engine.bridge.exponent if exponent is None else exponent
        self.exponent = float(beta) if np.ndim(beta) == 0 else np.asarray(beta, float)
        sizes = {np.shape(self.constants.stator_count)[1:], np.shape(self.exponent)}
        sizes.discard(())
        if len(sizes) > 1:
            raise ValueError(f'per-engine constants and exponent disagree on E: {sizes}')
        self.n_engines: int | None = sizes.pop()[0] if sizes else None
        self.block = int(block) if self.n_engines is None else self.n_engines
        if self.block < 1:
            raise ValueError(f'block: expected an integer >= 1, got {block!r}')
        self._layer4_coefficients()
        self._w = np.empty((_N_WORK, 0))
        self.eta_clean = self._eta0
        loss = np.empty(1)
        self.eta_saturated = float(self._eta_from_d(np.ones((self.n_stages, 1)), np.empty(1),
                                                    self._work(1), loss)[0])
        self.delta_eta_inf = float(loss[0])

    @classmethod
    def per_engine(cls, engines: Sequence[EngineParameters], repeat: int = 1) -> ChainKernel:
        """One kernel with a deposition set and bridge exponent per engine.

        Engine e uses ``engines[e // repeat]`` (each set repeated ``repeat`` times, e.g.
        for season windows); deterioration and stacking are those of ``engines[0]``.
        """
        engines = list(engines)
        k = DepositionConstants.per_engine([e.deposition for e in engines], repeat)
        beta = np.repeat([e.bridge.exponent for e in engines], repeat).astype(float)
        return cls(engines[0], constants=k, exponent=beta)

    # -- coefficients ----------------------------------------------------------------------
    def _layer4_coefficients(self) -> None:
        e = self.engine
        base = e.stacking
        K = self.n_stages
        chi_e, chi_z = correction_factors(e.deterioration, np.array([[0.0] * K, [1.0] * K]))
        zeta, psi, eta = fouled_coefficients(base, chi_e, chi_z)  # (2, 9): d = 0, d = 1
        scale = stage_temperature_scale_k(base)
        dt = zeta * scale  # stage temperature rise, Eq. (Tout) [K]
        p = psi * scale  # isentropic rise psi U^2/(2 c_p), Eq. (isentropic_relation) [K]
        # Fouled stage j: dt_j(d) = dt0 + dt1 d and p_j(d) = p0 (1 + a d)(1 + q d), because
        # zeta'(d), eta'(d) are affine in d and psi' = zeta' eta' (Eq. fouled_psi).
        a = zeta[1, :K] / zeta[0, :K] - 1.0
        q = eta[1, :K] / eta[0, :K] - 1.0
        p0 = p[0, :K]
        t0 = self.engine.stacking.t25_k + np.concatenate([[0.0], np.cumsum(dt[0, :K - 1])])
        self._t25 = float(base.t25_k)
        self._dt1 = (dt[1, :K] - dt[0, :K]).tolist()
        self._pc1 = (p0 * (a + q)).tolist()  # p_j(d) - p0 = d (pc1 + pc2 d)
        self._pc2 = (p0 * a * q).tolist()
        self._p0 = p0.tolist()
        self._t0 = t0.tolist()  # clean stage inlet temperatures T0_j [K]
        self._b0 = (t0 + p0).tolist()
        # Clean stages: with tau = T_5 - T0_5, B_k = (x + cn_k) / (x + cd_k), x = T0_5 + tau.
        # prod_k B_k(x) / B_k(x0) - 1 = tau H(tau) / G(tau), polynomials with exact
        # (rational) coefficients from the float constants, G(0) = 1.
        F = Fraction
        x0 = F(float(t0[-1])) + F(float(dt[0, K - 1]))
        c = [F(0)]
        for v in dt[0, K:-1]:
            c.append(c[-1] + F(float(v)))
        num = _poly_product([x0 + ck + F(float(pk)) for ck, pk in zip(c, p[0, K:])])
        den = _poly_product([x0 + ck for ck in c])
        k_num = [n * den[0] - num[0] * dn for n, dn in zip(num, den)]  # k_num[0] == 0
        norm = num[0] * den[0]
        self._h = [float(x / norm) for x in k_num[1:]]
        self._g = [float(x / den[0]) for x in den]
        # Clean engine: eta0 = T_t25 (P0 - 1) / rise0 (Eq. etaHPC), in exact arithmetic.
        temp, prod, rise0 = F(self._t25), F(1), F(0)
        for j in range(dt.shape[1]):
            prod *= 1 + F(float(p[0, j])) / temp
            temp += F(float(dt[0, j]))
            rise0 += F(float(dt[0, j]))
        self._eta0 = float(F(self._t25) * (prod - 1) / rise0)
        self._gain = np.array([float(prod / (prod - 1))])
        self._inv_rise0 = np.array([float(1 / rise0)])
        self._eta0a = np.array([self._eta0])
        # As (1,) arrays: numpy's array path is the fast one for E = 1 as well.
        self._l4 = tuple(np.array(x, float).reshape(K, 1) for x in (
            self._pc1, self._pc2, self._dt1, self._t0, self._p0, self._b0))
        self._h = [np.array([v]) for v in self._h]
        self._g = [np.array([v]) for v in self._g]

    # -- buffers ---------------------------------------------------------------------------
    def _work(self, n: int) -> np.ndarray:
        if self._w.shape[1] < n:
            self._w = np.empty((_N_WORK, n))
        return self._w[:, :n]

    def _slices(self, n: int) -> Iterator[slice]:
        if self.n_engines is not None and n != self.n_engines:
            raise ValueError(f'this kernel has per-engine constants for {self.n_engines} '
                             f'engines, got {n}')
        if n <= self.block:
            yield slice(0, n)
            return
        for lo in range(0, n, self.block):
            yield slice(lo, min(lo + self.block, n))

    # -- public API ------------------------------------------------------------------------
    def clean_state(self, n_engines: int) -> tuple[np.ndarray, np.ndarray]:
        """Zero stator and rotor masses, each (4, ``n_engines``) [kg]."""
        return np.zeros((self.n_stages, n_engines)), np.zeros((self.n_stages, n_engines))

    def step(self, stator_kg: np.ndarray, rotor_kg: np.ndarray, dose_kg: np.ndarray,
             exit_kg: np.ndarray | None = None) -> np.ndarray:
        """Apply one flight to every engine, updating the masses in place (Layer 2).

        Parameters
        ----------
        stator_kg, rotor_kg : numpy.ndarray
            Per-blade masses (4, E) [kg], C-contiguous float64; overwritten.
        dose_kg : numpy.ndarray
            HPC inlet dose of this flight, (E,) [kg], finite and >= 0 (not checked here;
            the drivers validate input).
        exit_kg : numpy.ndarray, optional
            (E,) buffer for the dose leaving stage 4 (may be ``dose_kg``).

        Returns
        -------
        numpy.ndarray
            Dose leaving stage 4, (E,) [kg]. Mass is conserved: the captured mass grows by
            ``dose_kg - exit_kg``.
        """
        n = stator_kg.shape[1]
        out = np.empty(n) if exit_kg is None else exit_kg
        k = self.constants
        for sl in self._slices(n):
            w = self._work(sl.stop - sl.start)
            deposit(k, stator_kg[:, sl], rotor_kg[:, sl], dose_kg[sl], out[sl], w[:2])
        return out

    def performance(self, stator_kg: np.ndarray, rotor_kg: np.ndarray,
                    eta_hpc: np.ndarray | None = None, f: np.ndarray | None = None,
                    d: np.ndarray | None = None, delta_eta: np.ndarray | None = None,
                    ) -> np.ndarray:
        """Overall fouled efficiency eta_HPC of a state (Layers 2-4 read-out).

        Parameters
        ----------
        stator_kg, rotor_kg : numpy.ndarray
            Per-blade masses (4, E) [kg].
        eta_hpc : numpy.ndarray, optional
            (E,) result buffer.
        f, d : numpy.ndarray, optional
            (4, E) buffers that receive f_j (Eq. fprogress) and d_j (Eq. bridge) [-].
        delta_eta : numpy.ndarray, optional
            (E,) buffer that receives eta_HPC - eta_clean [-], computed directly (full
            relative precision, not the difference of two numbers near 0.9).

        Returns
        -------
        numpy.ndarray
            eta_HPC, (E,) [-].
        """
        n = stator_kg.shape[1]
        eta = np.empty(n) if eta_hpc is None else eta_hpc
        for sl in self._slices(n):
            w = self._work(sl.stop - sl.start)
            fb = w[1:5] if f is None else f[:, sl]
            db = w[5:9] if d is None else d[:, sl]
            normalised_deposition(self.constants, stator_kg[:, sl], rotor_kg[:, sl], fb, w[22:26])
            deterioration_driver(fb, self.exponent, out=db)
            self._eta_from_d(db, eta[sl], w, None if delta_eta is None else delta_eta[sl])
        return eta

    def advance(self, stator_kg: np.ndarray, rotor_kg: np.ndarray, dose_kg: np.ndarray,
                exit_kg: np.ndarray | None = None, eta_hpc: np.ndarray | None = None,
                f: np.ndarray | None = None, d: np.ndarray | None = None,
                delta_eta: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` then :meth:`performance`, block by block (one pass over memory).

        Parameters and buffers as in :meth:`step` and :meth:`performance`.

        Returns
        -------
        exit_kg, eta_hpc : numpy.ndarray
            Dose leaving stage 4 [kg] and eta_HPC after the flight [-], each (E,).
        """
        n = stator_kg.shape[1]
        out = np.empty(n) if exit_kg is None else exit_kg
        eta = np.empty(n) if eta_hpc is None else eta_hpc
        k = self.constants
        for sl in self._slices(n):
            w = self._work(sl.stop - sl.start)
            s, r = stator_kg[:, sl], rotor_kg[:, sl]
            deposit(k, s, r, dose_kg[sl], out[sl], w[:2])
            fb = w[1:5] if f is None else f[:, sl]
            db = w[5:9] if d is None else d[:, sl]
            normalised_deposition(k, s, r, fb, w[22:26])
            deterioration_driver(fb, self.exponent, out=db)
            self._eta_from_d(db, eta[sl], w, None if delta_eta is None else delta_eta[sl])
        return out, eta

    def delta_eta(self, stator_kg: np.ndarray, rotor_kg: np.ndarray,
                  out: np.ndarray | None = None) -> np.ndarray:
        """eta_HPC - eta_clean of a state, (E,) [-] (<= 0: a loss), full relative precision."""
        de = np.empty(stator_kg.shape[1]) if out is None else out
        self.performance(stator_kg, rotor_kg, None, None, None, de)
        return de

    def d_overall(self, stator_kg: np.ndarray, rotor_kg: np.ndarray,
                  out: np.ndarray | None = None) -> np.ndarray:
        """Normalised deterioration delta_eta / delta_eta_inf in [0, 1], (E,) [-]."""
        return self.d_overall_of(self.delta_eta(stator_kg, rotor_kg, out), out)

    def d_overall_of(self, delta_eta: np.ndarray | float,
                     out: np.ndarray | None = None) -> np.ndarray:
        """d_overall of a known ``delta_eta``: delta_eta / delta_eta_inf in [0, 1] [-].

        The one place of the formula (the model, the engine batch and :meth:`d_overall`
        call it); ``out`` (may be ``delta_eta`` itself) receives it in place.
        """
        d = np.divide(delta_eta, self.delta_eta_inf, out=out)
        d += 0.0  # a clean state's 0 / (< 0) is -0.0; d_overall is >= 0
        return d

    def captured_kg(self, stator_kg: np.ndarray, rotor_kg: np.ndarray) -> np.ndarray:
        """Mass on all blades of the four stages, (E,) [kg] (from (4, E) masses)."""
        k = self.constants
        return (np.sum(k.stator_count.reshape(self.n_stages, -1) * stator_kg, axis=0)
                + np.sum(k.rotor_count.reshape(self.n_stages, -1) * rotor_kg, axis=0))

    def wash(self, stator_kg: np.ndarray, rotor_kg: np.ndarray, recovery_fraction: float,
             engines: np.ndarray | Sequence[int] | None = None) -> np.ndarray:
        """Remove ``recovery_fraction`` of every blade's deposit, in place (a state jump).

        Parameters
        ----------
        stator_kg, rotor_kg : numpy.ndarray
            Per-blade masses (4, E) [kg]; overwritten.
        recovery_fraction : float
            Fraction of the deposit removed, in [0, 1] [-] (checked by the drivers).
        engines : array_like of int, optional
            Engines washed (default all).

        Returns
        -------
        numpy.ndarray
            Mass removed per washed engine [kg].
        """
        sel = slice(None) if engines is None else np.asarray(engines, dtype=np.int64)
        s, r = stator_kg[:, sel], rotor_kg[:, sel]
        before = self.captured_kg(s, r)
        s[...] = washed_deposit(s, recovery_fraction)
        r[...] = washed_deposit(r, recovery_fraction)
        stator_kg[:, sel] = s
        rotor_kg[:, sel] = r
        return before - self.captured_kg(s, r)

    # -- Layer 4 ---------------------------------------------------------------------------
    def _eta_from_d(self, d: np.ndarray, eta: np.ndarray, w: np.ndarray,
                    delta: np.ndarray | None = None) -> np.ndarray:
        """eta_HPC (n,) from the drivers d (4, n); Eqs. (chi_*), (fouled_*), (Tout), (etaHPC).

        Evaluated as the change from the clean engine, so the loss keeps full relative
        precision (and eta is monotone in the loss): with B_j = pi_j^((gamma-1)/gamma) =
        1 + p_j / T_j, Q = prod_j B_j / B0_j - 1 is accumulated from the small per-stage
        changes eps_j = B_j / B0_j - 1, tau = T_t,out - T0_t,out = sum_j (dt_j - dt0_j),
        and eta = eta0 (1 + g Q) / (1 + tau / rise0) with g = P0 / (P0 - 1).
        ``delta`` (n,), when given, receives eta - eta0 [-].
        """
        t, u = w[0], w[9]
        dv = w[12] if delta is None else delta
        mul, add, sub, div = np.multiply, np.add, np.subtract, np.divide
        pc1, pc2, dt1, t0, p0, b0 = self._l4
        one = _ONE
        eps, taus, x = w[13:17], w[17:22], w[22:26]
        mul(d, pc2, eps)
        add(eps, pc1, eps)
        mul(eps, d, eps)                                 # p_j(d) - p0_j
        mul(eps, t0, eps)
        mul(d, dt1, x)                                   # dt_j(d) - dt0_j, Eq. (Tout)
        taus[0] = 0.0
        np.add.accumulate(x, 0, None, taus[1:])          # tau_j = T_j - T0_j (inlet)
        tin = taus[:-1]
        mul(tin, p0, x)
        sub(eps, x, eps)                                 # (p - p0) T0 - p0 (T - T0)
        add(tin, t0, x)                                  # T_j
        mul(x, b0, x)
        div(eps, x, eps)                                 # eps_j = B_j / B0_j - 1
        q = eps[0]
        for j in range(1, self.n_stages):
            add(q, one, u)
            mul(u, eps[j], u)
            add(q, u, q)                                 # 1 + Q <- (1 + Q)(1 + eps_j)
        tau = taus[-1]
        h, g = self._h, self._g
        mul(tau, h[-1], t)
        for hk in h[-2::-1]:
            add(t, hk, t)
            mul(t, tau, t)
        mul(tau, g[-1], u)
        for gk in g[-2:0:-1]:
            add(u, gk, u)
            mul(u, tau, u)
        add(u, g[0], u)
        div(t, u, t)                                     # clean stages' eps
        add(q, one, u)
        mul(u, t, u)
        add(q, u, q)
        mul(tau, self._inv_rise0, u)                     # rho = tau / rise0
        mul(q, self._gain, dv)
        sub(dv, u, dv)
        add(u, one, u)
        div(dv, u, dv)
        mul(dv, self._eta0a, dv)                         # eta - eta0
        return add(dv, self._eta0a, eta)
