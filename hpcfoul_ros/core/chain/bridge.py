"""Layer 3: deposition-to-deterioration bridge (paper Sec. 3.3).

Paper: "A Forward Model for Route- and Season-Dependent High-Pressure Compressor
Efficiency Deterioration in Turbofan Engines", Eqs. (bridge), (chi_eta), (chi_zeta)
with the asymptotic values of Eqs. (chi_spatial_eta), (chi_spatial_zeta).
"""

from __future__ import annotations

import numpy as np

from .parameters import DeteriorationParameters

__all__ = ['correction_factors', 'deterioration_driver']


def deterioration_driver(f: np.ndarray, exponent: float | np.ndarray,
                         out: np.ndarray | None = None) -> np.ndarray:
    """d_j = f_j ** beta_star, Eq. (bridge).

    Parameters
    ----------
    f : numpy.ndarray
        Normalised deposition f_j in [0, 1] [-], any shape.
    exponent : float or numpy.ndarray
        beta_star > 0 [-]; an array broadcasts against ``f`` (one value per engine).
    out : numpy.ndarray, optional
        Result buffer of ``f``'s shape (may be ``f``).

    Returns
    -------
    numpy.ndarray
        d_j in [0, 1] [-].
    """
    return np.power(f, exponent, out=out)


def correction_factors(det: DeteriorationParameters, d: np.ndarray,
                       ) -> tuple[np.ndarray, np.ndarray]:
    """chi_eta,j and chi_zeta,j for the nine stages, Eqs. (chi_eta), (chi_zeta).

    Parameters
    ----------
    det : DeteriorationParameters
        Asymptotic factors chi_eta,inf,j and chi_zeta,inf,j (Table chi).
    d : numpy.ndarray
        Deterioration drivers of the K fouled stages, shape (..., K) [-].

    Returns
    -------
    chi_eta, chi_zeta : numpy.ndarray
        Shape (..., 9) [-]; stages above K keep chi = 1.
    """
    d = np.asarray(d, dtype=float)
    k = d.shape[-1]
    lead = d.shape[:-1]
    chi_eta = np.ones(lead + (det.chi_eta_inf.size,))
    chi_zeta = np.ones_like(chi_eta)
    chi_eta[..., :k] = 1.0 + (det.chi_eta_inf[:k] - 1.0) * d
    chi_zeta[..., :k] = 1.0 + (det.chi_zeta_inf[:k] - 1.0) * d
    return chi_eta, chi_zeta
