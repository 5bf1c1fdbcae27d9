"""What drives the chain: state holders and studies built on the equation functions.

:mod:`.model` (one engine's deposition state and its per-flight advance), :mod:`.fleet`
(many engines at once), :mod:`.scenarios` (season windows, milestones, annualisation,
flights to a wash threshold; their only home) and :mod:`.calibration` (paper Sec. 4.2 grids).
Drivers import :mod:`hpcfoul_ros.core.chain`; the streaming package, the CLI, the node and
the prognostics package import drivers. Nothing here imports ROS.
"""
