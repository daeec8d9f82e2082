# Fatigue design load cases for `rotor-twin sweep --dlc` (IEC 61400-1 ed. 3/4, Table 2, the F cases).
#
# Occurrence: production and idling cases in hours a year per wind bin, from the distribution of
# the 10-min mean wind below (each speed stands for its bin); start-up and shutdown in events a
# year per wind speed.  The event counts are a common design-basis assumption (1000 a year near
# cut-in, 50 at rated and 50 near cut-out); the standard leaves them to the design: put the
# project's own here.  Docs: docs/fatigue.md#the-fatigue-dlc-set.
wind_distribution:
  kind: rayleigh            # IEC wind class I: V_ave = 10 m/s (or kind: weibull, scale_m_s, shape)
  v_ave_m_s: 10.0
years: 20
turbulence_class: A         # NTM I_ref = 0.16
load_bins:                  # widths of the load-duration force bins and rainflow range / mean bins [N]
  force_n: 1000.0
  range_n: 1000.0
  mean_n: 1000.0
cases:
  - name: "1.2"
    group: "1.2"
    kind: production        # NTM, V_in < V_hub < V_out; above cut-out wind the supervisor parks and restarts
    wind_speeds_m_s: [4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24]
    bin_edges_m_s: [3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25]
    seeds: 6
    duration_s: 600
    lead_in_s: 60
  - name: "6.4-below-cut-in"
    group: "6.4"
    kind: idling            # NTM below V_in: no generator torque, the rotor idles
    wind_speeds_m_s: [2]
    bin_edges_m_s: [0, 3]
    seeds: 2
    duration_s: 600
    lead_in_s: 60
  - name: "6.4-above-cut-out"
    group: "6.4"
    kind: idling            # NTM above V_out: parked (feathered, brake on) unless the wind falls to the restart wind
    wind_speeds_m_s: [26, 28, 30]
    bin_edges_m_s: [25, 27, 29, 31]
    seeds: 2
    duration_s: 600
    lead_in_s: 60
  - name: "3.1"
    group: "3.1"
    kind: start-up          # from parked: brake off, pitch from feather, torque from cut-in speed
    wind_speeds_m_s: [4, 10.7, 22]       # near cut-in, rated, the restart wind (a start needs V <= it)
    events_per_year: [1000, 50, 50]
    duration_s: 120
  - name: "4.1"
    group: "4.1"
    kind: shutdown          # normal stop from steady operation: torque off, feather, brake
    wind_speeds_m_s: [4, 10.7, 25]
    events_per_year: [1000, 50, 50]
    duration_s: 60
    lead_in_s: 60
    stop_after_s: 5
