"""Streaming: one engine followed sample by sample, and what keeps it across restarts.

:mod:`.tracker` (held-signal dose integration, touchdown rule, rejections, resume) with
:mod:`.settings` (its settings and input ranges), :mod:`.held_dose` (Layer 1 on batches of
held intervals) and :mod:`.columnar` (a chunk of recorded samples applied at once),
:mod:`.tracker_state` (the tracker's resumable state as plain data, validated),
:mod:`.state_store` (versioned, checksummed, atomically written state files) and
:mod:`.health` and :mod:`.residual_health` (diagnostic levels and messages as pure
functions; the latter for measurements that disagree with the model). The ROS node, the replay
driver and the CLI sit on top of these; this package imports the chain and the drivers and
never rclpy or message types.
"""
