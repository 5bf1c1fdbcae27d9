"""ECM snapshot estimator (docs/design.md s.12; issue 20 items 1, 2 and 5).

The coverage study: seeded synthetic engines whose snapshots come from the fingerprint
table with a hidden exposure multiplier (0.5-2), baseline offsets, other-deterioration
trends, AR(1) scatter (rho up to 0.95, scatter up to twice the stated sd), two partial
washes of unknown recovery and 10 % missing values (prognostics/snapshot_validation.py).
Target (issue 20 item 2): the 90 % intervals of the multiplier, of the EGT margin lost
and of the flights to threshold each hold the truth for at least 85 % of engines. The
test's bound is derived from the binomial, not from the achieved figure: with a true
coverage of exactly 85 %, the count falls below ``binom.ppf(alpha, n, 0.85)`` with
probability <= alpha, alpha = 0.01 / 3 (Bonferroni over the three quantities). ``make
test`` runs a reduced study (16 engines of 240 flights: the bound is 9 of 16, which an
estimator that reads offsets or correlated scatter as dust -- 0 of 12 and 4 of 12 in
issue 20 -- fails); the full 100 engines of 300 flights run with HPCFOUL_STRESS=1.

The fingerprint table is the shipped pyCycle table (config/cycle_fingerprints.yaml,
docs/design.md s.11) for the study and the Cramer-Rao checks; the command tests read the
curved one of test/fingerprint_fixture.py through --fingerprints.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from scipy.stats import binom

from hpcfoul_ros.cli.main import main
from hpcfoul_ros.core.errors import HpcFoulError
from hpcfoul_ros.core.fingerprints import load_fingerprints
from hpcfoul_ros.prognostics.engine_model import KernelAdapter
from hpcfoul_ros.prognostics.snapshot_records import read_snapshots
from hpcfoul_ros.prognostics.snapshot_validation import validate_snapshots
from hpcfoul_ros.prognostics.snapshots import estimate_snapshots
from hpcfoul_ros.prognostics.synthetic import annual_mix_doses_mg, synthetic_snapshot_engine
from test.fingerprint_fixture import curved_table

STRESS = os.environ.get('HPCFOUL_STRESS') == '1'
# docs/design.md s.4: the RAK dose set that reproduces the paper's milestones [mg].
RAK = {'DJF': 188.0, 'MAM': 600.0, 'JJA': 1012.0, 'SON': 420.0}
TARGET = 0.85  # issue 20 item 2
ALPHA = 0.01 / 3


def coverage_bound(n: int) -> int:
    """Smallest count a true 85 % coverage reaches with probability >= 1 - ALPHA."""
    return int(binom.ppf(ALPHA, n, TARGET))


def test_coverage_study():
    n, flights = (100, 300) if STRESS else (16, 240)
    res = validate_snapshots(load_fingerprints(), RAK, n_engines=n, n_flights=flights,
                             seed=20, samples=300 if not STRESS else 500)
    counts = np.array([o.covered for o in res]).sum(axis=0)
    bound = coverage_bound(n)
    print(f'coverage of {n}: multiplier {counts[0]}, EGT margin {counts[1]}, '
          f'flights to threshold {counts[2]}; bound {bound}')
    assert bound < n  # the bound can fail
    assert counts.min() >= bound, counts


def _engine(rng, rho, sigma_egt, channels, flights=240, mult=1.4, table=None,
            washes=(80, 160)):
    doses = annual_mix_doses_mg(RAK, flights, 'MAM')
    return synthetic_snapshot_engine(KernelAdapter(), table or curved_table(), doses,
                                     mult, rng,
                                     washes=dict.fromkeys(washes, 0.8), rho=rho,
                                     sigma={'delta_egt_K': sigma_egt, 'delta_wf_pct': 0.5,
                                            'delta_n2_pct': 0.1},
                                     channels=channels,
                                     offsets={('takeoff', 'delta_egt_K'): 4.0})


def test_cramer_rao_realistic_vs_gas_path_grade():
    """docs/design.md s.12: at realistic correlated EGT scatter (~2.5 K per snapshot) the
    data hardly inform the multiplier (bound 2.6-3.9 times it over 300 flights with two
    washes); with white gas-path-grade scatter the bound falls far. Gas-path grade here:
    sd 1e-3 of delta_eta (docs/design.md s.8) times the shipped table's take-off slope of
    ~8 K per point = 0.8 K, white. Measured with offsets and trends estimated: 1.35 and
    0.27 (docs/prognostics.md); asserted: the realistic bound above the multiplier, the
    gas-path one at least 3 times tighter, and its interval holding the truth."""
    table = load_fingerprints()
    chans = [('takeoff', 'delta_egt_K')]
    kw = dict(table=table, washes={100: 0.8, 200: 0.8}, future_dose_mg=600.0, samples=100)
    out = []
    for rho, sd in ((0.9, 2.5), (0.0, 0.8)):
        eng = _engine(np.random.default_rng(7), rho, sd, chans, flights=300, table=table,
                      washes=(100, 200))
        snaps = [s.__class__(s.cycle, s.regime, {p: (v, sd) for p, (v, _) in s.values.items()})
                 for s in eng.snapshots]
        out.append(estimate_snapshots(doses_mg=eng.doses_mg, snapshots=snaps, **kw))
    real, gas = (r.cramer_rao['ratio_to_multiplier'] for r in out)
    assert real > 1.0
    assert gas < real / 3.0
    assert out[1].multiplier.p05 <= 1.4 <= out[1].multiplier.p95


def test_consistency_flags_a_step_the_model_cannot_explain():
    """A 15 K EGT step at mid-life (a sensor change) is no offset, trend or dust."""
    chans = [('takeoff', 'delta_egt_K'), ('cruise', 'delta_egt_K')]
    eng = _engine(np.random.default_rng(3), 0.5, 2.5, chans)
    ok = estimate_snapshots(doses_mg=eng.doses_mg, snapshots=eng.snapshots,
                            table=curved_table(), washes={80: None, 160: None},
                            future_dose_mg=600.0, samples=100)
    stepped = [s.__class__(s.cycle, s.regime, {p: (v + (15.0 if s.cycle > 120 else 0.0), sd)
                                                 for p, (v, sd) in s.values.items()})
               for s in eng.snapshots]
    bad = estimate_snapshots(doses_mg=eng.doses_mg, snapshots=stepped,
                             table=curved_table(), washes={80: None, 160: None},
                             future_dose_mg=600.0, samples=100)
    assert not ok.consistency['flag']
    assert bad.consistency['flag']


# -- the command and bad input -------------------------------------------------------------
@pytest.fixture(scope='module')
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('snap')
    eng = _engine(np.random.default_rng(5), 0.8, 2.5,
                  [('takeoff', 'delta_egt_K'), ('cruise', 'delta_wf_pct')])
    (tmp / 'D.csv').write_text('dose_mg\n' + ''.join(f'{float(x)!r}\n' for x in eng.doses_mg))
    rows = ['cycle,regime,delta_egt_K,delta_wf_pct,sigma_delta_egt_K']
    for s in eng.snapshots:
        egt = s.values.get('delta_egt_K', ('',))[0]
        wf = s.values.get('delta_wf_pct', ('',))[0]
        rows.append(f'{s.cycle},{s.regime},{egt},{wf},{"2.5" if egt != "" else ""}')
    (tmp / 'S.csv').write_text('\n'.join(rows) + '\n')
    (tmp / 'W.csv').write_text('cycle\n80\n160\n')
    import yaml
    (tmp / 'F.yaml').write_text(yaml.safe_dump(curved_table().as_dict()))
    return tmp


def _args(files, *extra, snapshots='S.csv'):
    return ['estimate', '--doses', str(files / 'D.csv'), '--snapshots', str(files / snapshots),
            '--washes', str(files / 'W.csv'), '--fingerprints', str(files / 'F.yaml'),
            '--samples', '200', *extra]


def test_estimate_snapshots_keys(files, capsys):
    assert main([*_args(files, '--future-dose-mg', '600'), '--json']) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ('cycles', 'exposure_multiplier', 'delta_eta', 'cycles_to_threshold',
                'offsets', 'other_trend', 'consistency', 'egt_margin_loss_K', 'cramer_rao'):
        assert key in out
    assert out['cycles'] == 240
    assert set(out['offsets']) == {'takeoff', 'cruise'}
    assert set(out['offsets']['takeoff']['delta_egt_K']) == {'mean', 'sd'}
    assert set(out['egt_margin_loss_K']) >= {'mean', 'sd'}
    assert out['recovery_fraction'] is not None  # the washes state none: estimated
    m = out['exposure_multiplier']
    assert m['p05'] < m['mean'] < m['p95']


def _write(files, name, text):
    (files / name).write_text(text, encoding='utf-8')
    return name


BAD = [
    (['--samples', '0'], 'S.csv', '--samples'),
    (['--samples', '-5'], 'S.csv', '--samples'),
    (['--future-dose-mg', '0'], 'S.csv', '--future-dose-mg'),
]


@pytest.mark.parametrize(('extra', 'snap', 'field'), BAD)
def test_bad_arguments(files, capsys, extra, snap, field):
    assert main(_args(files, *extra, snapshots=snap)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]


@pytest.mark.parametrize(('text', 'field'), [
    ('cycle,regime,delta_egt_K\n1,climb,3.0\n', 'regime'),
    ('cycle,regime,delta_egt_K,delta_t3_K\n1,takeoff,3.0,1\n', 'delta_t3_K'),
    ('cycle,regime,delta_egt_K\n1,takeoff,900\n', 'delta_egt_K'),
    ('cycle,regime,delta_egt_K\n1,takeoff,1\n1,takeoff,2\n', 'second takeoff'),
])
def test_bad_snapshot_files(files, capsys, text, field):
    name = _write(files, 'bad.csv', text)
    assert main([*_args(files, '--future-dose-mg', '600', snapshots=name)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]


def test_bom_header_is_read(files):
    text = (files / 'S.csv').read_text()
    (files / 'bom.csv').write_bytes(b'\xef\xbb\xbf' + text.encode())
    assert read_snapshots(files / 'bom.csv', 240) == read_snapshots(files / 'S.csv', 240)


def test_measured_loss_beyond_reach_is_refused(tmp_path, capsys):
    """delta_eta -0.2 is ~60 times the model's asymptotic loss (Sec. 4.3 of the paper)."""
    (tmp_path / 'D.csv').write_text('dose_mg\n' + '600\n' * 10)
    (tmp_path / 'M.csv').write_text('cycle,delta_eta\n5,-0.001\n10,-0.2\n')
    rc = main(['estimate', '--doses', str(tmp_path / 'D.csv'), '--measurements',
               str(tmp_path / 'M.csv'), '--future-dose-mg', '600'])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'delta_eta' in err[0] and 'cycle 10' in err[0]


def test_library_refuses_zero_samples():
    with pytest.raises(HpcFoulError, match='samples'):
        estimate_snapshots(doses_mg=[600.0], snapshots=[], table=curved_table(),
                           future_dose_mg=600.0, samples=0)
