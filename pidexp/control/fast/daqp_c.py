"""DAQP's C API called from compiled code: the contact QP solved inside the compiled tick.

The daqp wheel's extension module exports DAQP's C functions. `DaqpWorkspace` owns a
`DAQPWorkspace` (DAQP's own heap memory behind it) and the `DAQPProblem` and
`DAQPResult` structs as raw bytes of one int64 buffer, with the addresses of the C
functions it calls, read from the loaded module in this process. `daqp_solve` does in
compiled code what `daqp.Model.update` + `daqp.Model.solve` do (the `daqp` back end of
`pidexp.control.qp_solvers`): the same C calls in the same order, the active set of the
last solve as the starting guess, so that both give the same answer.

The structs' byte layouts below are those of DAQP 0.11.0's headers (csrc/include/types.h
and api.h of its sdist; offsets checked with offsetof on x86_64). Another daqp version
may lay them out differently: `available()` is then False and callers solve through
`daqp.Model` instead. A workspace also checks, after DAQP's setup, that DAQP wrote the
problem's sizes where this layout expects them.
"""

from __future__ import annotations

import ctypes
from importlib import metadata

import daqp
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from pidexp.control.fast.linalg import OPTS

LAYOUT_VERSIONS = ("0.11.0",)  # daqp versions whose struct layouts are the ones below
INF = 1e30  # DAQP_INF
EXIT_OPTIMAL = 1  # DAQP_EXIT_OPTIMAL
# daqp_update_ldp's mask: H (Rinv), A (M), f (v), the bounds (d) and the sense
UPDATE_ALL = 1 | 2 | 4 | 8 | 16

# DAQPProblem (80 bytes): int n @0, m @4, ms @8; pointers H @16, f @24, A @32,
# bupper @40, blower @48, sense @56, break_points @64; int nh @72, problem_type @76
# DAQPResult (64 bytes): x @0, lam @8, double fval @16, soft_slack @24, int exitflag @32,
# iter @36, nodes @40, double solve_time @48, setup_time @56
# DAQPWorkspace (328 bytes): int n @8, m @12, ms @16, int* sense @64
# int64 slots of `DaqpWorkspace.mem`:
_PROBLEM, _RESULT, _WORK = 0, 10, 18  # the three structs (10, 8 and 41 slots)
_WORK_SLOTS = 48  # 384 bytes >= sizeof(DAQPWorkspace)
_FN = _WORK + _WORK_SLOTS  # addresses: setup_daqp_main, daqp_update_ldp, daqp_solve,
_SET_UP = _FN + 4  # allocate_daqp_settings; then: 1 once DAQP's setup succeeded,
_SOLVED = _SET_UP + 1  # 1 once solved (the update then keeps DAQP's active set),
_SETUP_TIME = _SOLVED + 1  # setup_daqp_main's timing (a double), then the int32 sense
_SENSE = _SETUP_TIME + 1
_FUNCTIONS = ("setup_daqp_main", "daqp_update_ldp", "daqp_solve", "allocate_daqp_settings")


def available() -> bool:
    """Whether the installed daqp is one whose struct layouts this module knows."""
    return metadata.version("daqp") in LAYOUT_VERSIONS


def _library() -> ctypes.CDLL:
    return ctypes.CDLL(daqp.__file__)


def _llvm_types(context, numba_types):
    return [context.get_value_type(t) for t in numba_types]


def _void_codegen(context, builder, signature, args):
    fnty = ir.FunctionType(ir.VoidType(), _llvm_types(context, signature.args[1:]))
    builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])
    return context.get_dummy_value()


@intrinsic
def _call_void1(typingctx, fn, a):
    """void fn(a) with fn a C function's address (int64), a a pointer (uintp)."""
    return types.none(fn, a), _void_codegen


@intrinsic
def _call_void2(typingctx, fn, a, b):
    """void fn(a, b) with fn a C function's address (int64), a and b pointers (uintp)."""
    return types.none(fn, a, b), _void_codegen


@intrinsic
def _call_int(typingctx, fn, a, b, c, d):
    """int fn(a, b, c, d) with fn a C function's address (int64), arguments as typed."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(32), _llvm_types(context, signature.args[1:]))
        return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])
    return types.int32(fn, a, b, c, d), codegen


@intrinsic
def _call_int3(typingctx, fn, a, b, c):
    """int fn(a, b, c) with fn a C function's address (int64), arguments as typed."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(32), _llvm_types(context, signature.args[1:]))
        return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])
    return types.int32(fn, a, b, c), codegen


class DaqpWorkspace:
    """A DAQP workspace for one QP of n variables, n bounds and `rows` inequality rows
    (min 1/2 x^T H x + f^T x s.t. lower <= [x; A x] <= upper), set up on the first
    `daqp_solve` and updated in place after it; DAQP's memory freed with this object."""

    def __init__(self, n: int, rows: int):
        m = n + rows
        self.n, self.rows = n, rows
        self.checked = False  # `check_layout` passed after DAQP's setup
        self.mem = np.zeros(_SENSE + (m + 1) // 2, dtype=np.int64)
        lib = _library()
        self.mem[_FN : _FN + 4] = [ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
                                   for name in _FUNCTIONS]
        work = ctypes.c_void_p(self.mem.ctypes.data + 8 * _WORK)
        lib.allocate_daqp_settings(work)  # DAQP's default settings
        # what __del__ calls (bound now: at interpreter exit imports no longer work)
        self._free = (lib.free_daqp_workspace, lib.free_daqp_ldp, work)

    def layout_ok(self) -> bool:
        """Whether DAQP's setup wrote n, m and ms where this module's layout has them."""
        if not self.mem[_SET_UP]:
            return True
        sizes = self.mem[_WORK:].view(np.int32)
        return (int(sizes[2]), int(sizes[3]), int(sizes[4])) == (
            self.n, self.n + self.rows, self.n)

    def check_layout(self) -> None:
        """`layout_ok` once DAQP's setup ran (checked once), else a RuntimeError."""
        if self.checked:
            return
        if not self.layout_ok():
            raise RuntimeError("daqp's workspace is not laid out as pidexp.control.fast."
                               "daqp_c expects: set controller.solver to piqp")
        self.checked = bool(self.mem[_SET_UP])

    def __del__(self):
        free = getattr(self, "_free", None)
        if free is not None:  # as daqp.Model's dealloc: the workspace, then the LDP
            free_workspace, free_ldp, work = free
            free_workspace(work)
            free_ldp(work)


@njit(**OPTS)
def _fill_problem(mem, H, f, A, upper, lower, n, m, sense_address):
    p = mem[_PROBLEM : _PROBLEM + 10]
    sizes = p.view(np.int32)
    sizes[0], sizes[1], sizes[2] = n, m, n  # n, m, ms (the first n rows are bounds on x)
    p[2] = H.ctypes.data
    p[3] = f.ctypes.data
    p[4] = A.ctypes.data
    p[5] = upper.ctypes.data
    p[6] = lower.ctypes.data
    p[7] = sense_address
    p[8] = 0  # no break points (not hierarchical)
    sizes[18], sizes[19] = 0, 0  # nh, problem_type (a QP)


@njit(**OPTS)
def daqp_solve(mem, H, f, A, upper, lower, x, lam):
    """Solve min 1/2 x^T H x + f^T x s.t. lower <= [x; A x] <= upper with DAQP into x (n,)
    and lam (n + rows,) (DAQP's multipliers: the bounds' first), warm-started from the
    last solve's active set. H (n, n), A (rows, n) C-contiguous. Returns (exitflag,
    iterations, solve time [s] by DAQP's own timer); an exitflag < 0 of the setup or the
    update is returned as such (no solve)."""
    n = H.shape[0]
    m = upper.shape[0]
    base = mem.ctypes.data
    problem, result, work = base + 8 * _PROBLEM, base + 8 * _RESULT, base + 8 * _WORK
    setup, update, solve, settings = mem[_FN], mem[_FN + 1], mem[_FN + 2], mem[_FN + 3]
    if mem[_SOLVED]:  # as daqp.Model.update: DAQP's own sense (its last active set)
        sense_address = mem[_WORK + 8]
    else:
        sense_address = base + 8 * _SENSE
    _fill_problem(mem, H, f, A, upper, lower, n, m, sense_address)
    if not mem[_SET_UP]:
        flag = _call_int(setup, problem, work, base + 8 * _SETUP_TIME, np.int32(0))
        if flag < 0:  # DAQP freed its settings: allocate them again for the next try
            _call_void1(settings, work)
            return flag, 0, 0.0
        mem[_SET_UP] = 1
    else:
        flag = _call_int3(update, np.int32(UPDATE_ALL), work, problem)
        if flag < 0:
            return flag, 0, 0.0
    r = mem[_RESULT : _RESULT + 8]
    r[:] = 0
    r[0] = x.ctypes.data
    r[1] = lam.ctypes.data
    _call_void2(solve, result, work)
    mem[_SOLVED] = 1
    ints = r.view(np.int32)
    return int(ints[8]), int(ints[9]), r[6:7].view(np.float64)[0]
