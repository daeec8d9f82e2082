# The 10 MW case study with realistic fluid-film bearing damping: config/turbine_10mw.yaml with the
# bearing damping (dxx, dxy, dyx, dyy) x 10, everything else unchanged.  The paper lowered the
# bearing damping "because Simscape Driveline computes only undamped eigenmodes" (its section 3);
# this is the case it could not run: undamped modes (sde) are then a poor basis, and several
# modes turn overdamped and back over the speed range, which the complex-mode model (cm) carries.
# SI units unless a key says _rpm/_deg.
name: turbine_10mw_damped
description: >-
  The published case-study model with ten times the bearing damping (realistic fluid-film
  values); shaft, disks, bearing stiffness, excitation and driveline as in turbine_10mw.yaml.

shaft:
  length_m: 10.0
  n_elements: 50                 # the paper's lumped-mass reference: 50 elements (it counts 200 DOF)
  section_sampling: right_end    # each element takes the section at its right-hand end, as the model does
  mass_matrix: lumped            # paper eq. (3)
  outer_diameter_m: {z_m: [0.0, 10.0], value: [1.5, 1.25]}
  inner_diameter_m: {z_m: [0.0, 10.0], value: [0.75, 0.0]}   # hollow front, solid rear
  material: {density_kg_m3: 7800.0, youngs_modulus_pa: 2.0e11, shear_modulus_pa: 7.93e10}

disks:
  - {name: blades_hub, z_m: 0.0, mass_kg: 131000.0, id_kg_m2: 3.27e7, ip_kg_m2: 7.06e7}
  - {name: generator_rotor, z_m: 6.0, mass_kg: 170000.0, id_kg_m2: 5.8e6, ip_kg_m2: 7.4e6}

tables:
  # Linearised fluid-film bearing coefficients (N/m, N s/m) versus speed; same at all four bearings.
  # Damping rows: turbine_10mw.yaml's x 10.
  # Linear between rows, held constant below 1 and above 10 rpm.
  bearing_table: &bearing_table
    speed_rpm: [1.0, 2.5, 5.0, 10.0]
    kxx: [1.019e10, 3.556e10, 6.401e10, 7.2011e10]
    kxy: [4.0e6, -1.2e7, -2.2e7, -2.6e7]
    kyx: [-1.12e8, -2.44e8, -4.4e8, -4.88e8]
    kyy: [1.7882e11, 5.2804e11, 7.9047e11, 8.0928e11]
    dxx: [2.0708e9, 4.9159e9, 7.4907e9, 7.5885e9]       # x 10
    dxy: [-7.48e7, -2.56e7, -2.93e7, -4.98e7]           # x 10
    dyx: [-7.48e7, -2.56e7, -2.93e7, -4.98e7]           # x 10
    dyy: [2.0708e9, 4.9159e9, 7.4907e9, 7.5885e9]       # x 10

bearings:
  - {name: bearing_1, z_m: 0.0, model: table, table: *bearing_table, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}
  - {name: bearing_2, z_m: 5.0, model: table, table: *bearing_table, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}
  - {name: bearing_3, z_m: 8.0, model: table, table: *bearing_table, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}
  - {name: bearing_4, z_m: 10.0, model: table, table: *bearing_table, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}

damping:
  alpha_1_s: 10.0                # on mass
  beta_s: 1.0e-9                 # on stiffness
  beta_on_bearings: true         # the model adds beta * K_bearing to the bearing damping

excitation:                      # unbalanced magnetic pull of the 200-pole generator
  z_m: 6.0
  pole_multiple: 200
  amplitude_n: 20000.0
  law: speed_squared             # F = 20 kN (Omega / 8.6 rpm)^2, as the published model makes it
  reference_speed_rpm: 8.6
  phase_rad: 0.0

reductions:
  sde_reference_speeds_rpm: [1.0, 2.5, 5.0, 10.0]   # the model uses the bearing-table speeds
  sde_modes: 24
  static_nominal_speed_rpm: 4.3
  craig_bampton_inner_modes: 14
  mac_threshold: 0.9

driveline:
  # Rigid-body rotation of the whole rotor (the shaft's bending does not feed back):
  #   J dOmega/dt = T_aero - T_gen - T_loss - T_brake,  J = rotor_inertia + shaft_inertia.
  # The published model's rotational network holds the rotor+hub inertia block and, inside the
  # shaft subsystem, a rigid-shaft inertia (shaft polar inertia + both disks' Ip, its
  # fs.Ip_total).  Both act on the same node, so the plant inertia is their sum, 1.486e8 kg m^2;
  # an independent reconstruction reproduces the published speed/torque/pitch traces with that
  # sum and not with 7.8e7 alone.
  rotor_inertia_kg_m2: 7.06e7      # rotor + hub block (6.2e7 + 8.6e6)
  shaft_inertia_kg_m2: 7.8027e7    # 2.73e4 (shaft polar, 7800 kg/m^3 pi/32 (Do^4 - Di^4) dz) + 7.06e7 + 7.4e6 (disks)
  aero:
    radius_m: 99.0
    air_density_kg_m3: 1.225
    # Below this tip-speed ratio Cp/lambda is held at its value here, so the torque at standstill
    # stays finite (Cp(lambda=0) = 1e-4 in the table would make Cp/lambda diverge).
    tsr_floor: 0.01
    # Cp(pitch, tsr), bilinear, clamped at the edges (a pitch above 25 deg uses the 25 deg row).
    cp_pitch_deg: [0, 5, 9, 13, 17, 21, 25]
    cp_tsr: [-1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]
    cp:
      - [0, 0.0001, 0.0157, 0.0348, 0.095, 0.2546, 0.3825, 0.4445, 0.4738, 0.4826, 0.4792, 0.4665, 0.4475, 0.4229, 0.3909, 0.3506, 0.3031, 0.2526, 0.1908, 0.1192, 0.0375, 0]   # 0 deg
      - [0, 0.0001, 0.0178, 0.0433, 0.1409, 0.2715, 0.3429, 0.3681, 0.379, 0.3718, 0.356, 0.3331, 0.2973, 0.2508, 0.193, 0.1234, 0.0362, 0, 0, 0, 0, 0]           # 5 deg
      - [0, 0.0001, 0.0196, 0.0695, 0.1603, 0.2375, 0.2584, 0.2438, 0.2028, 0.1401, 0.0584, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]                                   # 9 deg
      - [0, 0.0001, 0.0263, 0.079, 0.1615, 0.181, 0.1471, 0.0793, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]                                                     # 13 deg
      - [0, 0.0001, 0.0284, 0.0855, 0.1345, 0.1052, 0.0196, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]                                                        # 17 deg
      - [0, 0.0001, 0.0294, 0.0877, 0.0931, 0.0165, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]                                                             # 21 deg
      - [0, 0.0001, 0.0299, 0.0823, 0.0444, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]                                                                  # 25 deg
  rating:
    rated_power_w: 10.0e6          # electric
    efficiency: 0.944              # P_mech = P / eta; loss damper c = P_mech (1 - eta) / Omega_rated^2
    optimal_tsr: 8.3
    optimal_cp: 0.48
    rated_wind_m_s: 10.7           # rated speed = 8.3 * 10.7 / 99 rad/s = 8.566 rpm
    cut_in_speed_rpm: 4.91         # (cut-in wind 3 m/s)
    cut_out_wind_m_s: 25.0         # above: zero generator torque, feather, disc brake
    # Cut back in once the (5 s-filtered) wind has stayed at or below restart_wind_m_s for
    # restart_delay_s: the hysteresis of a real controller (IEC 61400-1 leaves it to the design).
    # Without these two keys the turbine restarts as soon as the wind is back at cut-out.
    restart_wind_m_s: 22.0
    restart_delay_s: 30.0
  generator:
    speed_filter_time_constant_s: 0.005   # speed sensor 1/(0.005 s + 1)
    region2_start_rpm: 6.38        # K Omega^2, K = pi rho R^5 Cp_opt / (2 lambda_opt^3)
    region2_end_rpm: 8.0
    region2_points: 5
    region3_end_ratio: 1.1         # P_mech / Omega from rated to 1.1 x rated
    region3_points: 5
    constant_power_min_pitch_deg: 1.0   # P_mech / Omega once pitch > 1 deg (and speed > cut-in)
    # Torque rate limit.  The published script means +-5 T_rated per second (5.9e7 N m/s) but
    # computes T_rated with an inverted rpm conversion (x 60/2pi instead of x 2pi/60), so the
    # limit its simulation applies, and its published traces show, is 5 x 1.295e5 = 6.475e5 N m/s.
    # This file reproduces the published model, whose runs produced the paper's results, so it
    # keeps 6.475e5; use 5.904e7 for the intended controller (the scenario then peaks lower).
    torque_rate_limit_n_m_s: 6.475e5
  pitch:
    # Kp0 = kp_factor I Omega_r zeta wn / |dP/dtheta| = 13.9 deg/rpm,
    # Ki0 = ki_factor I Omega_r wn^2 / |dP/dtheta| = 0.99 deg/(rpm s): the published script's
    # scaling of the NREL 5 MW formulas.  The gains use the rigid-shaft inertia alone (7.80e7), as
    # the published script does, not the plant inertia.
    design_inertia_kg_m2: 7.8027e7
    natural_frequency_rad_s: 0.4
    damping_ratio: 0.7
    power_sensitivity_w_deg: -56.48e6   # dP/dtheta at zero pitch: -2 x 28.24e6 W/deg
    kp_factor: 40.0
    ki_factor: 5.0
    min_deg: 0.0
    max_deg: 90.0
    rate_limit_deg_s: 8.0
    feather_deg: 90.0
    pitch_filter_time_constant_s: 0.0125   # pitch fed back to the gain scheduler
    gain_correction:               # factor on Kp and Ki versus filtered pitch
      pitch_deg: [0, 0.2119, 0.4101, 0.6084, 0.8167, 1.0049, 1.2729, 1.4911, 1.7492, 2.0965, 2.464, 2.8811,
                  3.399, 3.8814, 4.2622, 4.6685, 5.134, 5.5743, 6.1247, 6.5566, 7.0054, 7.4713, 7.9117, 8.4454,
                  8.869, 9.4451, 10.1822, 10.9193, 11.5887, 12.3128, 12.846, 13.4347, 14.1203, 14.7783, 15.5471,
                  16.3299, 17.0433, 17.7983, 18.6088, 19.4124, 19.9527, 20.5397, 21.2911, 21.9424, 22.4934,
                  22.9019, 95]
      factor: [1, 0.978, 0.9505, 0.9229, 0.8978, 0.869, 0.842, 0.8163, 0.7918, 0.755, 0.7269, 0.6914,
               0.657, 0.6268, 0.6023, 0.5804, 0.5543, 0.5351, 0.5137, 0.496, 0.4783, 0.4642, 0.4491, 0.4314,
               0.421, 0.4059, 0.3883, 0.3716, 0.3576, 0.3448, 0.3359, 0.3245, 0.313, 0.3037, 0.2935,
               0.2855, 0.2766, 0.2677, 0.261, 0.2529, 0.2487, 0.2445, 0.2372, 0.2307, 0.225,
               0.2212, 0.2212]
  brake:                           # disc brake, engaged above cut-out wind
    mean_radius_m: 5.0
    pads: 2
    static_friction: 0.9
    kinetic_friction: 0.7
    # Not given by the model (its brake block takes a pressure).  Sized so the kinetic torque
    # 0.7 x 2 x 5 m x 1e7 N = 7.0e7 N m (5.9 T_rated; static 9.0e7) exceeds the largest
    # aerodynamic torque of the feathered rotor up to 30 m/s: the Cp table ends at 25 deg, so a
    # feathered rotor still sees the 25 deg row (4.8e7 N m at 25 m/s, 6.9e7 at 30 m/s, at lambda 2).
    clamp_force_n: 1.0e7
