"""A node's start-up parameter overrides, read from its ROS arguments before the node exists.

Why: rmw_fastrtps creates the process's DDS participant when the first node of a context is
created (``rmw_create_node`` -> ``init_context_impl``), not in ``rclpy.init`` (``rmw_init`` only
allocates).  A node that validates its parameters in its constructor has already joined DDS when
it refuses them, and Fast DDS 3.2 can deadlock or crash while tearing down such a young
participant when its peers come and go at the same time (several failing nodes started at once).
:func:`rotor_twin.ros.spin.run_nodes` therefore runs each node's start-up check on what this
module returns, between ``rclpy.init`` and the first node: a bad value is refused with no
participant ever created.

What rclpy would hand the node, computed by rcl itself (through ``ctypes``, the library rclpy
has already loaded): ``rcl_parse_arguments`` parses ``--ros-args`` (``-p name:=value`` values
typed by rcl's YAML rules, ``--params-file FILE`` sections), ``rcl_remap_node_name`` and
``rcl_remap_node_namespace`` apply ``-r __node:=`` / ``-r __ns:=`` (also ``name:__node:=``), and the
sections that apply to the node's fully qualified name are merged in order with rclpy's own
matching (``/*`` is one token, ``/**`` any number; ``Node.get_parameters`` in rclpy's
``node.cpp``).  ``test_startup.py`` compares the result with a real node's overrides.
"""
import ctypes
import re
from ctypes import CFUNCTYPE, POINTER, Structure, c_bool, c_char_p, c_double, c_int, c_int64, c_size_t, c_void_p
from dataclasses import dataclass, field

__all__ = ["StartNode", "start_overrides"]


class _Allocator(Structure):          # rcutils_allocator_t
    _fields_ = [("allocate", c_void_p), ("deallocate", CFUNCTYPE(None, c_void_p, c_void_p)),
                ("reallocate", c_void_p), ("zero_allocate", c_void_p), ("state", c_void_p)]


class _Arguments(Structure):          # rcl_arguments_t
    _fields_ = [("impl", c_void_p)]


def _array(ctype):
    return type(f"_Array_{ctype.__name__}", (Structure,), {"_fields_": [("values", POINTER(ctype)),
                                                                        ("size", c_size_t)]})


class _StringArray(Structure):        # rcutils_string_array_t
    _fields_ = [("size", c_size_t), ("data", POINTER(c_char_p)), ("allocator", _Allocator)]


class _Variant(Structure):            # rcl_variant_t (rcl_yaml_param_parser/types.h)
    _fields_ = [("bool_value", POINTER(c_bool)), ("integer_value", POINTER(c_int64)),
                ("double_value", POINTER(c_double)), ("string_value", c_char_p),
                ("byte_array_value", POINTER(_array(ctypes.c_uint8))), ("bool_array_value", POINTER(_array(c_bool))),
                ("integer_array_value", POINTER(_array(c_int64))),
                ("double_array_value", POINTER(_array(c_double))), ("string_array_value", POINTER(_StringArray))]


class _NodeParams(Structure):         # rcl_node_params_t
    _fields_ = [("parameter_names", POINTER(c_char_p)), ("parameter_values", POINTER(_Variant)),
                ("num_params", c_size_t), ("capacity_params", c_size_t)]


class _Params(Structure):             # rcl_params_t
    _fields_ = [("node_names", POINTER(c_char_p)), ("params", POINTER(_NodeParams)), ("num_nodes", c_size_t),
                ("capacity_nodes", c_size_t), ("allocator", _Allocator)]


class _ErrorString(Structure):        # rcutils_error_string_t
    _fields_ = [("str", ctypes.c_char * 1024)]


_LIBS = {}


def _rcl():
    """librcl, librcl_yaml_param_parser and librcutils as loaded by rclpy (same copies, same process)."""
    if not _LIBS:
        from rclpy.impl.implementation_singleton import rclpy_implementation  # noqa: F401  (loads the libraries)
        rcl, yaml, rcutils = (ctypes.CDLL(n) for n in ("librcl.so", "librcl_yaml_param_parser.so", "librcutils.so"))
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_get_error_string.restype = _ErrorString
        rcl.rcl_get_zero_initialized_arguments.restype = _Arguments
        rcl.rcl_parse_arguments.argtypes = [c_int, POINTER(c_char_p), _Allocator, POINTER(_Arguments)]
        rcl.rcl_arguments_get_param_overrides.argtypes = [POINTER(_Arguments), POINTER(POINTER(_Params))]
        for f in (rcl.rcl_remap_node_name, rcl.rcl_remap_node_namespace):
            f.argtypes = [POINTER(_Arguments), POINTER(_Arguments), c_char_p, _Allocator, POINTER(c_void_p)]
        rcl.rcl_arguments_fini.argtypes = [POINTER(_Arguments)]
        yaml.rcl_yaml_node_struct_fini.argtypes = [POINTER(_Params)]
        _LIBS.update(rcl=rcl, yaml=yaml, rcutils=rcutils)
    return _LIBS["rcl"], _LIBS["yaml"], _LIBS["rcutils"]


def _value(v: _Variant):
    """The Python value rclpy makes of an rcl_variant_t (``_parameter_from_rcl_variant``)."""
    if v.bool_value:
        return bool(v.bool_value[0])
    if v.integer_value:
        return int(v.integer_value[0])
    if v.double_value:
        return float(v.double_value[0])
    if v.string_value is not None:
        return v.string_value.decode()
    if v.byte_array_value:
        a = v.byte_array_value[0]
        return bytes(a.values[i] for i in range(a.size))
    for kind, conv in (("bool_array_value", bool), ("integer_array_value", int), ("double_array_value", float)):
        if getattr(v, kind):
            a = getattr(v, kind)[0]
            return [conv(a.values[i]) for i in range(a.size)]
    if v.string_array_value:
        a = v.string_array_value[0]
        return [a.data[i].decode() for i in range(a.size)]
    return None


def _matches(section, fqn):
    """rclpy's rule: a section applies when its name, '/*' as one token and '/**' as any, matches the FQN."""
    name = section if section.startswith("/") else "/" + section
    return re.fullmatch(name.replace("/*", r"(/\w+)"), fqn, flags=re.ASCII) is not None


@dataclass(frozen=True)
class StartNode:
    """Who a node will be and what it is given: its (remapped) name, fully qualified name and overrides."""

    name: str
    fqn: str
    overrides: dict = field(default_factory=dict)
    """{parameter name: value} as rclpy's ``Node._parameter_overrides`` would hold them (lists for arrays)."""


def start_overrides(argv, node_name, namespace="") -> StartNode:
    """The start-up overrides rclpy will give the node ``node_name`` in ``namespace``, from ``argv``.

    Parameters
    ----------
    argv : sequence of str
        The process arguments as given to ``rclpy.init`` (program name first).
    node_name, namespace : str
        As the node passes them to ``rclpy.node.Node`` (before remapping).

    Raises
    ------
    ValueError
        rcl cannot parse the ROS arguments (``rclpy.init`` refuses them first in a node's start).
    """
    rcl, yaml, rcutils = _rcl()
    alloc = rcutils.rcutils_get_default_allocator()
    words = [str(a).encode() for a in argv]
    args = rcl.rcl_get_zero_initialized_arguments()
    if rcl.rcl_parse_arguments(len(words), (c_char_p * max(len(words), 1))(*words), alloc, ctypes.byref(args)):
        text = rcutils.rcutils_get_error_string().str.decode(errors="replace")
        rcutils.rcutils_reset_error()
        raise ValueError(f"cannot parse the ROS arguments: {text}")
    try:
        name = _remapped(rcl, rcutils, rcl.rcl_remap_node_name, args, node_name, alloc) or node_name
        ns = _remapped(rcl, rcutils, rcl.rcl_remap_node_namespace, args, node_name, alloc)
        if ns is None:
            ns = namespace if namespace.startswith("/") else "/" + namespace
        fqn = f"{ns}{name}" if ns.endswith("/") else f"{ns}/{name}"
        params = POINTER(_Params)()
        if rcl.rcl_arguments_get_param_overrides(ctypes.byref(args), ctypes.byref(params)):
            rcutils.rcutils_reset_error()
            raise ValueError("cannot read the parameter overrides of the ROS arguments")
        overrides = {}
        if params:
            try:
                p = params[0]
                for i in range(p.num_nodes):
                    if _matches(p.node_names[i].decode(), fqn):
                        node = p.params[i]
                        for j in range(node.num_params):
                            overrides[node.parameter_names[j].decode()] = _value(node.parameter_values[j])
            finally:
                yaml.rcl_yaml_node_struct_fini(params)
        return StartNode(name, fqn, overrides)
    finally:
        rcl.rcl_arguments_fini(ctypes.byref(args))


def _remapped(rcl, rcutils, remap, args, node_name, alloc):
    out = c_void_p()
    if remap(None, ctypes.byref(args), node_name.encode(), alloc, ctypes.byref(out)):
        text = rcutils.rcutils_get_error_string().str.decode(errors="replace")
        rcutils.rcutils_reset_error()
        raise ValueError(f"cannot remap the node's name: {text}")
    if not out.value:
        return None
    try:
        return ctypes.string_at(out.value).decode()
    finally:
        alloc.deallocate(out.value, alloc.state)
