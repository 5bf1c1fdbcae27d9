"""Layer 4: stage stacking and overall HPC isentropic efficiency (Sec. 3.4).

Eqs. (fouled_eta), (fouled_zeta), (fouled_psi), (Tout), the stage pressure
ratio and Eq. (etaHPC), vectorised over leading dimensions. The stage
temperature rise is ``zeta U^2 / (2 c_p)`` (DESIGN.md s.3: the printed Eq. Tout
reads as if divided by 2 twice; Table cleanbaseline fits only this form).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .parameters import StackingBaseline

if TYPE_CHECKING:
    from .parameters import EngineParameters

__all__ = ['CleanReference', 'StackResult', 'clean_and_asymptotic', 'fouled_coefficients',
           'stack']


def fouled_coefficients(base: StackingBaseline, chi_eta: np.ndarray, chi_zeta: np.ndarray,
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dimensional fouled (zeta', psi', eta') per stage, shape (..., 9).

    eta'* = C_eta - (C_eta - 1) chi_eta with C_eta = 1/eta_0 (Eq. fouled_eta);
    zeta'* = C_zeta - (C_zeta - 1) chi_zeta with C_zeta = 2/zeta_0 (Eq. fouled_zeta);
    psi'* = zeta'* eta'* (Eq. fouled_psi); dimensional values scale by the clean ones.
    """
    eta0 = np.asarray(base.eta0)
    zeta0 = np.asarray(base.zeta0)
    c_eta = 1.0 / eta0
    c_zeta = 2.0 / zeta0
    eta_n = c_eta - (c_eta - 1.0) * chi_eta
    zeta_n = c_zeta - (c_zeta - 1.0) * chi_zeta
    return zeta0 * zeta_n, base.psi0 * zeta_n * eta_n, eta0 * eta_n


@dataclass(frozen=True)
class StackResult:
    """Stacked HPC: overall efficiency [-], stage pressure ratios [-], exit temperature [K]."""

    eta_hpc: np.ndarray
    pressure_ratio: np.ndarray
    exit_temperature_k: np.ndarray


def stack(base: StackingBaseline, zeta: np.ndarray, psi: np.ndarray) -> StackResult:
    """Propagate total temperature and pressure through the nine stages, Eq. (etaHPC).

    T_t,j+1 = T_t,j + zeta_j U_j^2 / (2 c_p);
    pi_j = (1 + psi_j U_j^2 / 2 / (c_p T_t,j)) ** (gamma / (gamma - 1));
    eta = c_p T_t25 [(prod pi) ** ((gamma - 1) / gamma) - 1] / sum(zeta_j U_j^2 / 2).
    """
    cp = base.cp_j_kg_k
    ex = base.gamma_a / (base.gamma_a - 1.0)
    half_u2 = 0.5 * np.asarray(base.blade_speed_m_s) ** 2
    t25 = base.t25_k
    dh = zeta * half_u2
    dt = dh / cp
    t_in = t25 + np.cumsum(dt, axis=-1) - dt
    pr = (1.0 + psi * half_u2 / (cp * t_in)) ** ex
    log_total = np.log(pr).sum(axis=-1)
    eta = cp * t25 * np.expm1(log_total / ex) / dh.sum(axis=-1)
    return StackResult(eta, pr, t25 + dt.sum(axis=-1))


@dataclass(frozen=True)
class CleanReference:
    """Clean (all f = 0) and fully fouled (all f = 1) overall efficiency (Sec. 4.3)."""

    eta_clean: float
    eta_saturated: float
    clean_pressure_ratio: np.ndarray

    @property
    def delta_eta_inf(self) -> float:
        """Asymptotic change eta(f=1) - eta(f=0) [-] (negative: a loss)."""
        return self.eta_saturated - self.eta_clean


def clean_and_asymptotic(engine: EngineParameters) -> CleanReference:
    """Stack the clean and the fully saturated engine."""
    from .bridge import correction_factors
    base = engine.stacking
    d = np.array([[0.0] * 4, [1.0] * 4])
    chi_e, chi_z = correction_factors(engine.deterioration, d)
    zeta, psi, _ = fouled_coefficients(base, chi_e, chi_z)
    res = stack(base, zeta, psi)
    return CleanReference(float(res.eta_hpc[0]), float(res.eta_hpc[1]), res.pressure_ratio[0])
