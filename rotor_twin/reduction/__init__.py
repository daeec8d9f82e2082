"""Shaft models behind one interface (:class:`ReducedModel`): lumped mass, static eigenmodes,
speed-dependent eigenmodes (SDE), Craig-Bampton and speed-dependent complex (state-space) modes.
:func:`build_reduced` picks one by name; :data:`METHODS` is the one list of names."""
from ..config import ConfigError, ModelSpec
from ..methods import METHODS
from ..model import build_rotor
from ..units import RPM_TO_RAD_S
from .base import ReducedModel, StateSpace, SystemAtSpeed, interp_weights
from .complex_modes import ComplexModesModel, cm_model
from .craig_bampton import craig_bampton_model
from .lumped import lumped_model
from .speed_dependent import sde_model
from .static_modes import static_modes_model

__all__ = ["ReducedModel", "SystemAtSpeed", "StateSpace", "ComplexModesModel", "cm_model", "interp_weights",
           "lumped_model", "static_modes_model", "sde_model",
           "craig_bampton_model", "build_reduced", "METHODS"]



def build_reduced(spec: ModelSpec, method: str, dof=None) -> ReducedModel:
    """Build a shaft model by method name, with ``dof`` counted as the paper does.

    ``lumped``: dof = 4 x elements (must be a multiple of 4; default from the model file);
    ``static`` / ``sde``: dof = number of modes (default ``reductions.sde_modes``);
    ``cb``: dof = 4 x interface nodes + inner modes (default: + ``reductions.craig_bampton_inner_modes``);
    ``cm``: dof = first-order states, a conjugate pair counting 2 (default 2 x ``reductions.sde_modes``).
    """
    red = spec.reductions
    if method == "lumped":
        if dof is not None and (dof % 4 or dof < 4):
            raise ConfigError(f"--dof for lumped must be 4 x elements (a positive multiple of 4), got {dof}")
        return lumped_model(build_rotor(spec, None if dof is None else dof // 4))
    rotor = build_rotor(spec)
    if method == "static":
        return static_modes_model(rotor, dof or red.sde_modes, red.static_nominal_speed_rpm * RPM_TO_RAD_S)
    if method == "sde":
        return sde_model(rotor, dof or red.sde_modes, [s * RPM_TO_RAD_S for s in red.sde_reference_speeds_rpm],
                         mac_threshold=red.mac_threshold, max_inserted=red.max_inserted_speeds)
    if method == "cb":
        from .craig_bampton import interface_nodes
        n = dof if dof is not None else 4 * len(interface_nodes(rotor)) + red.craig_bampton_inner_modes
        return craig_bampton_model(rotor, n)
    if method == "cm":
        return cm_model(rotor, dof or 2 * red.sde_modes, [s * RPM_TO_RAD_S for s in red.sde_reference_speeds_rpm],
                        mac_threshold=red.mac_threshold)
    raise ConfigError(f"method: {method!r} is not one of {', '.join(METHODS)}")
