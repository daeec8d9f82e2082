# 10 MW direct-drive wind-turbine drive shaft: the published case-study model (Kluger, Crevier,
# Udengaard, Vibration 2022, ref. [12]).  Values are those of the published Simscape model; where
# the paper's Table 1 differs, see config/paper_table1.yaml.  SI units unless a key says _rpm/_deg.
name: turbine_10mw
description: >-
  Published Simscape case-study model: 10 m hollow/solid shaft, blades+hub and generator disks,
  four fluid-film bearings from a speed table, 200-pole magnetic-pull excitation growing with speed^2.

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
  # Linear between rows, held constant below 1 and above 10 rpm.
  bearing_table: &bearing_table
    speed_rpm: [1.0, 2.5, 5.0, 10.0]
    kxx: [1.019e10, 3.556e10, 6.401e10, 7.2011e10]
    kxy: [4.0e6, -1.2e7, -2.2e7, -2.6e7]
    kyx: [-1.12e8, -2.44e8, -4.4e8, -4.88e8]
    kyy: [1.7882e11, 5.2804e11, 7.9047e11, 8.0928e11]
    dxx: [2.0708e8, 4.9159e8, 7.4907e8, 7.5885e8]
    dxy: [-7.48e6, -2.56e6, -2.93e6, -4.98e6]
    dyx: [-7.48e6, -2.56e6, -2.93e6, -4.98e6]
    dyy: [2.0708e8, 4.9159e8, 7.4907e8, 7.5885e8]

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
