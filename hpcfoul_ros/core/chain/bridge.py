"""Layer 3: deposition-to-deterioration bridge, Eqs. (bridge), (chi_eta), (chi_zeta)."""

from __future__ import annotations

import numpy as np

from .parameters import DeteriorationParameters

__all__ = ['correction_factors', 'deterioration_driver']


def deterioration_driver(f: np.ndarray, exponent: float) -> np.ndarray:
    """d_j = f_j ** beta_star, Eq. (bridge); ``f`` in [0, 1] gives ``d`` in [0, 1]."""
    return np.power(f, exponent)


def correction_factors(det: DeteriorationParameters, d: np.ndarray,
                       ) -> tuple[np.ndarray, np.ndarray]:
    """chi_eta,j and chi_zeta,j for the nine stages, shape (..., 9).

    ``d`` has shape (..., K) for the K fouled stages; stages above K keep chi = 1.
    Eqs. (chi_eta), (chi_zeta) with the asymptotic values of Eqs. (chi_spatial_*).
    """
    d = np.asarray(d, dtype=float)
    k = d.shape[-1]
    lead = d.shape[:-1]
    chi_eta = np.ones(lead + (det.chi_eta_inf.size,))
    chi_zeta = np.ones_like(chi_eta)
    chi_eta[..., :k] = 1.0 + (det.chi_eta_inf[:k] - 1.0) * d
    chi_zeta[..., :k] = 1.0 + (det.chi_zeta_inf[:k] - 1.0) * d
    return chi_eta, chi_zeta
