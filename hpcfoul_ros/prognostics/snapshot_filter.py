"""The snapshot estimator's Kalman filter: exact marginal likelihood over the nuisance.

For one snapshot channel ``y_c = mu_c + b + g * c / 1000 + s * sigma_c * u_c`` (the model
of :mod:`.snapshots`, docs/design.md s.12) the state is the constant offsets ``b``, the
trends ``g`` per 1,000 cycles and the unit AR(1) states ``u`` of every channel.
:func:`run_kalman` filters all hyper-parameters ``(rho, s)`` and all grid rows (their
fingerprint predictions ``mu``) at once: the covariance recursion depends only on the
hyper-parameters, so one recursion per hyper serves every row.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ['FilterRun', 'FilterStep', 'run_kalman']

_LOG2PI = math.log(2.0 * math.pi)


@dataclass
class FilterStep:
    cycle: int
    channels: np.ndarray  # (d,) channel indices
    y: np.ndarray  # (d,)
    sigma: np.ndarray  # (d,)
    mu: np.ndarray  # (G, d) fingerprint prediction of each grid row



@dataclass
class FilterRun:
    loglik: np.ndarray  # (H, G)
    mean: np.ndarray  # (H, G, 3C) final nuisance means
    cov: np.ndarray  # (H, 3C, 3C) final covariances
    nis: list[np.ndarray]  # per step (H, G) normalised innovation squared (``keep``)
    white: list[np.ndarray]  # per step (H, G, d) whitened innovations (``keep``)


def run_kalman(steps: Sequence[FilterStep], n_c: int, rho: np.ndarray, scale: np.ndarray,
            p0: np.ndarray, n_grid: int, keep: bool = False) -> FilterRun:
    """Kalman filter over (offsets, trends, AR states), all hypers and grid rows at once.

    ``rho``, ``scale``: (H,) hyper-parameters; the covariance recursion runs per hyper
    (batched), the means per (hyper, grid row). ``keep``: store every step's
    innovations (for the consistency check and the bound).
    """
    rho = np.asarray(rho, float)
    scale = np.asarray(scale, float)
    n_h = rho.size
    n_x = 3 * n_c
    ar = np.arange(2 * n_c, 3 * n_c)
    cov = np.repeat(p0[None], n_h, axis=0)
    x = np.zeros((n_h, n_grid, n_x))
    loglik = np.zeros((n_h, n_grid))
    nis: list[np.ndarray] = []
    white: list[np.ndarray] = []
    eye = np.eye(n_x)
    last = 0
    for st in steps:
        dt = st.cycle - last
        last = st.cycle
        if dt > 0:
            a = rho ** dt  # (H,)
            x[:, :, ar] *= a[:, None, None]
            cov[:, ar, :] *= a[:, None, None]
            cov[:, :, ar] *= a[:, None, None]
            cov[:, ar, ar] += (1.0 - a * a)[:, None]
        d = st.channels.size
        rows = np.arange(d)
        h = np.zeros((n_h, d, n_x))
        h[:, rows, st.channels] = 1.0
        h[:, rows, n_c + st.channels] = st.cycle / 1000.0
        h[:, rows, 2 * n_c + st.channels] = scale[:, None] * st.sigma[None, :]
        r = (1e-6 * scale[:, None] * st.sigma[None, :]) ** 2  # (H, d) jitter
        ph = cov @ h.transpose(0, 2, 1)  # (H, n_x, d)
        s = h @ ph
        s[:, rows, rows] += r
        chol = np.linalg.cholesky(s)
        linv = np.linalg.inv(chol)  # (H, d, d)
        k = ph @ (linv.transpose(0, 2, 1) @ linv)  # P H^T S^-1 (H, n_x, d)
        v = st.y[None, None, :] - st.mu[None, :, :] - x @ h.transpose(0, 2, 1)  # (H, G, d)
        z = v @ linv.transpose(0, 2, 1)  # whitened innovations
        q = np.sum(z * z, axis=2)
        logdet = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
        loglik -= 0.5 * (q + logdet[:, None] + d * _LOG2PI)
        if keep:
            nis.append(q)
            white.append(z)
        x += v @ k.transpose(0, 2, 1)
        ikh = eye[None] - k @ h
        cov = ikh @ cov @ ikh.transpose(0, 2, 1) + (k * r[:, None, :]) @ k.transpose(0, 2, 1)
    return FilterRun(loglik, x, cov, nis, white)

