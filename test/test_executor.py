"""Executor plumbing of the node processes: queued-message draining and the message-info wrapper.

Both executors a node process may run (rclpy's EventsExecutor, the default of
:func:`gmss_ros.nodes._common.make_executor`, and the SingleThreadedExecutor) must
deliver every block exactly once, in order, when a callback drains the queue with
:func:`take_queued`, and must call ``(msg, info)`` callbacks wrapped by
:func:`with_message_info` with the DDS message info.
"""
import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from gmss_ros.io.blocks import decode_block_cdr, encode_block_cdr
from gmss_ros.nodes._common import block_publisher_qos, take_queued, with_message_info
from ros_helpers import DomainLease


def _executor(kind, ctx):
    if kind == "events":
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor(context=ctx)
    return SingleThreadedExecutor(context=ctx)


@pytest.mark.parametrize("kind", ["events", "single"])
@pytest.mark.parametrize("raw", [True, False])
def test_every_block_exactly_once_when_callbacks_drain_the_queue(kind, raw):
    lease = DomainLease()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=lease.domain_id)
    ex = _executor(kind, ctx)
    try:
        pub_node = Node("drain_pub", context=ctx)
        sub_node = Node("drain_sub", context=ctx)
        got, infos, calls = [], [], [0]
        holder = {}

        def on_block(msg, info):
            calls[0] += 1
            for m, i in [(msg, info), *take_queued(holder["sub"])]:
                t, _, _ = decode_block_cdr(m) if raw else (np.frombuffer(m.data, count=1), None, None)
                got.append(float(t[0]))
                infos.append(i)

        holder["sub"] = sub_node.create_subscription(Float64MultiArray, "/blocks", with_message_info(on_block),
                                                     block_publisher_qos(), raw=raw)
        pub = pub_node.create_publisher(Float64MultiArray, "/blocks", block_publisher_qos())
        ex.add_node(pub_node)
        ex.add_node(sub_node)
        end = time.monotonic() + 10
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.02)
        assert pub.get_subscription_count() == 1
        n = 300
        rng = np.random.default_rng(5)
        for k in range(n):  # published faster than taken: the queue builds up
            pub.publish(encode_block_cdr([float(k)], rng.normal(size=(1, 3)), ["a", "b", "c"]))
        end = time.monotonic() + 10
        while len(got) < n and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        for _ in range(10):  # nothing more arrives (no duplicates) and nothing crashes on empty takes
            ex.spin_once(timeout_sec=0.01)
        assert got == [float(k) for k in range(n)]
        assert calls[0] < n  # at least one callback drained queued blocks
        assert all(isinstance(i, dict) and i.get("source_timestamp", 0) > 0 for i in infos)
    finally:
        ex.shutdown(timeout_sec=1.0)
        ctx.try_shutdown()
        lease.release()
