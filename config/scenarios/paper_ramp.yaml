# The paper's Figure 4 scenario (section 3.3; published model's scenario.wind): wind ramps from
# 0 to 20 m/s over 30 s, holds 30 s, ramps back to 0 over 30 s, then 10 s calm.  The rotor sees
# it through a first-order filter 1/(5 s + 1).  Published result: the shaft accelerates from rest
# to a peak of about 10.9 rpm, then settles to hold power.
name: paper_ramp
description: Figure 4 wind ramp 0 -> 20 -> 0 m/s over 100 s, filtered by 1/(5 s + 1)
t_end_s: 100.0
dt_s: 0.001
wind:
  filter_time_constant_s: 5.0
  time_s:   [0.0, 30.0, 60.0, 90.0, 100.0]
  wind_m_s: [0.0, 20.0, 20.0, 0.0, 0.0]
