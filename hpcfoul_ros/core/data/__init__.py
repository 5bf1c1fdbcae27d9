"""User data in and synthetic data out, as plain arrays (no ROS, no bag formats).

:mod:`.profile_io` (user dust profiles: CSV, CAMS-style NetCDF) and
:mod:`.flight_synthesis` (synthetic flight sample streams for bags and tests). Readers
validate and convert to SI at entry; they import the chain's environment and profile types.
"""
