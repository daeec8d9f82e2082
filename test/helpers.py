"""Small builders of synthetic model specs for closed-form checks, and small models of the default spec."""
import numpy as np

from rotor_twin.config import parse_model

RPM = np.pi / 30


def small_model(spec, method, dof):
    """The model of ``spec`` on a 10-element mesh (fast to build; the kernel sees the same structure)."""
    from rotor_twin.model import build_rotor
    from rotor_twin.reduction import cm_model, craig_bampton_model, lumped_model, sde_model, static_modes_model
    from rotor_twin.reduction.craig_bampton import interface_nodes
    rotor = build_rotor(spec, 10)
    refs = [s * RPM for s in spec.reductions.sde_reference_speeds_rpm]
    if method == "lumped":
        return lumped_model(rotor)
    if method == "sde":
        return sde_model(rotor, dof, refs)
    if method == "static":
        return static_modes_model(rotor, dof, spec.reductions.static_nominal_speed_rpm * RPM)
    if method == "cb":
        return craig_bampton_model(rotor, 4 * len(interface_nodes(rotor)) + dof)
    return cm_model(rotor, dof, refs)


def uniform_shaft_spec(length_m=4.0, diameter_m=0.05, n_elements=50, bearings=None, disks=(), mass_matrix="lumped",
                       density=7800.0, youngs=2.0e11, alpha=0.0, beta=0.0, excitation_z=None):
    """A uniform solid shaft; ``bearings`` is a list of (z, k_translational, c, tilt_k) tuples."""
    table = lambda k, c: {"speed_rpm": [1.0], "kxx": [k], "kxy": [0.0], "kyx": [0.0], "kyy": [k],  # noqa: E731
                          "dxx": [c], "dxy": [0.0], "dyx": [0.0], "dyy": [c]}
    data = {
        "name": "synthetic",
        "shaft": {"length_m": length_m, "n_elements": n_elements, "mass_matrix": mass_matrix,
                  "outer_diameter_m": diameter_m, "inner_diameter_m": 0.0,
                  "material": {"density_kg_m3": density, "youngs_modulus_pa": youngs}},
        "disks": [dict(d) for d in disks],
        "bearings": [{"name": f"b{i + 1}", "z_m": z, "model": "table", "table": table(k, c),
                      "tilt_stiffness_n_m_rad": kt, "tilt_damping_n_m_s_rad": 0.0}
                     for i, (z, k, c, kt) in enumerate(bearings)],
        "damping": {"alpha_1_s": alpha, "beta_s": beta, "beta_on_bearings": False},
        "excitation": {"z_m": length_m / 2 if excitation_z is None else excitation_z, "pole_multiple": 1,
                       "amplitude_n": 1.0, "law": "constant"},
        "reductions": {"sde_reference_speeds_rpm": [1.0], "static_nominal_speed_rpm": 1.0},
    }
    return parse_model(data)
