"""Craig-Bampton reduction (paper section 2.4).

Interface (primary) nodes are the bearing nodes and the forced nodes (one per excitation source),
all four DOFs each; the static modes are ``S = [I; -K_ss^-1 K_sp]`` of the shaft stiffness
without bearings and the inner modes are the fixed-interface modes of (K_ss, M_ss).  The bearings act on the interface
coordinates, which are physical DOFs of the reduced model: the support forces
``-K_b(Omega) x_b - (D_b + beta K_b)(Omega) x_b'`` from the speed-interpolated table are the
paper's external support loads, written here as the equivalent speed-dependent terms of the
reduced K and C (they touch only the interface rows and columns).  With all inner modes kept, the
transformation is square and the model equals the lumped-mass model exactly.
"""
import numpy as np
import scipy.linalg as sla

from ..config import ConfigError
from ..model import RotorModel
from .base import ReducedModel
from .lumped import tabulate_physical

__all__ = ["craig_bampton_model", "interface_nodes", "craig_bampton_basis"]


def interface_nodes(rotor: RotorModel):
    """Primary nodes: bearing nodes and the forced nodes, sorted."""
    return tuple(sorted(set(rotor.bearing_nodes) | set(rotor.forced_nodes or (rotor.forced_node,))))


def craig_bampton_basis(rotor: RotorModel, n_inner):
    """Transformation T (n_dof, 4 P + n_inner) = [static modes, fixed-interface modes] and its labels."""
    nodes = interface_nodes(rotor)
    P = np.array([4 * i + j for i in nodes for j in range(4)])
    S = np.setdiff1d(np.arange(rotor.n_dof), P)
    if n_inner < 0 or n_inner > len(S):
        raise ConfigError(f"craig_bampton: inner modes must lie in [0, {len(S)}] for this mesh, got {n_inner}")
    Kss = rotor.K_shaft[np.ix_(S, S)]
    Mss = rotor.M[np.ix_(S, S)]
    Ksp = rotor.K_shaft[np.ix_(S, P)]
    T = np.zeros((rotor.n_dof, len(P) + n_inner))
    T[P, np.arange(len(P))] = 1.0
    T[np.ix_(S, np.arange(len(P)))] = -np.linalg.solve(Kss, Ksp)
    if n_inner:
        _, phi = sla.eigh(Kss, Mss, subset_by_index=[0, n_inner - 1])
        T[np.ix_(S, len(P) + np.arange(n_inner))] = phi
    labels = tuple(f"node_{i}.{d}" for i in nodes for d in ("x", "y", "theta", "phi")) + tuple(
        f"inner_{j + 1}" for j in range(n_inner))
    return T, labels


def craig_bampton_model(rotor: RotorModel, n_dof) -> ReducedModel:
    """Craig-Bampton model with ``n_dof`` = 4 P static modes + inner modes in all."""
    n_static = 4 * len(interface_nodes(rotor))
    if n_dof < n_static:
        raise ConfigError(f"craig_bampton: --dof must be at least the {n_static} static (interface) modes, got {n_dof}")
    T, labels = craig_bampton_basis(rotor, int(n_dof) - n_static)
    speeds, M, C, K, G, F, Yq, Yv = tabulate_physical(rotor, T)
    return ReducedModel.from_rotor(
        rotor, method="cb", speeds_rad_s=speeds, M=M, C=C, K=K, G=G, F=F, Yq=Yq, Yv=Yv, dof_labels=labels,
        info={"n_static": n_static, "n_inner": T.shape[1] - n_static, "T": T})
