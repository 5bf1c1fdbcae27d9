"""Flight-bag I/O: the fast reader against rosbags and mcap-ros2-support, errors, recorder."""

from __future__ import annotations

import os
import random
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap_ros2.reader import read_ros2_messages
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

sys.path.insert(0, str(Path(__file__).parent))
from domains import ros_domain  # noqa: E402

from hpcfoul_ros.bag import (  # noqa: E402
    BagError,
    BagOSError,
    OutputRecorder,
    bag_identity,
    bag_topics,
    check_bag,
    encode_float32,
    encode_float64,
    encode_string,
    iter_bag_samples,
)
from hpcfoul_ros.cli.bags import write_flight_bag
from hpcfoul_ros.core.chain.environment import default_environments
from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
from hpcfoul_ros.core.data.flight_synthesis import parse_start, synthesize_flights
from hpcfoul_ros.core.errors import HpcFoulError
from test.rosbags_reference import rosbags_message_by_message

TS = get_typestore(Stores.ROS2_JAZZY)
# docs/design.md s.5: the node's input types.
EXPECTED_TYPES = {'flight_phase': 'std_msgs/msg/String', 'altitude': 'std_msgs/msg/Float64',
                  'n1': 'std_msgs/msg/Float32', 'mach': 'std_msgs/msg/Float32',
                  'airport': 'std_msgs/msg/String'}


def _streams(flights: int = 2, **kw):
    return synthesize_flights(default_flight_profile(), default_environments(), kw.pop(
        'airport', 'RAK'), parse_start(kw.pop('start', '2026-07-01T05:00:00Z')), flights, **kw)


@pytest.fixture(scope='module')
def flight_bag(tmp_path_factory):
    streams = _streams(2, route=('RAK', 'LPA'), noise=1.0, dropout=0.02, noise_seed=5)
    path = write_flight_bag(streams, tmp_path_factory.mktemp('bags') / 'route')
    return path, streams


def _rosbags_read(path: Path) -> list[tuple[str, str, int, object]]:
    out = []
    with AnyReader([path], default_typestore=TS) as reader:
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            out.append((conn.topic, conn.msgtype, t, msg.data))
    return out


def _raw_writer_bag(path: Path, topics: dict[str, str], messages, storage=StoragePlugin.MCAP):
    """A bag written by rosbags' own Writer (not the project's), typestore serialisation."""
    with Writer(path, version=9, storage_plugin=storage) as w:
        conns = {t: w.add_connection(t, typ, typestore=TS) for t, typ in topics.items()}
        for topic, t, value in messages:
            typ = topics[topic]
            msg = TS.types[typ](data=value)
            w.write(conns[topic], t, TS.serialize_cdr(msg, typ).tobytes())
    return path


# ------------------------------------------------------------------------ CDR
@pytest.mark.parametrize('text', ['', 'a', 'taxi_out', 'parked', 'approach', 'RAK', 'ÅØ-ü',
                                  'x' * 37])
def test_encode_string_matches_rosbags(text):
    ref = TS.serialize_cdr(TS.types['std_msgs/msg/String'](data=text), 'std_msgs/msg/String')
    assert encode_string(text) == ref.tobytes()


@pytest.mark.parametrize('value', [0.0, 1.5, -3.25, 6000.0, 1e-300, 92.123456789])
def test_encode_floats_match_rosbags(value):
    f64 = TS.serialize_cdr(TS.types['std_msgs/msg/Float64'](data=value), 'std_msgs/msg/Float64')
    f32 = TS.serialize_cdr(TS.types['std_msgs/msg/Float32'](data=np.float32(value)),
                           'std_msgs/msg/Float32')
    assert encode_float64(value) == f64.tobytes()
    assert encode_float32(value) == f32.tobytes()


# ---------------------------------------------------------------- read-back
def test_make_bag_readback_rosbags_anyreader(flight_bag):
    path, streams = flight_bag
    ref = _rosbags_read(path)
    counts = {}
    for topic, msgtype, _t, _v in ref:
        assert msgtype == EXPECTED_TYPES[topic]
        counts[topic] = counts.get(topic, 0) + 1
    assert counts == {t: len(s) for t, s in streams.topics.items()}
    ours = list(iter_bag_samples(path))
    # Same messages in the same (log-time) order; values decoded identically.
    assert [(t, s) for t, s, _ in ours] == [(t, s) for t, _m, s, _ in ref]
    for (_, _, v), (_, _, _, r) in zip(ours, ref):
        assert v == (float(r) if isinstance(r, (float, np.floating)) else r)
    assert all(type(v) is (str if t in ('flight_phase', 'airport') else float)
               for t, _, v in ours)


def test_make_bag_readback_mcap_ros2(flight_bag):
    path, streams = flight_bag
    mcap_file = next(path.glob('*.mcap'))
    counts: dict[str, int] = {}
    values: dict[str, list] = {}
    for m in read_ros2_messages(str(mcap_file)):
        assert m.schema.name == EXPECTED_TYPES[m.channel.topic]
        assert m.schema.encoding == 'ros2msg'
        assert m.channel.message_encoding == 'cdr'
        # rosbag2 (Jazzy) restores each topic's QoS on playback from this channel
        # metadata: the node's inputs are reliable, volatile, keep-last 10.
        (qos,) = yaml.safe_load(m.channel.metadata['offered_qos_profiles'])
        assert (qos['reliability'], qos['durability'], qos['history'], qos['depth']) == \
            ('reliable', 'volatile', 'keep_last', 10), qos
        counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
        values.setdefault(m.channel.topic, []).append(m.ros_msg.data)
    assert counts == {t: len(s) for t, s in streams.topics.items()}
    assert values['flight_phase'] == list(streams.topics['flight_phase'].value)
    np.testing.assert_array_equal(values['altitude'], streams.topics['altitude'].value)
    # Float32 topics carry the stream values rounded to float32.
    np.testing.assert_array_equal(np.float32(values['n1']),
                                  np.float32(streams.topics['n1'].value))


def test_metadata_and_channel_qos_consistent(flight_bag):
    import yaml
    from mcap.reader import make_reader

    path, _ = flight_bag
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    meta_qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
                for t in meta['topics_with_message_count']}
    with next(path.glob('*.mcap')).open('rb') as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == 'ros2'
    assert summary.chunk_indexes and all(ci.message_index_offsets
                                         for ci in summary.chunk_indexes)
    for ch in summary.channels.values():
        chan_qos = yaml.safe_load(ch.metadata['offered_qos_profiles'])
        assert chan_qos == meta_qos[ch.topic]
        assert chan_qos[0]['reliability'] == 'reliable'
        schema = summary.schemas[ch.schema_id]
        assert schema.data.decode() == TS.generate_msgdef(schema.name, ros_version=2)[0]


def test_single_mcap_file(tmp_path):
    streams = _streams(1)
    out = write_flight_bag(streams, tmp_path / 'one.mcap', single_file=True)
    assert out.is_file() and not (tmp_path / 'one').exists()
    samples = list(iter_bag_samples(out))
    assert len(samples) == streams.message_count
    assert {t.name: t.message_count for t in bag_topics(out)} == {
        t: len(s) for t, s in streams.topics.items()}


def test_topic_map_and_absolute_names(tmp_path):
    # A bag with ros2-bag-record style names under a namespace.
    msgs = [('/eng1/phase', 10, 'taxi_out'), ('/eng1/alt', 10, 0.0), ('/eng1/n1', 10, 30.0),
            ('/eng1/phase', 20, 'takeoff'), ('/eng1/n1', 20, 80.0), ('/other', 15, 'x')]
    path = _raw_writer_bag(tmp_path / 'ns', {'/eng1/phase': 'std_msgs/msg/String',
                                             '/eng1/alt': 'std_msgs/msg/Float64',
                                             '/eng1/n1': 'std_msgs/msg/Float32',
                                             '/other': 'std_msgs/msg/String'}, msgs)
    got = list(iter_bag_samples(path, {'eng1/phase': 'flight_phase', '/eng1/alt': 'altitude',
                                       'eng1/n1': 'n1'}))
    assert got == [('flight_phase', 10, 'taxi_out'), ('altitude', 10, 0.0), ('n1', 10, 30.0),
                   ('flight_phase', 20, 'takeoff'), ('n1', 20, 80.0)]


def test_out_of_order_messages_sorted_like_rosbags(tmp_path):
    # Messages written in shuffled time order across several 1 MiB chunks.
    rng = random.Random(3)
    stamps = list(range(1, 120001))
    rng.shuffle(stamps)
    topics = ['flight_phase', 'altitude', 'n1']
    msgs = []
    for i, t in enumerate(stamps):
        topic = topics[i % 3]
        msgs.append((topic, t * 1000, 'cruise' if topic == 'flight_phase' else float(i % 97)))
    path = _raw_writer_bag(tmp_path / 'shuffled', dict(zip(topics, [
        'std_msgs/msg/String', 'std_msgs/msg/Float64', 'std_msgs/msg/Float32'])), msgs)
    ours = list(iter_bag_samples(path))
    ref = _rosbags_read(path)
    assert [(a, t, v) for a, t, v in ours] == [(a, t, v) for a, _m, t, v in ref]
    assert [t for _, t, _ in ours] == sorted(t for _, t, _ in ours)


def test_sqlite3_storage_through_rosbags(tmp_path):
    msgs = [('flight_phase', 1, 'taxi_out'), ('altitude', 1, 0.0), ('n1', 1, 30.0),
            ('n1', 2, 31.0)]
    path = _raw_writer_bag(tmp_path / 'db', {'flight_phase': 'std_msgs/msg/String',
                                             'altitude': 'std_msgs/msg/Float64',
                                             'n1': 'std_msgs/msg/Float32'}, msgs,
                           storage=StoragePlugin.SQLITE3)
    assert list(iter_bag_samples(path)) == msgs


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_mcap_ros2_writer_compressed_chunks(tmp_path, compression):
    # An MCAP written by mcap-ros2-support (CRCs on, compressed chunks) with a
    # big-endian-free standard payload: the reader decompresses and checks CRCs.
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer as McapRos2Writer

    path = tmp_path / f'{compression}.mcap'
    kinds = {'flight_phase': 'std_msgs/msg/String', 'altitude': 'std_msgs/msg/Float64',
             'n1': 'std_msgs/msg/Float32'}
    expect = []
    with path.open('wb') as fh:
        w = McapRos2Writer(fh, chunk_size=4096,
                           compression=getattr(CompressionType, compression.upper()))
        schemas = {k: w.register_msgdef(v, TS.generate_msgdef(v, ros_version=2)[0])
                   for k, v in kinds.items()}
        for i in range(3000):
            topic = list(kinds)[i % 3]
            value = 'climb' if topic == 'flight_phase' else float(i)
            w.write_message(topic, schemas[topic], {'data': value}, log_time=1000 + i)
            expect.append((topic, 1000 + i, value))
        w.finish()
    assert list(iter_bag_samples(path)) == expect


# -------------------------------------------------------------------- errors
def test_missing_path(tmp_path):
    with pytest.raises(BagError, match='no such file'):
        iter_bag_samples(tmp_path / 'nope')


def test_os_failures_stay_os_errors(tmp_path, flight_bag):
    # docs/design.md s.7: an operating-system failure is an OSError (errno, filename kept),
    # raised from the original one; it is still caught as HpcFoulError (CLI exit 2).
    import errno
    with pytest.raises(OSError) as exc:
        iter_bag_samples(tmp_path / 'nope')
    err = exc.value
    assert isinstance(err, BagOSError) and isinstance(err, HpcFoulError)
    assert err.errno == errno.ENOENT and err.filename == str(tmp_path / 'nope')
    assert str(err) == f'bag {tmp_path / "nope"}: no such file or directory'
    # A read that fails in the OS: the OSError is the __cause__.
    src = next(flight_bag[0].glob('*.mcap'))
    real_open = Path.open

    def failing_open(self, *args, **kwargs):
        if self.name == src.name:
            raise OSError(errno.EIO, 'Input/output error', str(self))
        return real_open(self, *args, **kwargs)
    import unittest.mock
    with unittest.mock.patch.object(Path, 'open', failing_open), \
            pytest.raises(BagOSError, match='cannot read .Input/output error.') as exc:
        iter_bag_samples(flight_bag[0])
    assert exc.value.errno == errno.EIO and isinstance(exc.value.__cause__, OSError)
    # A format problem is not an OSError.
    bad = tmp_path / 'x.mcap'
    bad.write_bytes(b'not a bag')
    with pytest.raises(BagError) as exc:
        iter_bag_samples(bad)
    assert not isinstance(exc.value, OSError)


def test_unknown_storage(tmp_path, flight_bag):
    import shutil
    path = tmp_path / 'bag'
    shutil.copytree(flight_bag[0], path)
    meta = path / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('storage_identifier: mcap',
                                             'storage_identifier: hdf5'))
    with pytest.raises(BagError, match=r"metadata.yaml: unknown storage_identifier 'hdf5'"):
        iter_bag_samples(path)


def test_directory_without_metadata(tmp_path):
    with pytest.raises(BagError, match='not a rosbag2 directory'):
        iter_bag_samples(tmp_path)


@pytest.mark.parametrize('fraction', [0.5, 0.95, 0.999])
def test_truncated_mcap(tmp_path, flight_bag, fraction):
    src = next(flight_bag[0].glob('*.mcap')).read_bytes()
    path = tmp_path / 'cut.mcap'
    path.write_bytes(src[:int(len(src) * fraction)])
    with pytest.raises(BagError, match=r'cut.mcap: truncated MCAP'):
        iter_bag_samples(path)


def test_not_mcap(tmp_path):
    path = tmp_path / 'x.mcap'
    path.write_bytes(b'hello world, not a bag at all')
    with pytest.raises(BagError, match='not an MCAP file'):
        iter_bag_samples(path)


@pytest.mark.parametrize('seed', range(6))
def test_corrupt_mcap(tmp_path, flight_bag, seed):
    # Overwrite 64 bytes somewhere in the data section with random bytes.
    src = bytearray(next(flight_bag[0].glob('*.mcap')).read_bytes())
    rng = random.Random(seed)
    at = rng.randrange(100, int(len(src) * 0.8))
    src[at:at + 64] = bytes(rng.randrange(256) for _ in range(64))
    path = tmp_path / 'bad.mcap'
    path.write_bytes(bytes(src))
    with pytest.raises(BagError, match=r'bad.mcap: corrupt'):
        for _ in iter_bag_samples(path):
            pass


def test_check_bag_finds_deep_corruption_up_front(tmp_path):
    # check_bag walks every chunk, so a damaged chunk far into the file is reported
    # before a replay consumes (and a node checkpoints) anything.
    from hpcfoul_ros.bag import McapFile

    streams = _streams(8)
    bag = write_flight_bag(streams, tmp_path / 'eight')
    mcap = next(bag.glob('*.mcap'))
    segments = McapFile(mcap).segments
    assert len(segments) >= 3
    assert check_bag(bag)['messages'] == streams.message_count
    last = segments[-1]
    src = bytearray(mcap.read_bytes())
    at = last.offset + last.length // 2
    src[at:at + 32] = b'\xff' * 32
    path = tmp_path / 'deep.mcap'
    path.write_bytes(bytes(src))
    samples = iter_bag_samples(path, check=False)  # footer and topics intact
    with pytest.raises(BagError, match=r'deep.mcap: corrupt'):
        check_bag(path)
    with pytest.raises(BagError, match=r'deep.mcap: corrupt'):
        iter_bag_samples(path)  # default check=True: raised by the call itself
    with pytest.raises(BagError, match=r'deep.mcap: corrupt'):
        for _ in samples:
            pass


def test_corrupt_record_length(tmp_path, flight_bag):
    src = bytearray(next(flight_bag[0].glob('*.mcap')).read_bytes())
    # First record after the magic is the header: make its length absurd.
    src[9:17] = struct.pack('<Q', 2**40)
    path = tmp_path / 'len.mcap'
    path.write_bytes(bytes(src))
    with pytest.raises(BagError, match='corrupt MCAP: record at byte 8'):
        iter_bag_samples(path)


def test_missing_required_topic(tmp_path):
    path = _raw_writer_bag(tmp_path / 'non1', {'flight_phase': 'std_msgs/msg/String',
                                               'altitude': 'std_msgs/msg/Float64'},
                           [('flight_phase', 1, 'taxi_out'), ('altitude', 1, 0.0)])
    with pytest.raises(BagError, match=r'required topic\(s\) missing: n1 \(n1\)'):
        iter_bag_samples(path)


def test_wrong_message_type(tmp_path):
    path = _raw_writer_bag(tmp_path / 'wrong', {'flight_phase': 'std_msgs/msg/String',
                                                'altitude': 'std_msgs/msg/String',
                                                'n1': 'std_msgs/msg/Float32'},
                           [('flight_phase', 1, 'taxi_out'), ('altitude', 1, '0'),
                            ('n1', 1, 30.0)])
    with pytest.raises(BagError, match='topic altitude has type std_msgs/msg/String; '
                                           'altitude expects std_msgs/msg/Float64'):
        iter_bag_samples(path)


# ----------------------------------------------------------------- identity
def test_bag_identity(tmp_path, flight_bag):
    import shutil
    a = bag_identity(flight_bag[0])
    copy = tmp_path / 'copy'
    shutil.copytree(flight_bag[0], copy)
    b = bag_identity(copy)
    assert a['digest'] == b['digest'] and a['path'] != b['path']
    assert a['message_count'] == flight_bag[1].message_count
    other = write_flight_bag(_streams(1), tmp_path / 'other')
    assert bag_identity(other)['digest'] != a['digest']


# ----------------------------------------------------------------- recorder
@pytest.fixture
def ros_env(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain(21)))


def test_output_recorder_readback(tmp_path, ros_env):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

    path = tmp_path / 'out'
    rec = OutputRecorder(path)
    for i in range(5):
        arr = DiagnosticArray()
        arr.header.stamp.sec = 100 + i
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name='fouling_node: HPC efficiency',
                              message='ok', hardware_id='ENG1',
                              values=[KeyValue(key='eta_hpc', value=f'{0.901 - i * 1e-5:.6f}')])
        arr.status = [st]
        rec.write('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', (100 + i) * 10**9, arr)
        rec.write('/fouling_node/hpc_efficiency', 'std_msgs/msg/Float64', (100 + i) * 10**9,
                  Float64(data=0.901 - i * 1e-5), transient_local=True)
    ma = Float64MultiArray(data=[1.0, 2.0, 3.0])
    ma.layout.dim = [MultiArrayDimension(label='stage', size=3, stride=3)]
    rec.write('/fouling_node/stage_deposition', 'std_msgs/msg/Float64MultiArray', 10**11, ma)
    rec.close()

    types = {}
    counts: dict[str, int] = {}
    with AnyReader([path], default_typestore=TS) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            types[conn.topic] = conn.msgtype
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == '/diagnostics':
                assert msg.status[0].name == 'fouling_node: HPC efficiency'
                assert msg.status[0].hardware_id == 'ENG1'
            if conn.topic == '/fouling_node/stage_deposition':
                assert list(msg.data) == [1.0, 2.0, 3.0]
                assert msg.layout.dim[0].label == 'stage'
    assert types == {'/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
                     '/fouling_node/hpc_efficiency': 'std_msgs/msg/Float64',
                     '/fouling_node/stage_deposition': 'std_msgs/msg/Float64MultiArray'}
    assert counts == {'/diagnostics': 5, '/fouling_node/hpc_efficiency': 5,
                      '/fouling_node/stage_deposition': 1}
    mcounts: dict[str, int] = {}
    for m in read_ros2_messages(str(next(path.glob('*.mcap')))):
        assert m.schema.name == types[m.channel.topic]
        mcounts[m.channel.topic] = mcounts.get(m.channel.topic, 0) + 1
        if m.channel.topic == '/diagnostics':
            assert m.ros_msg.status[0].values[0].key == 'eta_hpc'
    assert mcounts == counts


def test_output_recorder_refuses_existing(tmp_path):
    (tmp_path / 'out').mkdir()
    with pytest.raises(BagError, match='exists already'):
        OutputRecorder(tmp_path / 'out')


def test_reader_needs_no_ros():
    # Bag reading must work without ROS: the module does not import rclpy at load.
    import subprocess
    import sys
    code = ('import sys, hpcfoul_ros.bag, hpcfoul_ros.cli.bags; '
            'sys.exit(1 if "rclpy" in sys.modules else 0)')
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=str(ros_domain(22)))
    assert subprocess.run([sys.executable, '-c', code], env=env).returncode == 0


# ------------------------------------------------------------------ property
def _value_strategy():
    from hypothesis import strategies as st
    text = st.text(max_size=40)
    f64 = st.floats(allow_nan=False, width=64)
    f32 = st.floats(allow_nan=False, width=32)
    return st.one_of(st.tuples(st.just('flight_phase'), text), st.tuples(st.just('airport'), text),
                     st.tuples(st.just('altitude'), f64), st.tuples(st.just('n1'), f32),
                     st.tuples(st.just('mach'), f32))


def test_roundtrip_property_against_rosbags():
    # Random samples written by the project's encoders decode identically through the
    # fast reader and through rosbags' deserializer (issue 4: verify the direct CDR path).
    import tempfile

    from hypothesis import given, settings
    from hypothesis import strategies as st

    from hpcfoul_ros.bag import FlightBagWriter

    @settings(max_examples=25, deadline=None)
    @given(st.lists(_value_strategy(), min_size=1, max_size=60), st.integers(0, 2**40))
    def check(samples, t0):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / 'bag'
            msgs = [(topic, t0 + i * 7, value) for i, (topic, value) in enumerate(samples)]
            for req in ('flight_phase', 'altitude', 'n1'):
                msgs.append((req, t0 + len(samples) * 7, 'x' if req == 'flight_phase' else 1.0))
            with FlightBagWriter(path) as w:
                w.write_samples(msgs)
            ours = list(iter_bag_samples(path))
            ref = _rosbags_read(path)
            assert [(t, s) for t, s, _ in ours] == [(t, s) for t, _m, s, _ in ref]
            for (topic, _s, v), (_t, _m, _s2, r), (_, _, orig) in zip(ours, ref, msgs):
                assert v == (r if isinstance(r, str) else float(r))
                if topic in ('n1', 'mach'):
                    assert v == float(np.float32(orig))
                else:
                    assert v == orig

    check()


@pytest.mark.parametrize('seed', range(4))
def test_block_writer_bytes_match_rosbags_message_by_message(tmp_path, seed):
    # The flight writer writes whole blocks (issue 21 item 6); its files must be the ones
    # rosbags writes one message at a time: same records, chunks, indexes, metadata.yaml.
    from hpcfoul_ros.bag import DEFAULT_TOPIC_MAP, FlightBagWriter

    rng = random.Random(seed)
    # seeds 2, 3: 3 flights, ~26,000 messages, > 1 MiB: two chunks, one cut mid-block
    streams = _streams((1, 2, 3, 3)[seed], route=('RAK', 'LPA'), noise=seed * 0.5,
                       dropout=0.02 * seed, noise_seed=seed)
    compress = seed % 2 == 1
    names = {k: (f'/engine{seed}/{k}' if seed == 3 else v) for k, v in DEFAULT_TOPIC_MAP.items()}
    messages = list(streams.messages())
    ref = rosbags_message_by_message(tmp_path / 'ref' / 'bag', messages, names, compress)
    def streams_in_blocks(w):
        w.BLOCK = 4099  # several blocks, each with every topic's rows as one range
        w.write_streams(streams, names)

    ways = {'streams': streams_in_blocks,
            'samples': lambda w: w.write_samples(iter(messages), names)}
    cut = rng.randrange(1, len(messages))

    def mixed(w):  # a block, single samples, then another block with a small block size
        w.BLOCK = 997
        w.write_samples(messages[:cut], names)
        for logical, t, v in messages[cut:cut + 50]:
            w.write_sample(names[logical], t, v, EXPECTED_TYPES[logical])
        w.write_samples(messages[cut + 50:], names)

    ways['mixed'] = mixed
    for way, write in ways.items():
        out = tmp_path / way / 'bag'  # the same name: metadata.yaml names the .mcap
        with FlightBagWriter(out, compress=compress) as w:
            write(w)
        for name in ('metadata.yaml', 'bag.mcap'):
            assert (out / name).read_bytes() == (ref / name).read_bytes(), (way, name)
