"""``hpcfoul import``, ``replay --table``, ``dose --trajectory``, ``routes --trajectories``.

Fixtures: test/data/flightdata/ (made by test/flightdata_fixtures.py, checked here to be
exactly what the generator makes). The agreement tests compare three paths that share
no integration code: the tracker replaying the imported bag (float32 N1/Mach topics,
docs/design.md s.5), the tracker fed from the file, and the vectorised Layer 1 dose
(core/chain/dose.py) of ``dose --trajectory``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from hpcfoul_ros.bag.flight_files import read_columns, write_columns
from hpcfoul_ros.cli.main import main
from hpcfoul_ros.core.data.adsb_synthesis import QAR_COLUMNS, QAR_UNITS
from test.timing import deadline

from .flightdata_fixtures import DATA_DIR, fixtures

ADSB = DATA_DIR / 'adsb_rak_lpa_jja.csv'
TWO = DATA_DIR / 'adsb_two_aircraft_djf.csv'
QAR = DATA_DIR / 'qar_pek_mam.csv'
QAR_ARGS = ['--format', 'table', '--airport', 'PEK',
            '--columns', ','.join(f'{k}={v}' for k, v in QAR_COLUMNS.items()),
            '--units', ','.join(f'{k}={v}' for k, v in QAR_UNITS.items())]
# float32 N1/Mach in the bag (std_msgs/Float32) vs float64 from the file: ~1e-7 relative.
BAG_RTOL = 1e-6


def run(capsys, *argv):
    code = main([*map(str, argv), '--json'])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    return json.loads(cap.out)


def fail(capsys, *argv):
    code = main([*map(str, argv)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count('\n') == 1
    return err


def test_fixtures_match_the_generator():
    for name, syn in fixtures().items():
        got = read_columns(DATA_DIR / name)
        assert list(got) == list(syn.columns), name
        for key, col in syn.columns.items():
            assert got[key] == [str(v) for v in col], (name, key)


def doses_through_all_paths(capsys, tmp_path, src, *extra):
    imp = run(capsys, 'import', src, '--out', tmp_path / 'bag', *extra)
    bag = run(capsys, 'replay', tmp_path / 'bag')
    table = run(capsys, 'replay', '--table', src, *extra)
    dose = run(capsys, 'dose', '--trajectory', src, *extra)
    return imp, bag, table, dose


@pytest.mark.parametrize('src, extra', [(ADSB, []), (TWO, ['--icao24', '4ca000']),
                                        (QAR, QAR_ARGS)])
def test_import_replay_and_dose_trajectory_agree(capsys, tmp_path, src, extra):
    imp, bag, table, dose = doses_through_all_paths(capsys, tmp_path, src, *extra)
    for key in ('flights', 'messages', 'n1_estimated', 'phases_detected', 'airport'):
        assert key in imp
    assert imp['flights'] == len(dose['flights']) == bag['cycles'] == table['cycles'] >= 1
    want = [f['dose_mg'] for f in dose['flights']]
    np.testing.assert_allclose([f['dose_mg'] for f in table['flights']], want, rtol=1e-9)
    np.testing.assert_allclose([f['dose_mg'] for f in bag['flights']], want, rtol=BAG_RTOL)
    np.testing.assert_allclose(bag['in_flight_dose_mg'], dose['pending_dose_mg'],
                               rtol=BAG_RTOL)
    assert [f['touchdown_ns'] for f in bag['flights']] == imp['touchdowns_ns']
    assert table['n1_estimated'] == dose['n1_estimated'] == imp['n1_estimated'] == (
        src != QAR)
    assert bag['gaps'] == table['gaps'] == dose['gaps']
    # the bag carries how N1 and the phases were obtained; its replay says so
    assert bag['n1_estimated'] == imp['n1_estimated']
    assert bag['phases_detected'] == imp['phases_detected'] is True


def test_qar_parquet_equals_csv(capsys, tmp_path):
    cols = read_columns(QAR)
    typed = {k: np.array(v, dtype=float) for k, v in cols.items()}
    typed[QAR_COLUMNS['onground']] = np.array(cols[QAR_COLUMNS['onground']]) == '1'
    pq = write_columns(typed, tmp_path / 'qar.parquet')
    a = run(capsys, 'dose', '--trajectory', QAR, *QAR_ARGS)
    b = run(capsys, 'dose', '--trajectory', pq, *QAR_ARGS)
    assert a['dose_mg'] == b['dose_mg'] and a['n1_estimated'] is False


def test_import_adsb_summary(capsys, tmp_path):
    imp = run(capsys, 'import', ADSB, '--out', tmp_path / 'b.mcap', '--single-mcap')
    assert imp['airport'] == 'RAK' and imp['airports'] == ['RAK', 'LPA']
    assert imp['n1_estimated'] and imp['phases_detected'] and imp['flights'] == 2
    assert imp['duplicates'] > 0 and imp['reordered'] and imp['out'].endswith('.mcap')
    assert [(g['origin'], g['destination']) for g in imp['legs']] == [('RAK', 'LPA'),
                                                                     ('LPA', 'RAK')]


def test_partial_flight_stays_pending(capsys):
    out = run(capsys, 'replay', '--table', TWO, '--icao24', '4ca001')
    assert out['cycles'] == 0 and out['in_flight_dose_mg'] > 0
    assert out['import']['pending_flight']


@pytest.mark.parametrize('argv, message', [
    (['import', TWO, '--out', 'x'], 'pick one with --icao24'),
    (['dose', '--trajectory', QAR, '--format', 'table', '--airport', 'PEK',
      '--columns', 'time=UTC_SECONDS,altitude=ALT_STD', '--units', 'time=epoch_s,altitude=yd'],
     '--units altitude=yd: unknown unit'),
    (['dose', '--trajectory', QAR, '--format', 'table', '--airport', 'PEK',
      '--columns', 'altitude=ALT_STD', '--units', 'altitude=ft'],
     'missing required column time'),
    (['dose', '--trajectory', QAR, '--format', 'table',
      '--columns', 'time=UTC_SECONDS,altitude=ALT_STD,groundspeed=GS',
      '--units', 'time=epoch_s,altitude=ft,groundspeed=kt'], 'give --airport CODE'),
    (['replay'], 'give a BAG'),
    (['dose', '--airport', 'RAK'], '--season is required'),
])
def test_refusals_one_line(capsys, tmp_path, argv, message):
    argv = [str(tmp_path / a) if a == 'x' else a for a in argv]
    assert message in fail(capsys, *argv)


def test_routes_trajectories_figure(capsys, tmp_path):
    traj = tmp_path / 'adsb'
    traj.mkdir()
    for src in (ADSB, TWO):
        (traj / src.name).write_bytes(src.read_bytes())
    out = run(capsys, 'routes', '--trajectories', traj, '--figure', tmp_path / 'r.png')
    assert {f['file'] for f in out['flights']} == {ADSB.name, TWO.name}
    assert set(out['airports']) == {'RAK', 'LPA'}
    dose = run(capsys, 'dose', '--trajectory', ADSB)
    rak = [f['dose_mg'] for f in out['flights'] if f['file'] == ADSB.name
           and f['origin'] == 'RAK']
    assert rak == [f['dose_mg'] for f in dose['flights'] if f['origin'] == 'RAK']
    g = out['airports']['RAK']
    assert g['p10_mg'] <= g['median_mg'] <= g['p90_mg'] and 'JJA' in g['generic_mg']
    assert (tmp_path / 'r.png').stat().st_size > 10_000 and (tmp_path / 'r.json').is_file()


def test_recorded_phase_column_is_used_not_detected(capsys, tmp_path):
    """A table with a phase column: phases are taken as recorded (phases_detected false);
    recording the detected phases gives the detected run's doses back."""
    from hpcfoul_ros.core.chain.environment import load_environments
    from hpcfoul_ros.core.chain.flight_profile import load_flight_profile
    from hpcfoul_ros.core.data.flight_series import build_series
    from hpcfoul_ros.core.data.trajectory import parse_column_map, table_trajectory

    cols = read_columns(QAR)
    cmap, units = parse_column_map(QAR_ARGS[5], 'c'), parse_column_map(QAR_ARGS[7], 'u')
    detected = build_series(table_trajectory(cols, cmap, units), load_environments(),
                            load_flight_profile(), airport='PEK')
    n = len(cols[QAR_COLUMNS['time']])
    assert len(detected) == n  # no row dropped or merged: phases line up with the rows
    cols['PHASE'] = detected.phase.tolist()
    src = write_columns(cols, tmp_path / 'qar_phase.csv')
    argv = [*QAR_ARGS[:5], QAR_ARGS[5] + ',phase=PHASE', *QAR_ARGS[6:]]
    rec = run(capsys, 'dose', '--trajectory', src, *argv)
    det = run(capsys, 'dose', '--trajectory', QAR, *QAR_ARGS)
    assert rec['phases_detected'] is False and det['phases_detected'] is True
    np.testing.assert_allclose(rec['dose_mg'], det['dose_mg'], rtol=1e-12)


def test_adsb_parquet_with_timestamp_type_equals_csv(capsys, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = read_columns(ADSB)
    stamps = np.array([np.datetime64(s.replace('+00:00', '')) for s in cols['timestamp']],
                      dtype='datetime64[ns]')
    nums = ('latitude', 'longitude', 'altitude', 'groundspeed', 'vertical_rate', 'track')
    table = pa.table({'timestamp': pa.array(stamps, type=pa.timestamp('ns', tz='UTC')),
                      'icao24': cols['icao24'], 'callsign': cols['callsign'],
                      **{k: pa.array([float(x) for x in cols[k]]) for k in nums},
                      'onground': pa.array([x == 'True' for x in cols['onground']])})
    pq.write_table(table, tmp_path / 'a.parquet')
    a = run(capsys, 'dose', '--trajectory', ADSB)
    b = run(capsys, 'dose', '--trajectory', tmp_path / 'a.parquet')
    assert a['dose_mg'] == b['dose_mg'] and len(a['dose_mg']) == 2


def test_parquet_text_columns_read_as_arrays_like_csv(capsys, tmp_path):
    """Text columns of a Parquet file come as numpy arrays from the Arrow buffers (no str
    per row, issue 21 item 6): nulls, unequal lengths, several row groups and non-ASCII
    text read as their values; the stamps parse to what the CSV gives."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({'s': ['ab', None, 'c', '', 'xyz', 'Zürich', '  pad  ']})
    pq.write_table(table, tmp_path / 't.parquet', row_group_size=3)
    got = read_columns(tmp_path / 't.parquet')['s']
    assert isinstance(got, np.ndarray)
    assert [str(v) for v in got.astype(str)] == ['ab', '', 'c', '', 'xyz', 'Zürich', '  pad  ']
    cols = read_columns(ADSB)
    pq.write_table(pa.table({k: pa.array(v) for k, v in cols.items()}),
                   tmp_path / 'text.parquet', row_group_size=1000)
    assert isinstance(read_columns(tmp_path / 'text.parquet')['timestamp'], np.ndarray)
    a = run(capsys, 'dose', '--trajectory', ADSB)
    b = run(capsys, 'dose', '--trajectory', tmp_path / 'text.parquet')
    assert a['dose_mg'] == b['dose_mg'] and len(a['dose_mg']) == 2


def test_parquet_nulls_in_ascii_text_numbers_integers_and_booleans(tmp_path):
    """Nulls read from the Arrow validity bitmaps (docs/design.md s.9 cell rules): an empty
    text, NaN for a number, an integer or a boolean (1.0 / 0.0 otherwise), across row
    groups; ASCII text takes the bytes path, which the non-ASCII case above does not."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    nan = float('nan')
    table = pa.table({'s': ['ab', None, 'c', 'xyz', None, 'q'],
                      'x': [1.5, None, 3.0, None, 5.0, 6.0],
                      'i': pa.array([1, None, 3, 4, 5, None], pa.int32()),
                      'b': [True, None, False, True, None, False]})
    pq.write_table(table, tmp_path / 'n.parquet', row_group_size=4)
    got = read_columns(tmp_path / 'n.parquet')
    assert got['s'].tolist() == [b'ab', b'', b'c', b'xyz', b'', b'q']
    np.testing.assert_array_equal(got['x'], [1.5, nan, 3.0, nan, 5.0, 6.0])
    np.testing.assert_array_equal(got['i'], [1.0, nan, 3.0, 4.0, 5.0, nan])
    np.testing.assert_array_equal(got['b'], [1.0, nan, 0.0, 1.0, nan, 0.0])


def test_node_bag_replay_diagnostics_say_n1_estimated(capsys, tmp_path):
    """The node replaying an imported ADS-B bag: every flight-dose status says
    n1_estimated true (and phases_detected), its cycles equal `dose --trajectory`.
    ROS domain 71 (this file's range 71-79), loopback only."""
    import subprocess
    import sys
    from pathlib import Path

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from test.node_harness import ros_env

    run(capsys, 'import', ADSB, '--out', tmp_path / 'bag')
    out, state = tmp_path / 'output', tmp_path / 'state.json'
    cmd = [str(Path(sys.executable).parent / 'fouling_node'), '--ros-args',
           '-p', f'bag:={tmp_path / "bag"}', '-p', f'state_file:={state}',
           '-p', f'record_output:={out}']
    res = subprocess.run(cmd, env=ros_env(71), capture_output=True, text=True,
                         timeout=deadline(75))
    assert res.returncode == 0, res.stderr + res.stdout
    ts = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([out], default_typestore=ts) as reader:
        conns = [c for c in reader.connections if c.topic == '/diagnostics']
        msgs = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages(conns)]
    doses = [s for m in msgs for s in m.status if s.name == 'fouling_node: flight dose']
    assert doses
    for status in doses:
        values = {kv.key: kv.value for kv in status.values}
        assert values['n1_estimated'] == 'true' and values['phases_detected'] == 'true'
    tracker = json.loads(state.read_text())['tracker']
    dose = run(capsys, 'dose', '--trajectory', ADSB)
    np.testing.assert_allclose([f['dose_mg'] for f in tracker['flights']], dose['dose_mg'],
                               rtol=BAG_RTOL)


def test_any_airport_by_icao_or_iata_with_the_default_profile(capsys, tmp_path):
    # EHAM is not in config/environments.yaml: position and elevation from airportsdata,
    # the dust profile the file's default_profile (BCN), named in every output.
    dose = run(capsys, 'dose', '--trajectory', ADSB, '--airport', 'EHAM')
    label = dose['profiles']['EHAM']
    assert label.startswith('default (BCN profile')
    assert run(capsys, 'dose', '--trajectory', ADSB, '--airport', 'AMS')['profiles'] == {
        'EHAM': label}
    imp = run(capsys, 'import', ADSB, '--airport', 'EHAM', '--out', tmp_path / 'eham')
    assert imp['profiles'] == {'EHAM': label} and imp['airports'] == ['EHAM']
    bag = run(capsys, 'replay', tmp_path / 'eham')  # the bag names EHAM's position
    assert bag['rejected_samples'] == 0 and {f['airport'] for f in bag['flights']} == {'EHAM'}
    assert bag['profiles'] == {'EHAM': 'default (environments.yaml default_profile)'}
    np.testing.assert_allclose([f['dose_mg'] for f in bag['flights']], dose['dose_mg'],
                               rtol=BAG_RTOL)
    main(['dose', '--trajectory', str(ADSB), '--airport', 'EHAM'])
    assert 'dust profile EHAM: default (BCN profile' in capsys.readouterr().out


def test_gaps_and_the_dose_they_left_out_are_shown(capsys):
    # 1-10 s spacing: a 5 s limit leaves out intervals in every phase
    short = run(capsys, 'dose', '--trajectory', ADSB, '--max-sample-gap', '5')
    assert short['gaps'] > 0 and short['gap_dose_mg'] > 0
    # the hold rule: counting the gaps adds exactly the held rate over them
    full = run(capsys, 'dose', '--trajectory', ADSB, '--max-sample-gap', '1e6')
    assert full['gaps'] == 0
    total = lambda d: sum(d['dose_mg']) + d['pending_dose_mg']  # noqa: E731
    np.testing.assert_allclose(total(full) - total(short), short['gap_dose_mg'], rtol=1e-9)
    main(['dose', '--trajectory', str(ADSB), '--max-sample-gap', '5'])
    assert f'{short["gap_dose_mg"]:.1f} mg left out' in capsys.readouterr().out


def test_routes_batch_reports_unplaced_aircraft_and_goes_on(capsys, tmp_path):
    cols = read_columns(TWO)
    lost = '4ca001'
    cols['latitude'] = ['0.5' if i == lost else v for i, v in zip(cols['icao24'],
                                                                   cols['latitude'])]
    traj = tmp_path / 'adsb'
    traj.mkdir()
    write_columns(cols, traj / 'two.csv')
    (traj / ADSB.name).write_bytes(ADSB.read_bytes())
    (traj / 'broken.csv').write_text('timestamp,icao24\n')
    out = run(capsys, 'routes', '--trajectories', traj)
    why = {f['icao24']: f for f in out['failures']}
    assert set(why) == {lost, None}
    assert why[lost]['file'] == 'two.csv' and 'no airport at either end' in why[lost]['why']
    assert why[lost]['start'].startswith('20') and why[None]['file'] == 'broken.csv'
    assert {f['file'] for f in out['flights']} == {'two.csv', ADSB.name}
    assert {s['icao24'] for s in out['files']['two.csv']} == {'4ca000'}
    main(['routes', '--trajectories', str(traj)])
    assert f'not placed: {lost} ' in capsys.readouterr().out


def test_import_each_aircraft_writes_placed_bags_and_lists_the_rest(capsys, tmp_path):
    cols = read_columns(TWO)
    lost = '4ca001'
    cols['latitude'] = ['0.5' if i == lost else v for i, v in zip(cols['icao24'],
                                                                   cols['latitude'])]
    src = write_columns(cols, tmp_path / 'two.csv')
    out = run(capsys, 'import', src, '--each-aircraft', '--out', tmp_path / 'fleet')
    assert [a['icao24'] for a in out['aircraft']] == ['4ca000']
    assert [f['icao24'] for f in out['failures']] == [lost]
    assert 'no airport at either end' in out['failures'][0]['why']
    lines = (tmp_path / 'fleet' / 'manifest.csv').read_text().splitlines()
    assert lines == ['engine_serial,bag', '4ca000,4ca000']
    one = run(capsys, 'dose', '--trajectory', src, '--icao24', '4ca000')
    bag = run(capsys, 'replay', tmp_path / 'fleet' / '4ca000')
    np.testing.assert_allclose([f['dose_mg'] for f in bag['flights']], one['dose_mg'],
                               rtol=BAG_RTOL)
