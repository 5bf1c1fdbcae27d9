"""``hpcfoul estimate`` as a library call (docs/design.md s.8, s.12, s.13).

:func:`estimate_engine` takes the engine's nominal doses, its washes and either measured
``delta_eta`` values (the gas-path path of s.8: ProgPy UKF or particle filter) or ECM
snapshots (s.12: the grid-marginalised Kalman estimator of :mod:`.snapshots`), validates
every argument, and returns a result object with ``to_dict()``; the command only parses
files and formats the result.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..core.drivers.model import ChainModel
from ..core.errors import HpcFoulError, check_choice, check_range
from ..core.fingerprints import FingerprintTable, load_fingerprints
from .engine_model import DEFAULT_THRESHOLD_DELTA_ETA, HpcFoulingPrognosticsModel, KernelAdapter
from .estimator import FILTERS
from .forecast import DEFAULT_DOSE_SCATTER_SD, future_dose_argument
from .history import EstimateResult, Measurement, estimate_history
from .snapshot_records import Snapshot
from .snapshots import SnapshotEstimate, estimate_snapshots

__all__ = ['REACH_SIGMAS', 'check_reachable', 'estimate_engine']

# A measured loss more than this many measurement sds beyond the model's asymptotic
# loss (the most any exposure can do, Sec. 4.3 of the paper) is not dust fouling.
REACH_SIGMAS = 5.0


def check_reachable(measurements: Sequence[Measurement], delta_eta_inf: float,
                    default_sigma: float) -> None:
    """Refuse a measured ``delta_eta`` no exposure multiplier can produce."""
    for m in measurements:
        sigma = default_sigma if m.sigma is None else m.sigma
        low = delta_eta_inf - REACH_SIGMAS * sigma
        if m.delta_eta < low:
            raise HpcFoulError(
                f'measurements: cycle {m.cycle}: delta_eta {m.delta_eta!r} is outside the valid '
                f'range [{low:.6g}, 1] (the asymptotic fouling loss {delta_eta_inf:.6g} less '
                f'{REACH_SIGMAS:g} sigma): not HPC fouling (erosion, damage or a sensor)')


def estimate_engine(*, doses_mg: Sequence[float] | np.ndarray,
                    measurements: Sequence[Measurement] | None = None,
                    snapshots: Sequence[Snapshot] | None = None,
                    washes: Mapping[int, float | None] | None = None,
                    future_dose_mg: float | np.ndarray, threshold_delta_eta: float =
                    DEFAULT_THRESHOLD_DELTA_ETA, sigma: float = 1e-3, filter: str = 'ukf',
                    particles: int = 1000, samples: int = 1000, seed: int = 0,
                    dose_scatter_sd: float = DEFAULT_DOSE_SCATTER_SD,
                    chain: ChainModel | None = None,
                    fingerprints: FingerprintTable | None = None,
                    ) -> EstimateResult | SnapshotEstimate:
    """One engine's posterior and forecast; exactly one of measurements or snapshots.

    Raises :class:`HpcFoulError` naming the argument and its valid range on bad input
    (before anything is computed or stored).
    """
    if (measurements is None) == (snapshots is None):
        raise HpcFoulError('measurements/snapshots: give exactly one')
    doses = np.asarray(doses_mg, float)
    samples = int(check_range('samples', samples, 1, 10_000_000))
    future_dose_argument(future_dose_mg)  # validated before anything runs
    future = future_dose_mg
    thr = check_range('threshold_delta_eta', threshold_delta_eta, 0.0, 1.0,
                      low_inclusive=False)
    scatter = check_range('dose_scatter_sd', dose_scatter_sd, 0.0, 3.0)
    kernel = KernelAdapter(chain=chain)
    if snapshots is not None:
        table = fingerprints if fingerprints is not None else load_fingerprints()
        return estimate_snapshots(doses_mg=doses, snapshots=snapshots, table=table,
                                  washes=washes, future_dose_mg=future,
                                  threshold_delta_eta=thr, samples=samples, seed=seed,
                                  scatter_sd=scatter, kernel=kernel)
    kind = check_choice('filter', filter, FILTERS)
    sd = check_range('sigma', sigma, 0.0, 1.0, low_inclusive=False)
    if kind == 'pf':
        check_range('particles', particles, 10, 1e7)
    fixed = {}
    for c, f in (washes or {}).items():
        if f is None or not np.isfinite(f):
            raise HpcFoulError(f'washes: cycle {c}: recovery_fraction missing (the '
                               'measurements path needs it stated)')
        fixed[c] = float(f)
    check_reachable(measurements, kernel.delta_eta_inf, sd)
    model = HpcFoulingPrognosticsModel(kernel=kernel, wash_threshold_delta_eta=thr,
                                       measurement_noise={'delta_eta': sd})
    return estimate_history(model, doses, measurements, fixed, future, kind=kind,
                            n_particles=int(particles), samples=samples, seed=seed,
                            scatter_sd=scatter)

