"""``bag_player``: publish a bag's messages live with ``/clock``, for machines without
``ros2 bag play`` (no rosbag2 wheel), so the node's live path can be driven from bags.

    bag_player BAG [--rate 50] [--topics flight_phase altitude ...] [--max-idle 1.0]
               [--ros-args -r __ns:=/engine1]

Every topic of the bag whose message type is importable (``pkg.msg``) is published
under its bag name (relative names resolve in the player's namespace), the raw CDR
bytes unchanged. Time: for each distinct log time ``t`` the player first publishes
``/clock`` = ``t`` (rosgraph_msgs/Clock), then -- a third of the step later, at most
50 ms -- the messages logged at ``t``, so a node with ``use_sim_time:=true`` stamps
each sample with the log time it was recorded at. Pacing is ``--rate`` times real
time; an idle stretch (e.g. the parked turnaround between flights) that would take
longer than ``--max-idle`` wall seconds is shortened to that (sim time still jumps by
the full stretch).

QoS: reliable, volatile, keep-last ``--depth`` (default 100). That matches the node's
best-effort input subscriptions (a best-effort subscription hears a reliable
publisher) and rclpy's ``/clock`` subscription. Before the first message the player
waits up to ``--wait`` seconds for a subscriber on any played topic.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from .bag_io import _channels_from_chunks, _McapFile, _resolve
from .core.errors import HpcFoulError

__all__ = ['bag_topic_types', 'iter_raw_messages', 'main']


def bag_topic_types(path: str | Path) -> dict[str, str]:
    """Topic -> message type of every topic in a bag (structure checked)."""
    bag = _resolve(path)
    if not bag.fast:
        from rosbags.rosbag2 import Reader

        with Reader(bag.root) as reader:
            return {c.topic: c.msgtype for c in reader.connections}
    out: dict[str, str] = {}
    for f in bag.files:
        mf = _McapFile(f)
        if not mf.channels:
            _channels_from_chunks(mf)
        for topic, msgtype, _enc in mf.topic_types().values():
            out.setdefault(topic, msgtype)
    return out


def iter_raw_messages(path: str | Path, topics: Sequence[str] | None = None,
                      ) -> Iterator[tuple[str, str, int, bytes]]:
    """``(topic, msgtype, log_time_ns, cdr_bytes)`` of a bag in log-time order.

    The MCAP structure is checked first (truncated/corrupt files raise
    :class:`HpcFoulError`); decoding is left to the subscriber.
    """
    bag = _resolve(path)
    wanted = None if topics is None else {t.lstrip('/') for t in topics}
    if not bag.fast:
        from rosbags.rosbag2 import Reader

        reader = Reader(bag.root)
        reader.open()

        def gen_rosbags() -> Iterator[tuple[str, str, int, bytes]]:
            try:
                conns = [c for c in reader.connections
                         if wanted is None or c.topic.lstrip('/') in wanted]
                for conn, t, raw in reader.messages(connections=conns):
                    yield conn.topic, conn.msgtype, t, bytes(raw)
            finally:
                reader.close()
        return gen_rosbags()
    for f in bag.files:
        _McapFile(f)  # structure check before anything is published
    from mcap.reader import make_reader

    def gen() -> Iterator[tuple[str, str, int, bytes]]:
        for f in bag.files:
            with f.open('rb') as fh:
                reader = make_reader(fh)
                try:
                    for schema, channel, message in reader.iter_messages(log_time_order=True):
                        if wanted is not None and channel.topic.lstrip('/') not in wanted:
                            continue
                        yield (channel.topic, schema.name if schema else '', message.log_time,
                               message.data)
                except HpcFoulError:
                    raise
                except Exception as err:  # noqa: BLE001 - mcap raises several types
                    raise HpcFoulError(f'bag {f}: cannot read ({err})') from err
    return gen()


def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.partition('/msg/')
    if not name:
        return None
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        return None


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='bag_player', description=__doc__.splitlines()[0])
    p.add_argument('bag', help='rosbag2 directory or .mcap file')
    p.add_argument('--rate', type=float, default=1.0, help='multiple of real time (> 0)')
    p.add_argument('--topics', nargs='*', help='play only these bag topics')
    p.add_argument('--max-idle', type=float, default=1.0,
                   help='longest wall-clock wait between two log times [s]')
    p.add_argument('--depth', type=int, default=100, help='publisher keep-last depth')
    p.add_argument('--wait', type=float, default=10.0,
                   help='wait this long for a subscriber before playing [s]')
    p.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``bag_player``; returns the exit status."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.utilities import remove_ros_args
    from rosgraph_msgs.msg import Clock

    argv = list(sys.argv if argv is None else ['bag_player', *argv])
    args = _parser().parse_args(remove_ros_args(argv)[1:])
    if not args.rate > 0.0 or args.max_idle < 0.0 or args.depth < 1:
        print('bag_player: error: --rate must be > 0, --max-idle >= 0, --depth >= 1',
              file=sys.stderr)
        return 2
    try:
        types = bag_topic_types(args.bag)
        messages = iter_raw_messages(args.bag, args.topics)
    except HpcFoulError as err:
        print(f'bag_player: error: {err}', file=sys.stderr)
        return 2
    rclpy.init(args=argv)
    node = rclpy.create_node('bag_player')
    qos = QoSProfile(depth=args.depth, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
    clock_pub = None if args.no_clock else node.create_publisher(Clock, '/clock', qos)
    pubs: dict[str, Any] = {}
    wanted = None if args.topics is None else {t.lstrip('/') for t in args.topics}
    # Every publisher exists before the first message, so none misses its first samples
    # while discovery matches it.
    for topic, msgtype in types.items():
        if wanted is not None and topic.lstrip('/') not in wanted:
            continue
        cls = _msg_class(msgtype)
        if cls is None:
            node.get_logger().warning(f'{topic}: type {msgtype} not importable; not played')
            continue
        pubs[topic] = node.create_publisher(cls, topic, qos)
    status = 0
    count = 0
    try:
        deadline = time.monotonic() + args.wait
        counts: tuple[int, ...] = ()
        steady_since = time.monotonic()
        while time.monotonic() < deadline:
            now = tuple(p.get_subscription_count() for p in pubs.values())
            if now != counts:
                counts, steady_since = now, time.monotonic()
            elif any(counts) and time.monotonic() - steady_since > 0.5:
                break
            time.sleep(0.05)
        wall = time.monotonic()
        prev_t: int | None = None

        for topic, _msgtype, t, raw in messages:
            if t != prev_t:
                lead = 0.0
                if prev_t is not None:
                    step = max(0.0, (t - prev_t) * 1e-9 / args.rate)
                    step = min(step, args.max_idle)
                    lead = min(step / 3.0, 0.05)
                    wall += step
                    delay = wall - lead - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                if clock_pub is not None:
                    msg = Clock()
                    msg.clock.sec, msg.clock.nanosec = divmod(t, 10**9)
                    clock_pub.publish(msg)
                if prev_t is None:  # the first tick must reach the node before any sample
                    time.sleep(0.2)
                    wall = time.monotonic()
                delay = wall - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                prev_t = t
            pub = pubs.get(topic)
            if pub is not None:
                pub.publish(raw)
                count += 1
        time.sleep(0.5)  # let the last messages go out
        node.get_logger().info(f'played {count} messages from {args.bag}')
    except HpcFoulError as err:
        print(f'bag_player: error: {err}', file=sys.stderr)
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
