"""``gmss live``: the running pipeline served to Foxglove over WebSocket (:func:`gmss_ros.live.run_live`)."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

NAME = "live"
HELP = "serve the running pipeline to Foxglove over WebSocket (foxglove-sdk)"
DESCRIPTION = ("Subscribe to the pipeline's topics and serve them per sample in event time to Foxglove "
               "(WebSocket, loopback by default): SC accelerations, running GMSS bounds, envelopes, Table 1.")
EPILOG = """\
examples:
  gmss live &                       # ws://127.0.0.1:8765; then Foxglove: Open connection > Foxglove WebSocket
  gmss live --domain-id 42 & gmss demo --domain-id 42     # start it first: the demo counts it
  gmss stand --params-file config/galileo.yaml --bag bags/galileo_liftoff --live   # started by the stand

Serves the running pipeline per sample in event time (the channels of 'gmss export' except
/gmss/bounds_final, which only the export has; plot /gmss/bounds live), without holding it back.
A viewer connected before the event gets every sample and summary; a drop (a viewer more than
--backlog messages behind, or blocks the bridge's --queue overwrote) is reported to the viewers
and in this log. gmss stand and gmss demo count a running gmss live among the player's
subscribers; a player started by hand needs wait_for_subscribers:="['/lv/modal_force:3', '/lv/force:1']".

protocol: the WebSocket subprotocol foxglove.sdk.v1 only (foxglove-sdk 0.30.3, as foxglove_bridge 3.x);
a client offering only foxglove.websocket.v1 is refused (HTTP 400). Connect: the Foxglove app releases
that connect to foxglove_bridge 3.x, @foxglove/ws-protocol 0.8.0 with a socket opened for
foxglove.sdk.v1 (checked). Refused: Lichtblick 1.21 and earlier, older Foxglove Studio. Details:
docs/outputs.md. Load the layout gmss_ros/data/foxglove_galileo.json.
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from gmss_ros.live import LiveOptions

    d = LiveOptions()
    p.add_argument("--host", default=d.host, help="address to bind (loopback by default)")
    p.add_argument("--port", type=int, default=d.port, help="WebSocket port (0: any free port, printed)")
    p.add_argument("--domain-id", type=int, default=d.domain_id,
                   help="ROS_DOMAIN_ID of the pipeline (default: the exported ROS_DOMAIN_ID, else 0)")
    p.add_argument("--duration", type=float, default=d.duration, help="stop after this many s (0: until Ctrl-C)")
    p.add_argument("--backlog", type=int, default=d.backlog, metavar="N",
                   help="messages queued per viewer before foxglove-sdk drops the oldest (reported); memory up to "
                        "N x message size per slow viewer (~0.1-0.6 kB per sample of the example)")
    p.add_argument("--queue", type=int, default=d.queue, metavar="BLOCKS",
                   help="blocks per topic the bridge's subscriptions queue before the oldest is overwritten "
                        "(reported as lost samples); the pipeline is never held back")
    p.add_argument("--subscribe-wait", type=float, default=d.subscribe_wait, metavar="S",
                   help="hold a new channel's messages up to S s until every connected viewer subscribed to it")
    p.add_argument("--drain-timeout", type=float, default=d.drain_timeout, metavar="S",
                   help="at the stop, keep serving up to S s until every viewer received what is queued for it")


def main(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C (or ``--duration``); 0 on a clean stop, 2 for bad options."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_LOG_DIR", str(Path.cwd() / "log" / "ros"))
    from gmss_ros.live import LiveOptions, run_live

    return run_live(LiveOptions(host=args.host, port=args.port, domain_id=args.domain_id, duration=args.duration,
                                backlog=args.backlog, queue=args.queue, subscribe_wait=args.subscribe_wait,
                                drain_timeout=args.drain_timeout))
