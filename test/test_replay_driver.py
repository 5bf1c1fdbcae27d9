"""The one replay driver (hpcfoul_ros.bag.replay): resume rule, chunks, salvage (issues 10, 14).

* :class:`ReplayCursor`: the chunk form of the resume rule equals the per-sample form,
  for every kind of stored record (same bag by count, another bag by time, another bag
  with the absorbed instant's count), over seeded cases;
* :class:`ReplayDriver`: samples, chunks through the per-sample fallback and chunks
  through ``EngineTracker.submit_chunk`` leave the same state and checkpoint the same
  positions; a replay resumed from any touchdown checkpoint ends where one uninterrupted
  replay ends;
* salvage (docs/design.md s.5, issue 14 item 4): a bag cut at seeded offsets is replayed with
  ``salvage``; replaying the whole recording afterwards on the same state counts no
  flight twice: it ends in the state of one replay of the whole recording.

Bags are written into ``tmp_path`` by the ``mcap`` library with small chunks, so cuts
(and chunk boundaries) fall inside groups of samples of one instant.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from numpy.testing import assert_allclose

from hpcfoul_ros.bag import TOPIC_TYPES, encode_float32, encode_float64, encode_string
from hpcfoul_ros.bag.bag_replay import replay_bag
from hpcfoul_ros.bag.replay import ReplayDriver, SampleChunk
from hpcfoul_ros.bag.replay_cursor import ReplayCursor
from hpcfoul_ros.core.chain.environment import default_environments
from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
from hpcfoul_ros.core.data.flight_synthesis import parse_start, synthesize_flights
from hpcfoul_ros.core.model_setup import ModelSetup
from hpcfoul_ros.core.streaming.columnar import SampleColumns
from hpcfoul_ros.core.streaming.tracker import EngineTracker, TrackerConfig
from test.timing import deadline

SETUP = ModelSetup.load()
ENCODE = {'std_msgs/msg/String': encode_string, 'std_msgs/msg/Float64': encode_float64,
          'std_msgs/msg/Float32': encode_float32}
CUTS = 8  # seeded cut offsets of the salvage skip-rule test


def streams(flights: int, start: str = '2026-07-01T05:00:00Z'):
    return synthesize_flights(default_flight_profile(), default_environments(), 'RAK',
                              parse_start(start), flights, rate_hz=0.5)


def mcap_bag(path: Path, messages, chunk_size: int = 4096) -> Path:
    """A single-file flight bag written by the ``mcap`` library (small zstd chunks)."""
    with path.open('wb') as fh:
        w = McapWriter(fh, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start(profile='ros2')
        chans = {}
        for topic, msgtype in TOPIC_TYPES.items():
            sid = w.register_schema(msgtype, 'ros2msg', b'')
            chans[topic] = w.register_channel(topic, 'cdr', sid)
        for seq, (topic, t, value) in enumerate(messages):
            w.add_message(chans[topic], t, ENCODE[TOPIC_TYPES[topic]](value), t, seq)
        w.finish()
    return path


def tracker(state=None) -> EngineTracker:
    return EngineTracker(SETUP.engine, SETUP.environments, SETUP.profile, SETUP.flow,
                         TrackerConfig(season='auto'), state=state)


def same_state(a: EngineTracker, b: EngineTracker) -> None:
    """Equal deposition state and flights (1e-12: batch boundaries of the dose sum)."""
    sa, sb = a.model.state, b.model.state
    assert sa.cycles == sb.cycles
    assert_allclose(sa.stator_kg, sb.stator_kg, rtol=1e-12)
    assert_allclose(sa.rotor_kg, sb.rotor_kg, rtol=1e-12)
    assert [f['touchdown_ns'] for f in a.flights] == [f['touchdown_ns'] for f in b.flights]
    assert_allclose([f['dose_mg'] for f in a.flights], [f['dose_mg'] for f in b.flights],
                    rtol=1e-12)
    assert_allclose(a.flight_dose_mg, b.flight_dose_mg, rtol=1e-12, atol=1e-12)
    assert a.samples == b.samples and a.rejected_samples == b.rejected_samples


# ------------------------------------------------------------------- cursor
@pytest.mark.parametrize('seed', range(40))
def test_cursor_chunks_equal_samples_for_every_record_kind(seed):
    # (moved here from test_columnar: the chunk rule is the driver's cursor, tested with
    # every record kind, the absorbed-instant tail included)
    rnd = random.Random(seed)
    stamps = sorted(rnd.randrange(0, 60) * 10**9 for _ in range(240))  # many equal stamps
    ident = {'path': 'x', 'digest': 'd', 'message_count': len(stamps)}
    last = rnd.choice([None, 0, stamps[rnd.randrange(len(stamps))], 10**12])
    pick = stamps[rnd.randrange(len(stamps))]
    stored = rnd.choice([
        None,
        {'digest': 'd', 'consumed': rnd.randrange(0, 260)},
        {'digest': 'other', 'consumed': 3},
        # another recording, absorbed up to the k-th sample of instant `pick`
        {'digest': 'other', 'consumed': 9, 'last_stamp_ns': last, 'tail_stamp_ns': pick,
         'tail_count': rnd.randrange(0, 6)},
        {'digest': 'other', 'consumed': 9, 'last_stamp_ns': -1, 'tail_stamp_ns': pick,
         'tail_count': 2},  # stale: the state moved on since (falls back to the time rule)
    ])
    one = ReplayCursor(ident, stored, last)
    kept = [s for _t, s, _v in one.samples(('n1', s, 1.0) for s in stamps)]
    two = ReplayCursor(ident, stored, last)
    got, i = [], 0
    while i < len(stamps):
        n = rnd.randint(1, 30)
        chunk = np.array(stamps[i:i + n], dtype=rnd.choice([np.uint64, np.int64]))
        got.extend(int(s) for s in chunk[two.skip_prefix(chunk):])
        i += n
    assert got == kept
    assert (two.skipped, two.position, two._tail) == (one.skipped, one.position, one._tail)
    assert two.record(True, last) == one.record(True, last)


def test_cursor_tail_record_skips_exactly_the_absorbed_part_of_an_instant():
    ident = {'path': 'x', 'digest': 'new'}
    samples = [('flight_phase', 5, 'climb'), ('altitude', 5, 10.0), ('n1', 5, 90.0),
               ('mach', 5, 0.3), ('altitude', 6, 20.0)]
    first = ReplayCursor({'path': 'cut', 'digest': 'cut'}, None, None)
    taken = list(first.samples(samples[:2]))  # a cut after 2 of the 4 samples at t=5
    rec = first.record(True, 5)
    assert (rec['tail_stamp_ns'], rec['tail_count']) == (5, 2) and len(taken) == 2
    rest = list(ReplayCursor(ident, rec, 5).samples(samples))
    assert rest == samples[2:]  # n1 and mach of t=5 are not lost, nothing is doubled
    # the plain time rule (no tail, e.g. an old state file) absorbs the whole instant
    assert list(ReplayCursor(ident, {'digest': 'cut'}, 5).samples(samples)) == samples[4:]


# ------------------------------------------------------------------- driver
class PlainTracker(EngineTracker):
    """A tracker without the columnar fast path: the driver submits chunks per sample."""

    submit_chunk = None


@pytest.fixture(scope='module')
def messages():
    return list(streams(3).messages())


def _chunks(msgs, rnd, columns: bool):
    i = 0
    while i < len(msgs):
        n = rnd.randint(1, 3000)
        part = msgs[i:i + n]
        if columns:
            yield SampleColumns.from_samples(part)
        else:
            yield SampleChunk([m[0] for m in part], [m[1] for m in part], [m[2] for m in part])
        i += n


@pytest.mark.parametrize('mode', ['columns', 'plain_chunks'])
def test_driver_chunks_equal_samples_and_checkpoint_the_same_positions(messages, mode):
    ident = {'path': 'b', 'digest': 'b'}
    records_a: list[dict] = []
    a = tracker()
    out_a = ReplayDriver(a, ident, checkpoint=records_a.append).run(messages)
    records_b: list[dict] = []
    b = tracker() if mode == 'columns' else PlainTracker(
        SETUP.engine, SETUP.environments, SETUP.profile, SETUP.flow,
        TrackerConfig(season='auto'))
    drv = ReplayDriver(b, ident, checkpoint=records_b.append)
    out_b = drv.run_chunks(_chunks(messages, random.Random(1), mode == 'columns'))
    same_state(a, b)
    assert out_a.record == out_b.record and records_a == records_b
    assert [f.as_dict() for f in out_a.flights] == [f.as_dict() for f in out_b.flights]
    assert len(out_a.flights) == 3 and out_a.applied == len(messages)
    assert [f.cycle for f in out_a.flights] == [1, 2, 3]
    assert out_a.flights[-1].delta_eta == a.result().delta_eta


def test_resume_from_every_touchdown_checkpoint_ends_as_one_replay(messages):
    ident = {'path': 'b', 'digest': 'b'}
    saved: list[tuple[dict, dict]] = []
    ref = tracker()
    ReplayDriver(ref, ident, checkpoint=lambda rec: saved.append((ref.to_dict(), rec))) \
        .run(messages)
    assert len(saved) == 3
    for state, rec in saved:
        again = tracker(state)
        out = ReplayDriver(again, ident, rec).run(messages)
        same_state(again, ref)
        assert out.skipped == rec['consumed'] and out.record['consumed'] == len(messages)


# ------------------------------------------------------------------ salvage
@pytest.fixture(scope='module')
def recording(tmp_path_factory):
    d = tmp_path_factory.mktemp('salvage')
    msgs = list(streams(3).messages())
    full = mcap_bag(d / 'full.mcap', msgs)
    ref = replay_bag(full, SETUP, TrackerConfig(season='auto'), None).tracker
    return d, full, ref


@pytest.mark.parametrize('seed', range(CUTS))
def test_salvaged_then_repaired_bag_counts_no_flight_twice(recording, seed):
    d, full, ref = recording
    data = full.read_bytes()
    cut = random.Random(seed).randrange(len(data) // 20, len(data) - 200)
    part = d / f'cut{seed}.mcap'
    part.write_bytes(data[:cut])  # a power loss: no summary, no footer
    cfg = TrackerConfig(season='auto')
    salvaged = replay_bag(part, SETUP, cfg, None, salvage=True)
    rep = salvaged.salvage
    assert not rep.complete and 0 < rep.messages_recovered < 3 * 10**5
    assert salvaged.outcome.applied == rep.messages_recovered
    assert salvaged.tracker.model.state.cycles <= ref.model.state.cycles
    # the repaired (here: the uncut) recording of the same flights, on the salvaged state
    repaired = replay_bag(full, SETUP, cfg, None, salvaged.tracker.to_dict(), salvaged.record)
    same_state(repaired.tracker, ref)
    assert repaired.skipped_samples == rep.messages_recovered
    # ... and the salvaged copy once more adds nothing
    again = replay_bag(part, SETUP, cfg, None, repaired.tracker.to_dict(), repaired.record,
                       salvage=True)
    same_state(again.tracker, ref)


def test_cli_salvage_keys_and_refusal_without_it(recording, tmp_path):
    d, full, ref = recording
    data = full.read_bytes()
    part = tmp_path / 'cut.mcap'
    part.write_bytes(data[:len(data) * 2 // 3])
    cmd = [sys.executable, '-m', 'hpcfoul_ros.cli', 'replay', str(part), '--json',
           '--state-file', str(tmp_path / 's.json')]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=deadline(75))
    assert res.returncode == 2 and 'truncated MCAP' in res.stderr  # refused as before
    assert not (tmp_path / 's.json').exists()
    res = subprocess.run(cmd + ['--salvage'], capture_output=True, text=True, timeout=deadline(75))
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    direct = replay_bag(part, SETUP, TrackerConfig(season='auto'), None, salvage=True)
    assert out['salvage'] == json.loads(json.dumps(direct.salvage.to_dict()))
    assert out['salvage']['complete'] is False
    assert out['salvage']['messages_recovered'] == out['samples'] + out['rejected_samples']
    assert out['cycles'] == direct.tracker.model.state.cycles
    cmd[4] = str(full)  # then the whole recording, on the salvaged state
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=deadline(75))
    assert res.returncode == 0, res.stderr
    whole = json.loads(res.stdout)
    assert whole['cycles'] == ref.model.state.cycles == 3
    assert [f['touchdown_ns'] for f in whole['flights']] == [
        f['touchdown_ns'] for f in ref.flights]
