"""MuJoCo's ``mjModel`` and ``mjData`` seen from compiled code: field offsets and raw reads.

A numba ``cfunc`` installed as a MuJoCo callback (the muscles' ``mjcb_act_dyn`` and
``mjcb_act_gain`` in :mod:`humanarm.compiled`, the servo's ``mjcb_control`` in
:mod:`phantom.servo.compiled`) receives raw ``const mjModel*`` and ``mjData*``. To read a field
it needs the field's byte offset inside the struct. :func:`struct_offsets` takes them from the
C headers the installed MuJoCo wheel ships (``mujoco/include/mujoco/mjmodel.h`` and
``mjdata.h``): the struct definitions are parsed into :mod:`ctypes` structures, which lay the
fields out by the platform's C rules, the same rules the compiler of the MuJoCo library
followed. ``tests/humanarm/test_compiled.py`` checks every offset against the bindings' own
arrays and scalars.

The jitable readers :func:`as_pointer`, :func:`read_scalar` and :func:`read_array` turn an
address (a 64-bit integer, as the callbacks receive their pointers) plus an offset into a value
or a numpy view, in numba code. See docs/design.md ("compiled
callbacks").
"""

from __future__ import annotations

import ctypes
import functools
import re
from pathlib import Path

import mujoco
import numpy as np

__all__ = ["header_dir", "struct_layout", "struct_offsets", "as_pointer", "read_scalar",
           "read_array", "MODEL_FIELDS", "DATA_FIELDS"]

#: The ``mjModel`` fields the compiled callbacks read (keys ``m_<name>`` of the offsets).
MODEL_FIELDS = ("actuator_dyntype", "actuator_gaintype", "actuator_dynprm", "actuator_gainprm",
                "actuator_actadr", "actuator_actnum", "actuator_ctrllimited",
                "actuator_ctrlrange", "actuator_user", "nuser_actuator", "nuserdata",
                "opt.timestep")
#: The ``mjData`` fields they read (keys ``d_<name>``).
DATA_FIELDS = ("ctrl", "act", "act_dot", "actuator_length", "actuator_velocity", "qpos",
               "qvel", "userdata", "time")

_C_TYPES = {"mjtNum": ctypes.c_double, "mjtSize": ctypes.c_int64, "mjtByte": ctypes.c_ubyte,
            "mjtBool": ctypes.c_bool, "int": ctypes.c_int, "float": ctypes.c_float,
            "char": ctypes.c_char, "size_t": ctypes.c_size_t, "uintptr_t": ctypes.c_size_t,
            "uint64_t": ctypes.c_uint64, "void": ctypes.c_void_p}
_FIELD = re.compile(r"^\s*([A-Za-z_]\w*)\s*(\*?)\s*([A-Za-z_]\w*)\s*((?:\[[^\]]+\])*)\s*;")


def header_dir() -> Path:
    """The directory of the installed MuJoCo's C headers (``mujoco/include/mujoco``)."""
    path = Path(mujoco.__file__).parent / "include" / "mujoco"
    if not (path / "mjmodel.h").is_file():
        raise RuntimeError(f"MuJoCo's headers are not at {path}: the compiled callbacks need "
                           f"mjmodel.h and mjdata.h from the mujoco wheel")
    return path


def _constant(name: str) -> int:
    """A dimension macro or enum count (``mjNREF``, ``mjNWARNING``) from the bindings."""
    if hasattr(mujoco, name):
        return int(getattr(mujoco, name))
    for enum in dir(mujoco):
        if enum.startswith("mjt") and hasattr(getattr(mujoco, enum), name):
            return int(getattr(getattr(mujoco, enum), name))
    raise RuntimeError(f"MuJoCo header dimension {name!r}: not found in the bindings")


def _dimension(expression: str) -> int:
    value = 1
    for factor in expression.split("*"):
        factor = factor.strip()
        value *= int(factor) if factor.isdigit() else _constant(factor)
    return value


def _parse(lines: list[str], start: int, types: dict) -> tuple[list, int]:
    """``ctypes`` ``_fields_`` of the struct body starting at ``lines[start]``; the index of
    its closing line."""
    fields, i = [], start
    while i < len(lines):
        line = lines[i].split("//")[0].strip()
        if line.startswith("}"):
            return fields, i
        if line.startswith("struct") and line.endswith("{"):  # an inline anonymous struct
            inner, i = _parse(lines, i + 1, types)
            name = lines[i].split("//")[0].strip().strip("};").strip()
            fields.append((name, type(name, (ctypes.Structure,), {"_fields_": inner})))
        elif line:
            match = _FIELD.match(line)
            if match is None:
                raise RuntimeError(f"MuJoCo header: cannot read the field line {line!r}")
            ctype, pointer, name, dims = match.groups()
            if ctype not in types:
                raise RuntimeError(f"MuJoCo header: unknown type {ctype!r} of field {name!r}")
            kind = ctypes.c_void_p if pointer else types[ctype]
            for dim in reversed(re.findall(r"\[([^\]]+)\]", dims)):
                kind = kind * _dimension(dim)
            fields.append((name, kind))
        i += 1
    raise RuntimeError("MuJoCo header: a struct is not closed")


@functools.cache
def struct_layout(name: str) -> type[ctypes.Structure]:
    """The ``ctypes`` structure of MuJoCo's ``mjModel`` or ``mjData`` (or a struct they hold),
    parsed from the installed headers."""
    lines = []
    for header in ("mjmodel.h", "mjdata.h"):
        lines += (header_dir() / header).read_text().splitlines()
    types = dict(_C_TYPES)
    structs = {}
    for i, line in enumerate(lines):
        match = re.match(r"^typedef struct (\w+)_ \{", line)
        if match:
            structs[match.group(1)] = i
    for struct in ("mjOption", "mjVisual", "mjStatistic", "mjWarningStat", "mjTimerStat",
                   "mjSolverStat", "mjContact", "mjModel", "mjData"):
        if struct in structs:
            types[struct] = None  # a pointer to it may appear before it is built
    for struct in ("mjOption", "mjVisual", "mjStatistic", "mjWarningStat", "mjTimerStat",
                   "mjSolverStat"):
        fields, _ = _parse(lines, structs[struct] + 1, types)
        types[struct] = type(struct, (ctypes.Structure,), {"_fields_": fields})
    if name not in structs:
        raise ValueError(f"struct {name!r}: not in mjmodel.h or mjdata.h")
    if types.get(name) is not None:
        return types[name]
    fields, _ = _parse(lines, structs[name] + 1, types)
    return type(name, (ctypes.Structure,), {"_fields_": fields})


def _offset(struct: type[ctypes.Structure], path: str) -> tuple[int, type]:
    offset = 0
    for part in path.split("."):
        field = getattr(struct, part)
        offset += field.offset
        struct = dict(struct._fields_)[part]
    return offset, struct


@functools.cache
def struct_offsets() -> dict[str, int]:
    """Byte offsets of :data:`MODEL_FIELDS` (keys ``m_<name>``, ``m_timestep`` for
    ``opt.timestep``) and :data:`DATA_FIELDS` (keys ``d_<name>``) in the installed MuJoCo.

    The array fields are pointers (read them with :func:`read_array`); ``m_nuser_actuator``
    and ``m_nuserdata`` are ``mjtSize`` (int64); ``m_timestep`` and ``d_time`` ``mjtNum``
    (float64).
    """
    out = {}
    for prefix, struct, names in (("m", "mjModel", MODEL_FIELDS),
                                  ("d", "mjData", DATA_FIELDS)):
        layout = struct_layout(struct)
        for path in names:
            out[f"{prefix}_{path.split('.')[-1]}"] = _offset(layout, path)[0]
    return out


try:
    import numba
    from numba import types as _nbtypes
    from numba.core import cgutils
    from numba.extending import intrinsic
except ImportError:  # pragma: no cover - numba is a dependency
    numba = None


if numba is not None:
    @intrinsic
    def as_pointer(typingctx, address):
        """``(void*) address`` for an integer address (numba code only)."""
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], cgutils.voidptr_t)
        return _nbtypes.voidptr(address), codegen

    @numba.njit(inline="always")
    def read_scalar(struct, offset, dtype):
        """The ``dtype`` value at byte ``offset`` of the struct at address ``struct``."""
        return numba.carray(as_pointer(struct + offset), 1, dtype)[0]

    @numba.njit(inline="always")
    def read_array(struct, offset, n, dtype):
        """The first ``n`` entries of the array whose pointer the struct holds at ``offset``
        (a writable view)."""
        return numba.carray(as_pointer(read_scalar(struct, offset, np.int64)), n, dtype)
else:  # pragma: no cover
    as_pointer = read_scalar = read_array = None
