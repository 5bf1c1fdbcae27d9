"""Columnar replay (issue 13 item 1) equals the per-sample tracker, sample for sample.

The reference is :meth:`EngineTracker.submit` fed the samples of
:func:`hpcfoul_ros.bag.iter_bag_samples` one by one (docs/design.md s.5 rules); the columnar
path is :func:`hpcfoul_ros.bag.columns.iter_bag_columns` chunks through
:meth:`EngineTracker.submit_chunk`. Same doses to 1e-12 relative (issue 13), same
rejected counts and reasons, gaps, held values, cycles and resume state.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hpcfoul_ros.bag import FlightBagWriter, iter_bag_samples
from hpcfoul_ros.bag.columns import check_bag_columns, iter_bag_columns
from hpcfoul_ros.cli.bags import SAMPLE_BAGS, write_flight_bag
from hpcfoul_ros.core.chain.engine_flow import SurrogateMassFlow
from hpcfoul_ros.core.chain.environment import default_environments
from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
from hpcfoul_ros.core.chain.parameters import default_engine
from hpcfoul_ros.core.data.flight_synthesis import parse_start, synthesize_flights
from hpcfoul_ros.core.errors import HpcFoulError
from hpcfoul_ros.core.streaming.columnar import SampleColumns
from hpcfoul_ros.core.streaming.tracker import EngineTracker, TrackerConfig
from test.bag_faults import DAMAGES, damaged_copy
from test.stress.test_hostile import hostile_stream

ENGINE = default_engine()
ENVS = default_environments()
PROFILE = default_flight_profile()
FLOW = SurrogateMassFlow(ENGINE.mass_flow)
BAGS = Path(__file__).resolve().parents[1] / 'bags'


def tracker(config: TrackerConfig, state: dict | None = None) -> EngineTracker:
    return EngineTracker(ENGINE, ENVS, PROFILE, FLOW, config, state=state)


def per_sample(samples, config, state=None):
    tr = tracker(config, state)
    after = []
    for x in samples:
        if tr.submit(*x) is not None:
            after.append(tr.to_dict())
    return tr, after


def columnar(chunks, config, state=None, starts=None):
    tr = tracker(config, state)
    after = []
    for i, chunk in enumerate(chunks):
        for _index, _result in tr.submit_chunk(chunk, 0 if starts is None else starts[i]):
            after.append(tr.to_dict())  # lazy: the state at that touchdown
    return tr, after


def assert_same(ref: EngineTracker, got: EngineTracker) -> None:
    a, b = ref.to_dict(), got.to_dict()
    for key in ('rejected_samples', 'last_rejection', 'gaps', 'samples', 'held',
                'last_stamp_ns', 'airborne_since_ns', 'version'):
        assert a[key] == b[key], key
    assert [f['cycle'] for f in a['flights']] == [f['cycle'] for f in b['flights']]
    assert [(f['touchdown_ns'], f['airport'], f['season']) for f in a['flights']] == \
        [(f['touchdown_ns'], f['airport'], f['season']) for f in b['flights']]
    assert_allclose([f['dose_mg'] for f in b['flights']], [f['dose_mg'] for f in a['flights']],
                    rtol=1e-12, atol=0)
    assert_allclose(b['flight_dose_mg'], a['flight_dose_mg'], rtol=1e-12, atol=1e-300)
    for phase, dose in a['phase_dose_mg'].items():
        assert_allclose(b['phase_dose_mg'][phase], dose, rtol=1e-12, atol=1e-300)
    assert_allclose(b['engine_state']['stator_kg'], a['engine_state']['stator_kg'], rtol=1e-12)
    assert_allclose(b['engine_state']['rotor_kg'], a['engine_state']['rotor_kg'], rtol=1e-12)
    assert a['engine_state']['cycles'] == b['engine_state']['cycles']


def _key(sample):
    topic, stamp, value = sample
    nan = isinstance(value, float) and math.isnan(value)
    return topic, stamp, 'NaN' if nan else value, type(value)


def check_bag(bag, config=None):
    config = config or TrackerConfig()
    samples = list(iter_bag_samples(bag))
    chunks = list(iter_bag_columns(bag))
    # the decoder yields exactly the sample reader's samples, in its order
    assert [_key(c.sample(i)) for c in chunks for i in range(len(c))] == \
        [_key(x) for x in samples]
    ref, ref_after = per_sample(samples, config)
    got, got_after = columnar(chunks, config)
    assert_same(ref, got)
    assert len(ref_after) == len(got_after) == ref.model.state.cycles
    for a, b in zip(ref_after, got_after):  # the state at each touchdown (checkpoints)
        assert a['rejected_samples'] == b['rejected_samples'] and a['samples'] == b['samples']
        assert a['last_stamp_ns'] == b['last_stamp_ns'] and a['held'] == b['held']
        assert_allclose(b['last_flight_dose_mg'], a['last_flight_dose_mg'], rtol=1e-12)
    return ref, got


@pytest.mark.parametrize('name', sorted(SAMPLE_BAGS))
def test_sample_bags_replay_the_same(name):
    ref, _got = check_bag(BAGS / name)
    assert ref.model.state.cycles == SAMPLE_BAGS[name]['flights']


@pytest.mark.parametrize('seed', range(4))
def test_noisy_dropout_bags_replay_the_same(tmp_path, seed):
    rng = np.random.default_rng(seed)
    streams = synthesize_flights(
        PROFILE, ENVS, None, parse_start('2026-03-01T06:00:00Z'), 3, route=('RAK', 'PEK'),
        noise=float(rng.uniform(0.5, 3.0)), dropout=float(rng.uniform(0.01, 0.3)),
        noise_seed=seed, include_mach=bool(seed % 2), parked_period_s=60.0 * (seed % 3))
    bag = write_flight_bag(streams, tmp_path / 'noisy', compress=bool(seed % 2))
    ref, _ = check_bag(bag, TrackerConfig(max_sample_gap_s=5.0))
    assert ref.gaps > 0 and ref.model.state.cycles >= 1


def _writable(stream):
    """The hostile generator's messages a std_msgs bag can carry (types fixed per topic)."""
    out = []
    for topic, stamp, value in stream:
        if stamp < 0 or topic == 'bogus_topic':
            continue
        if topic in ('flight_phase', 'airport'):
            if isinstance(value, str):
                out.append((topic, stamp, value))
        elif type(value) is float:
            if topic in ('n1', 'mach') and math.isfinite(value) and abs(value) > 3e38:
                continue  # not a float32
            out.append((topic, stamp, value))
    return out


@pytest.mark.parametrize('seed', range(3))
def test_hostile_generator_bags_replay_the_same(tmp_path, seed):
    stream = _writable(hostile_stream(6000, seed))
    bag = tmp_path / 'hostile'
    with FlightBagWriter(bag, compress=seed == 1) as w:
        w.write_samples(stream)
    ref, _ = check_bag(bag, TrackerConfig(min_airborne_s=60.0))
    assert ref.rejected_samples > 500 and ref.model.state.cycles > 5 and ref.gaps > 0


@pytest.mark.parametrize('seed', range(25))
def test_hostile_columns_any_chunking_resume_and_start(seed):
    # Chunks cut anywhere, a skipped prefix (start), a resumed state with a later clock
    # (backwards rejections), unsorted chunks (per-sample fallback): same as submit().
    rnd = random.Random(seed)
    stream = [x for x in hostile_stream(3000, seed + 100)
              if isinstance(x[2], str) or type(x[2]) is float]
    stream = [(t if t != 'bogus_topic' else 'n1', max(s, 0), v) for t, s, v in stream]
    if seed % 5:
        stream.sort(key=lambda x: x[1])
    config = TrackerConfig(max_sample_gap_s=10.0, min_airborne_s=3.0,
                           season=rnd.choice(['auto', 'JJA']))
    warm = per_sample(stream[:200], config)[0].to_dict()
    rest = stream[200:]
    ref, ref_after = per_sample(rest, config, warm)
    chunks, starts, i = [], [], 0
    while i < len(rest):
        n = rnd.randint(1, 400)
        skip = rnd.randint(0, 3) if rnd.random() < 0.3 else 0
        # a prefix the cursor skipped: samples the chunk holds but that are not applied
        pad = [('n1', 0, 50.0)] * skip
        chunks.append(SampleColumns.from_samples(pad + rest[i:i + n]))
        starts.append(skip)
        i += n
    got, got_after = columnar(chunks, config, warm, starts)
    assert_same(ref, got)
    assert len(ref_after) == len(got_after)
    for a, b in zip(ref_after, got_after):
        assert (a['samples'], a['rejected_samples'], a['last_rejection'], a['gaps']) == \
            (b['samples'], b['rejected_samples'], b['last_rejection'], b['gaps'])


def test_chunk_mid_flight_resume_continues_exactly(tmp_path):
    # A state saved between chunks (to_dict) resumes into the same numbers.
    bag = BAGS / 'rak_jja_day'
    chunks = list(iter_bag_columns(bag))
    whole, _ = columnar(chunks, TrackerConfig())
    first = tracker(TrackerConfig())
    for _ in first.submit_chunk(chunks[0]):
        pass
    resumed, _ = columnar(chunks[1:], TrackerConfig(), first.to_dict())
    assert resumed.to_dict() == whole.to_dict()


@pytest.mark.parametrize('damage', DAMAGES)
def test_damaged_bags_raise_what_the_sample_reader_raises(tmp_path, damage):
    bad = damaged_copy(BAGS / 'rak_jja_day', tmp_path / 'bad', damage)
    with pytest.raises(HpcFoulError) as want:
        list(iter_bag_samples(bad))
    with pytest.raises(HpcFoulError) as got:
        list(iter_bag_columns(bad))
    assert str(got.value) == str(want.value)
    with pytest.raises(HpcFoulError) as checked:
        check_bag_columns(bad)
    assert str(checked.value) == str(want.value)


def test_check_bag_columns_counts_every_record():
    from hpcfoul_ros.bag import check_bag

    for name in SAMPLE_BAGS:
        assert check_bag_columns(BAGS / name) == check_bag(BAGS / name)


def test_open_bag_then_columns_equals_its_samples():
    from hpcfoul_ros.bag import flight_bag_columns, open_bag

    for name in SAMPLE_BAGS:
        want = [_key(x) for x in open_bag(BAGS / name).samples()]
        chunks = flight_bag_columns(open_bag(BAGS / name, check=False))
        assert [_key(c.sample(i)) for c in chunks for i in range(len(c))] == want


@pytest.mark.parametrize('seed', range(20))
def test_rows_read_past_the_end_as_zeros(seed):
    # bag.columns._rows copies only a zero-padded tail; the reference pads the whole
    # buffer (what it did before) and gathers every window byte by byte.
    from hpcfoul_ros.bag.columns import _rows

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 200))
    b = rng.integers(0, 256, n, dtype=np.uint8)
    width = int(rng.integers(1, 60))
    at = rng.integers(0, n, int(rng.integers(0, 40)))
    if seed % 2:
        at = np.sort(at)
    padded = np.concatenate([b, np.zeros(width, dtype=np.uint8)])
    want = np.array([padded[a:a + width] for a in at.tolist()], dtype=np.uint8)
    got = _rows(b, at, width)
    assert got.shape == (at.size, width)
    assert (got == want.reshape(at.size, width)).all()
    assert _rows(b, at[:0], n + width).shape == (0, n + width)  # no offset, short buffer


def test_index_listing_an_offset_twice_is_one_record(tmp_path):
    # A MessageIndex per channel (each a sorted run), one offset listed by two of them:
    # bag.columns._index_offsets gives every offset once, in order.
    import struct

    from hpcfoul_ros.bag.columns import _index_offsets
    from hpcfoul_ros.bag.mcap_reader import Segment

    records = b'\0' * 100
    runs = [[0, 40, 80], [10, 40, 90], [20]]
    index = b''
    for channel, run in enumerate(runs):
        entries = b''.join(struct.pack('<QQ', 1000 + off, off) for off in run)
        body = struct.pack('<HI', channel, len(entries)) + entries
        index += struct.pack('<BQ', 0x07, len(body)) + body
    path = tmp_path / 'chunk.bin'
    path.write_bytes(records + index)
    seg = Segment(path, 0, len(records), '', len(records), 0, 0, 0)
    with path.open('rb') as fh:
        got = _index_offsets(fh, seg)
    assert got.tolist() == sorted({off for run in runs for off in run})
