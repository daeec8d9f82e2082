# The 10 MW drive shaft with the parameters of Table 1 of Kluger, Crevier, Udengaard (Vibration
# 2022) as printed.  Differences from the published Simscape model (config/turbine_10mw.yaml):
# separate blades and hub masses (Table 1), generator 137 t, bearings from short-bearing (Ocvirk)
# theory for the printed geometry and oil (the published model uses a speed table instead),
# constant excitation amplitude (paper eq. (10)), SDE reference speeds [1, 2.5, 5, 7.5, 10] rpm
# (paper section 2.3).  SI units unless a key says _rpm/_deg.
name: paper_table1
description: Table 1 of the paper as printed, short-bearing (Ocvirk) fluid-film bearings.

shaft:
  length_m: 10.0
  n_elements: 50
  section_sampling: right_end
  mass_matrix: lumped
  outer_diameter_m: {z_m: [0.0, 10.0], value: [1.5, 1.25]}
  # radial thickness 0.375 m at the front (1.5 m outer) and 0.625 m at the rear (1.25 m outer)
  inner_diameter_m: {z_m: [0.0, 10.0], value: [0.75, 0.0]}
  material: {density_kg_m3: 7800.0, youngs_modulus_pa: 2.0e11, shear_modulus_pa: 7.93e10}

disks:
  - {name: blades, z_m: 0.0, mass_kg: 228000.0, id_kg_m2: 3.4e7, ip_kg_m2: 6.8e7}
  - {name: hub, z_m: 0.0, mass_kg: 106000.0, id_kg_m2: 9.29e6, ip_kg_m2: 1.68e6}
  - {name: generator_rotor, z_m: 6.0, mass_kg: 137000.0, id_kg_m2: 8.5e6, ip_kg_m2: 5.8e6}

tables:
  journal: &journal            # Table 1: bearing radius, axial length, clearance, oil
    radius_m: 0.6875
    length_m: 0.30
    radial_clearance_m: 4.0e-4
    oil_density_kg_m3: 1077.0
    kinematic_viscosity_m2_s: 3.2e-4
    speeds_rpm: [1.0, 2.5, 5.0, 7.5, 10.0]   # where the closed form is evaluated; linear in between

bearings:
  - {name: bearing_1, z_m: 0.0, model: short_bearing, short_bearing: *journal, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}
  - {name: bearing_2, z_m: 5.0, model: short_bearing, short_bearing: *journal, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}
  - {name: bearing_3, z_m: 8.0, model: short_bearing, short_bearing: *journal, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}
  - {name: bearing_4, z_m: 10.0, model: short_bearing, short_bearing: *journal, tilt_stiffness_n_m_rad: 100.0, tilt_damping_n_m_s_rad: 100.0}

damping:
  alpha_1_s: 10.0
  beta_s: 1.0e-9
  beta_on_bearings: true       # paper eq. (9): beta multiplies K(Omega), which includes the bearings

excitation:
  z_m: 6.0
  pole_multiple: 200
  amplitude_n: 20000.0         # "generator maximum static unbalance magnitude"
  law: constant                # paper eq. (10)
  reference_speed_rpm: 8.6
  phase_rad: 0.0

reductions:
  sde_reference_speeds_rpm: [1.0, 2.5, 5.0, 7.5, 10.0]
  sde_modes: 24
  static_nominal_speed_rpm: 4.3
  craig_bampton_inner_modes: 14
  mac_threshold: 0.9
