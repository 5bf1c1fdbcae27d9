# Return-flight profile, paper Table flight_profile (Sec. 2.3).
# Each phase: knots in time since the phase start [s] with altitude above the
# airport [m], flight Mach [-] and N1 [% of reference], linear between knots.
# Taxi phases take their duration from the airport (environments.yaml).
# Mapping of the paper's rows onto the node's phase names:
#   take-off thrust preset + roll + initial climb (0-150 s)  -> takeoff
#   climb to 6,000 m (150-600 s)                             -> climb
#   high-altitude descent (0-540 s)                          -> descent
#   approach + final (540-780 s), split at 720 s on the same
#   linear ramps (the split changes no sample value)         -> approach, landing
# The take-off roll (0-30 s, 0-20 m, Mach 0-0.22) is held at the initial-climb
# N1 of 80 %; the paper lists only the 30-150 s initial-climb row.
phases:
  - name: taxi_out
    duration: taxi_out
    altitude_m: 0.0
    mach: 0.0
    n1_pct: 30.0
  - name: takeoff
    time_s: [0.0, 30.0, 150.0]
    altitude_m: [0.0, 20.0, 1600.0]
    mach: [0.0, 0.22, 0.44]
    n1_pct: [80.0, 80.0, 92.0]
  - name: climb
    time_s: [0.0, 450.0]
    altitude_m: [1600.0, 6000.0]
    mach: [0.44, 0.62]
    n1_pct: [92.0, 95.0]
  - name: descent
    time_s: [0.0, 540.0]
    altitude_m: [6000.0, 1000.0]
    mach: [0.65, 0.24]
    n1_pct: [65.0, 50.0]
  - name: approach
    time_s: [0.0, 180.0]
    altitude_m: [1000.0, 250.0]
    mach: [0.24, 0.225]
    n1_pct: [50.0, 31.25]
  - name: landing
    time_s: [0.0, 60.0]
    altitude_m: [250.0, 0.0]
    mach: [0.225, 0.22]
    n1_pct: [31.25, 25.0]
  - name: taxi_in
    duration: taxi_in
    altitude_m: 0.0
    mach: 0.0
    n1_pct: 30.0
# Mach used by the live node when no mach topic is given and the phase has no
# ramp to read it from (cruise is above the paper's profile top).
cruise_mach: 0.78
# N1 of the cruise phase where a recording has no N1 (ADS-B): the paper's profile
# has no cruise row (cruise lies above the 6000 m profile top, where there is no
# dust, so this value changes no dose). A representative CFM56-7B cruise N1; not
# from the paper. See docs/flightdata.md (N1 schedule).
cruise_n1_pct: 85.0
