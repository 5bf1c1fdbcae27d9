"""Layer 2: stage-wise deposition on the first four HPC stages (Sec. 3.2).

Eqs. (stator), (clip), (rotor), (throughdose), (fprogress) of the paper,
vectorised over any number of engines: state arrays have shape (engines, 4),
doses shape (engines,). Masses are per blade [kg]; doses are stage totals [kg].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import DepositionParameters

__all__ = ['DepositionConstants', 'DepositionStep', 'deposition_step', 'normalised_deposition']


@dataclass(frozen=True)
class DepositionConstants:
    """Per-stage constants of Layer 2 precomputed from :class:`DepositionParameters`."""

    stator_count: np.ndarray
    rotor_count: np.ndarray
    stator_saturation_kg: np.ndarray
    rotor_saturation_kg: np.ndarray
    model_saturation_kg: np.ndarray
    kernel_scale_kg: np.ndarray  # n_s,j * tau
    rotor_stator_ratio: float

    @classmethod
    def from_parameters(cls, p: DepositionParameters) -> DepositionConstants:
        ns = np.asarray(p.stator_count, dtype=float)
        return cls(ns, np.asarray(p.rotor_count, dtype=float), p.stator_saturation_kg,
                   p.rotor_saturation_kg, p.model_saturation_kg, ns * p.deposition_constant_kg,
                   p.rotor_stator_ratio)

    @property
    def path_independent(self) -> bool:
        """True when the clips of Eqs. (clip) and (rotor) can never bind.

        Then the deposition state depends only on the cumulative inlet dose: with
        M_inf,s,j <= tau the stator increment n_s (M - m)(1 - exp(-C / n_s tau)) never
        exceeds C, and with gamma_rs M_inf,s,j <= M_inf,r,j the rotor follows the stator
        exactly, so k flights of dose D leave the state one flight of dose kD leaves.
        """
        tau = self.kernel_scale_kg / self.stator_count
        stator_ok = bool(np.all(self.stator_saturation_kg * (1 + self.rotor_stator_ratio
                                                              * self.rotor_count
                                                              / self.stator_count) <= tau))
        rotor_ok = bool(np.all(self.rotor_stator_ratio * self.stator_saturation_kg
                               <= self.rotor_saturation_kg))
        return stator_ok and rotor_ok


@dataclass
class DepositionStep:
    """Result of one flight for every engine: new state and where the dose went [kg]."""

    stator_kg: np.ndarray  # per blade, (E, 4)
    rotor_kg: np.ndarray  # per blade, (E, 4)
    stator_capture_kg: np.ndarray  # row total Delta M_s,j, (E, 4)
    rotor_capture_kg: np.ndarray  # row total Delta M_r,j, (E, 4)
    exit_kg: np.ndarray  # dose leaving stage 4, (E,)


def deposition_step(k: DepositionConstants, stator_kg: np.ndarray, rotor_kg: np.ndarray,
                    dose_kg: np.ndarray) -> DepositionStep:
    """Advance the deposition state of every engine by one flight.

    Parameters
    ----------
    k : DepositionConstants
        Layer-2 constants.
    stator_kg, rotor_kg : numpy.ndarray
        Accepted per-blade masses after the previous flight, shape (E, 4) [kg].
    dose_kg : numpy.ndarray
        HPC inlet dose of this flight C_1 = C_HPC,in, shape (E,) [kg].

    Notes
    -----
    Stage by stage: Eq. (stator) raw kernel, Eq. (clip) stator increment limited to
    the available dose, Eq. (rotor) rotor capped at gamma_rs m_s and M_inf,r with the
    increment clipped to [0, residual dose], Eq. (throughdose) residual to the next
    stage. Mass is conserved exactly: captured + exit = inlet.
    """
    new_s = np.empty_like(stator_kg)
    new_r = np.empty_like(rotor_kg)
    cap_s = np.empty_like(stator_kg)
    cap_r = np.empty_like(rotor_kg)
    c = np.asarray(dose_kg, dtype=float).copy()
    for j in range(stator_kg.shape[-1]):
        ns = k.stator_count[j]
        m_s = stator_kg[..., j]
        ms_inf = k.stator_saturation_kg[j]
        # Eq. (stator) minus the previous mass: raw - m = (M - m)(1 - exp(-C / n tau)),
        # written with expm1 so small increments keep full precision.
        d_s = np.clip(ns * (ms_inf - m_s) * -np.expm1(-c / k.kernel_scale_kg[j]), 0.0, c)
        m_s_new = m_s + d_s / ns
        c -= d_s
        nr = k.rotor_count[j]
        m_r = rotor_kg[..., j]
        capped = np.minimum(k.rotor_stator_ratio * m_s_new, k.rotor_saturation_kg[j])
        d_r = np.clip(nr * (capped - m_r), 0.0, c)
        c -= d_r
        new_s[..., j] = m_s_new
        new_r[..., j] = m_r + d_r / nr
        cap_s[..., j] = d_s
        cap_r[..., j] = d_r
    return DepositionStep(new_s, new_r, cap_s, cap_r, c)


def normalised_deposition(k: DepositionConstants, stator_kg: np.ndarray,
                          rotor_kg: np.ndarray) -> np.ndarray:
    """f_j = (n_s m_s + n_r m_r) / M_inf,j^model in [0, 1], Eq. (fprogress).

    The clip to 1 only removes round-off (an ulp above saturation).
    """
    f = (k.stator_count * stator_kg + k.rotor_count * rotor_kg) / k.model_saturation_kg
    return np.clip(f, 0.0, 1.0)
