"""Storage faults (issue 7 item 5): the node keeps running, says so, retries, and never
replaces the good state file with a partial one.

Faults: disk full in the middle of a write (``ENOSPC`` after half the document),
read-only directory (``EROFS`` on open), failing rename (``EIO``), injected into the
state store (tests run as root, where ``chmod`` does not stop writes), and, where
``mount`` is permitted, a real full tmpfs. The core cases call ``save_state``
directly; the node cases run the live node (wall clock) with the fault injected by
``test/stress/_fault_node.py`` while a flag file exists.

The node cases wait on conditions, never on fixed feeds or sleeps (issue 15 item 3):
samples are fed *until* the node shows what is checked (a checkpoint on disk, an ERROR
diagnostic, five failed attempts, the ERROR cleared). The node checkpoints inside its
single-threaded executor, so the answer to a ``save_state`` call also says that every
earlier checkpoint attempt has finished: the file is compared and the directory
searched for temporaries only then.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hpcfoul_ros.core.errors import HpcFoulError
from hpcfoul_ros.core.streaming import state_store
from hpcfoul_ros.core.streaming.state_store import load_state, save_state

from ._util import REPO, NodeProcess, Probe

sys.path.insert(0, str(REPO / 'test'))
from timing import deadline  # noqa: E402

DOMAIN = 53  # issue 7 range 51-59
EFF = 'fouling_node: HPC efficiency'
pytestmark = pytest.mark.timeout(deadline(75))
TRACKER = {'engine_state': {'cycles': 3}, 'note': 'x' * 5000}


# ------------------------------------------------------------------- core
def _fail(err: int):
    def raiser(*_a, **_k):
        raise OSError(err, os.strerror(err))
    return raiser


@pytest.mark.parametrize('target,err', [
    ('fsync', errno.ENOSPC), ('replace', errno.EIO), ('open', errno.EROFS),
    ('write', errno.ENOSPC), ('link_and_copy', errno.ENOSPC)])
def test_core_save_failure_keeps_good_file_and_leaves_no_temp(tmp_path, monkeypatch, target,
                                                              err):
    path = tmp_path / 'eng.json'
    save_state(path, 'eng', TRACKER)
    good = path.read_bytes()
    if target in ('fsync', 'replace'):
        monkeypatch.setattr(state_store.os, target, _fail(err))
    elif target == 'open':
        monkeypatch.setattr(state_store, 'open', _fail(err), raising=False)
    elif target == 'write':
        real_open = open

        class Half:
            def __init__(self, fh):
                self.fh = fh

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.fh.close()

            def write(self, text):
                self.fh.write(text[: len(text) // 2])
                raise OSError(err, os.strerror(err))

            def __getattr__(self, name):
                return getattr(self.fh, name)

        monkeypatch.setattr(state_store, 'open',
                            lambda f, m='r', *a, **k: Half(real_open(f, m, *a, **k)),
                            raising=False)
    else:  # the backup copy cannot be made either way
        monkeypatch.setattr(state_store.os, 'link', _fail(err))
        monkeypatch.setattr(Path, 'write_bytes', _fail(err))
    with pytest.raises(HpcFoulError, match=f'state file {path}: cannot write'):
        save_state(path, 'eng', {**TRACKER, 'engine_state': {'cycles': 4}})
    monkeypatch.undo()
    assert path.read_bytes() == good
    assert load_state(path, 'eng').tracker['engine_state']['cycles'] == 3
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith('.tmp')]
    assert leftovers == []


def _mount_tmpfs(where: Path, size: str) -> bool:
    where.mkdir()
    r = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(where)],
                       capture_output=True)
    return r.returncode == 0


@pytest.fixture
def full_tmpfs(tmp_path):
    """A 256 KiB tmpfs holding a good state file, then filled up; None if not permitted."""
    mnt = tmp_path / 'tiny'
    if not _mount_tmpfs(mnt, '256k'):
        pytest.skip('mount -t tmpfs not permitted here (the injected faults cover it)')
    try:
        yield mnt
    finally:
        subprocess.run(['umount', '-l', str(mnt)], capture_output=True)


def fill(mnt: Path) -> Path:
    filler = mnt / 'filler'
    with open(filler, 'wb', buffering=0) as fh:
        try:
            while True:
                fh.write(b'\0' * 4096)
        except OSError as e:
            assert e.errno == errno.ENOSPC
        try:
            while True:
                fh.write(b'\0')
        except OSError as e:
            assert e.errno == errno.ENOSPC
    return filler


def test_core_real_full_tmpfs(full_tmpfs):
    path = full_tmpfs / 'eng.json'
    save_state(path, 'eng', TRACKER)
    good = path.read_bytes()
    filler = fill(full_tmpfs)
    with pytest.raises(HpcFoulError, match='cannot write'):
        save_state(path, 'eng', {**TRACKER, 'note': 'y' * 200_000})
    assert path.read_bytes() == good
    filler.unlink()
    save_state(path, 'eng', {**TRACKER, 'note': 'y' * 200_000})
    assert load_state(path, 'eng').tracker['note'] == 'y' * 200_000


# ------------------------------------------------------------------- node
class FaultyNode(NodeProcess):
    """The node with storage faults injected (``_fault_node``), controlled by a flag file."""

    def __init__(self, tmp_path: Path, state: Path, kind: str) -> None:
        self.flag = tmp_path / 'fault.flag'
        env = {'HPCFOUL_FAULT_FLAG': str(self.flag), 'HPCFOUL_FAULT_KIND': kind,
               'PYTHONPATH': str(REPO) + os.pathsep + os.environ.get('PYTHONPATH', '')}
        params = {'engine_id': 'eng', 'state_file': str(state), 'checkpoint_period_s': 0.2,
                  'diagnostics_period_s': 0.1, 'stale_warn_s': 0.0, 'season': 'JJA'}
        super().__init__(tmp_path, DOMAIN, params, module='test.stress._fault_node',
                         extra_env=env, cwd=REPO)
        self.log = self.log_path

    def attempts(self) -> int:
        p = Path(str(self.flag) + '.attempts')
        return len(p.read_text().splitlines()) if p.exists() else 0


def _cases():
    return ['enospc_write', 'erofs', 'eio_replace', 'tmpfs_full']


@pytest.mark.parametrize('kind', _cases())
def test_node_keeps_running_reports_error_retries_and_keeps_good_file(tmp_path, kind):
    from std_msgs.msg import Float32, Float64, String

    if kind == 'tmpfs_full':
        state_dir = tmp_path / 'tiny'
        if not _mount_tmpfs(state_dir, '256k'):
            pytest.skip('mount -t tmpfs not permitted here (the injected faults cover it)')
    else:
        state_dir = tmp_path / 'state'
        state_dir.mkdir()
    state = state_dir / 'eng.json'
    probe = Probe(DOMAIN)
    node = FaultyNode(tmp_path, state, 'enospc_write' if kind == 'tmpfs_full' else kind)
    driver = probe.publisher_node()
    filler = None
    try:
        pubs = {'flight_phase': driver.create_publisher(String, 'flight_phase', 10),
                'altitude': driver.create_publisher(Float64, 'altitude', 10),
                'n1': driver.create_publisher(Float32, 'n1', 10)}
        probe.wait_subscribed(pubs)

        def feed_until(predicate, what: str, timeout: float = 20.0):
            """Publish climb samples (every 20 ms) until ``predicate()`` holds."""
            end = time.monotonic() + deadline(timeout)
            while not (got := predicate()):
                assert time.monotonic() < end, f'timed out feeding until {what}'
                pubs['flight_phase'].publish(String(data='climb'))
                pubs['altitude'].publish(Float64(data=400.0))
                pubs['n1'].publish(Float32(data=90.0))
                time.sleep(0.02)
            return got

        def level_since(t: float, level: int):
            s = probe.status('eng', EFF)
            return s if s and s['received'] > t and s['level'] == level else None

        feed_until(lambda: state.exists(), 'a first good checkpoint')
        # input stopped: the answer to save_state means no checkpoint is in progress
        assert probe.call_trigger('/fouling_node/save_state').success
        good = state.read_bytes()
        # --- fault on
        if kind == 'tmpfs_full':
            filler = fill(state_dir)
        else:
            node.flag.touch()
        t0 = time.monotonic()
        st = feed_until(lambda: level_since(t0, 2), 'an ERROR diagnostic')
        assert 'state save failed' in st['message'] and 'cannot write' in st['message'], st
        assert str(state) in st['message']
        if kind != 'tmpfs_full':  # retried: one attempt per 0.2 s of input while failing
            feed_until(lambda: node.attempts() >= 5, 'five failed checkpoint attempts')
        res = probe.call_trigger('/fouling_node/save_state')  # after every earlier attempt
        assert res.success is False and 'state save failed' in res.message
        assert node.proc.poll() is None, node.log.read_text()
        assert state.read_bytes() == good  # never replaced by a partial file
        assert [p.name for p in state_dir.iterdir() if p.name.endswith('.tmp')] == []
        # --- fault off: the next retry succeeds, the ERROR clears
        if filler is not None:
            filler.unlink()
        else:
            node.flag.unlink()
        t1 = time.monotonic()
        feed_until(lambda: level_since(t1, 0), 'the ERROR to clear')
        assert state.read_bytes() != good
        doc = load_state(state, 'eng')
        assert doc.tracker['flight_dose_mg'] > json.loads(good)['tracker']['flight_dose_mg']
    finally:
        # the driver node goes with the probe (its executor spins it)
        rc = node.stop()
        probe.close()
        if kind == 'tmpfs_full':
            subprocess.run(['umount', '-l', str(state_dir)], capture_output=True)
    assert rc == 0, node.log.read_text()
