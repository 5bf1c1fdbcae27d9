"""The paper's four-layer chain: the physics, as pure equation functions.

Layer 1, dose: :mod:`.atmosphere` (ISA), :mod:`.environment` (dust profiles per airport and
season), :mod:`.flight_profile` (phases, altitudes, times), :mod:`.engine_flow` (core mass
flow) and :mod:`.dose` (Eq. dose). Layer 2, :mod:`.deposition` (Eqs. stator, clip, rotor,
throughdose, fprogress); Layer 3, :mod:`.bridge` (Eqs. chi_eta, chi_zeta); Layer 4,
:mod:`.stacking` (Eqs. fouled_eta ... etaHPC). :mod:`.kernel` is the one flight-by-flight
evaluation of Layers 2-4 over (stage, engine) arrays, in place, built from those equation
functions; every driver calls it. :mod:`.parameters` holds the named parameter
sets (paper tables) as frozen dataclasses. Modules here import only numpy, scipy, PyYAML and
``hpcfoul_ros.core`` foundations (errors, configio, units); the drivers, streaming and data
packages import them, never the reverse.
"""
