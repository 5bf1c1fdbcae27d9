"""Seeded validation of the snapshot estimator on synthetic engines (issue 20 item 2).

Each engine: hidden exposure multiplier uniform in [0.5, 2]; ``n_flights`` of an
airport's annual season mix (start season cycling engine to engine); two partial washes
at 1/3 and 2/3 of the history with one recovery fraction uniform in [0.5, 1] that the
estimator is not told; per channel a baseline offset uniform in +-half the prior sd, an
other-deterioration trend uniform in [0, half the prior sd] per 1,000 cycles; AR(1)
scatter with ``rho`` uniform in [0, 0.95] and the stated sd times a factor uniform in
[0.8, 2] (the monitoring tool understating its scatter); 10 % of the values missing. The
estimator sees the nominal doses, the wash cycles and the snapshots. Compared with the
truth after the last flight: the multiplier, the EGT margin lost to fouling and the
flights to the wash threshold of the hidden engine flying on at the next season's
nominal dose times its multiplier, with its own lognormal flight-to-flight dose scatter.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.chain.environment import SEASONS
from ..core.chain.kernel import ChainKernel
from ..core.fingerprints import FingerprintTable, operators_units
from ..core.units import MG_PER_KG
from .engine_model import DEFAULT_THRESHOLD_DELTA_ETA, KernelAdapter
from .forecast import DEFAULT_DOSE_SCATTER_SD, forecast_cycles
from .snapshot_records import PARAMETERS, REGIMES
from .snapshots import SnapshotPriors, estimate_snapshots
from .synthetic import annual_mix_doses_mg, synthetic_snapshot_engine

__all__ = ['SnapshotOutcome', 'validate_snapshots']


@dataclass(frozen=True)
class SnapshotOutcome:
    """One engine's truth and the estimator's 90 % intervals after the last flight."""

    multiplier: float
    multiplier_p05: float
    multiplier_p95: float
    egt_truth_K: float
    egt_p05_K: float
    egt_p95_K: float
    cycles_truth: float
    cycles_p05: float
    cycles_p95: float
    rho: float
    scatter_scale: float
    crb_ratio: float
    flagged: bool

    @property
    def covered(self) -> tuple[bool, bool, bool]:
        """(multiplier, EGT margin lost, flights to threshold) inside the 90 % interval."""
        return (self.multiplier_p05 <= self.multiplier <= self.multiplier_p95,
                self.egt_p05_K <= self.egt_truth_K <= self.egt_p95_K,
                self.cycles_p05 <= self.cycles_truth <= self.cycles_p95)


def validate_snapshots(table: FingerprintTable, dose_by_season_mg: Mapping[str, float], *,
                       n_engines: int = 100, n_flights: int = 300, seed: int = 0,
                       flights_per_year: int = 400, samples: int = 400,
                       channels: Sequence[tuple[str, str]] | None = None,
                       missing_fraction: float = 0.1,
                       rho_range: tuple[float, float] = (0.0, 0.95),
                       scale_range: tuple[float, float] = (0.8, 2.0),
                       separate_wash_fractions: bool = False,
                       progress: Callable[[SnapshotOutcome], None] | None = None,
                       ) -> list[SnapshotOutcome]:
    """Run the seeded study; one :class:`SnapshotOutcome` per engine.

    ``rho_range``, ``scale_range`` and ``separate_wash_fractions`` (each wash its own
    recovery, against the estimator's one per engine) move the truth outside what the
    estimator assumes, for the failure cases of docs/prognostics.md.
    """
    kernel = KernelAdapter()
    priors = SnapshotPriors()
    chans = list(channels or [(r, p) for r in REGIMES for p in PARAMETERS])
    rng = np.random.default_rng(seed)
    fleet = ChainKernel(kernel.chain.engine, block=1)
    fps = max(1, flights_per_year // 4)
    out = []
    for e in range(n_engines):
        mult = float(rng.uniform(0.5, 2.0))
        rho = float(rng.uniform(*rho_range))
        scale = float(rng.uniform(*scale_range))
        frac = float(rng.uniform(0.5, 1.0))
        frac2 = float(rng.uniform(0.5, 1.0)) if separate_wash_fractions else frac
        offsets = {ch: float(rng.uniform(-0.5, 0.5) * priors.offset_sd[ch[1]]) for ch in chans}
        trend = {ch: float(rng.uniform(0.0, 0.5) * priors.trend_sd[ch[1]]) for ch in chans}
        start = SEASONS[e % 4]
        doses = annual_mix_doses_mg(dose_by_season_mg, n_flights, start, flights_per_year)
        washes = {n_flights // 3: frac, 2 * n_flights // 3: frac2}
        eng = synthetic_snapshot_engine(kernel, table, doses, mult, rng, washes=washes,
                                        offsets=offsets, trend_per_1000=trend, rho=rho,
                                        scatter_scale=scale, channels=chans,
                                        missing_fraction=missing_fraction)
        future = dose_by_season_mg[SEASONS[(SEASONS.index(start) + n_flights // fps) % 4]]
        res = estimate_snapshots(doses_mg=doses, snapshots=eng.snapshots, table=table,
                                 washes=dict.fromkeys(washes), future_dose_mg=future,
                                 samples=samples, seed=seed * 100_003 + e, kernel=kernel)
        truth_state = np.r_[eng.stator_kg, eng.rotor_kg, np.log(mult)][None, :]
        truth_cycles = forecast_cycles(fleet, truth_state, future / MG_PER_KG,
                                       DEFAULT_THRESHOLD_DELTA_ETA, 0.0,
                                       DEFAULT_DOSE_SCATTER_SD, rng)[0]
        egt = float(operators_units(eng.truth_delta_eta[-1], table).egt_margin_loss_K)
        c05, _, c95 = res.cycles_to_threshold
        out.append(SnapshotOutcome(
            mult, res.multiplier.p05, res.multiplier.p95, egt, res.egt_margin_loss_K.p05,
            res.egt_margin_loss_K.p95, float(truth_cycles), c05, c95, rho, scale,
            float(res.cramer_rao['ratio_to_multiplier']), bool(res.consistency['flag'])))
        if progress is not None:
            progress(out[-1])
    return out
