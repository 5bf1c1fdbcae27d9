"""User data in and synthetic data out, as plain arrays (no ROS, no bag formats).

Readers: :mod:`.profile_io` (user dust profiles: CSV, CAMS-style NetCDF) and
:mod:`.trajectory` (ADS-B state vectors and QAR/FDR tables: column map, units, cleaning).
Flight data without phases or N1: :mod:`.phases` (phase and touchdown detection from
altitude, vertical rate, ground speed) and :mod:`.n1_schedule` (per-phase N1 of the flight
profile); :mod:`.flight_series` turns a cleaned recording into node input samples.
Synthetic data: :mod:`.flight_synthesis` (flight sample streams for bags and tests) and
:mod:`.adsb_synthesis` (ADS-B / QAR-style recordings for the fixtures). Readers validate and
convert to SI at entry; they import the chain's environment and profile types, and the
CLI, the replay driver and the tests import them.
"""
