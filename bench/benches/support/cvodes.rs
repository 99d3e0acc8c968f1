//! CVODES (SUNDIALS 6.x, the system library) driving any [`System`]: BDF
//! with Newton iterations, the system's analytic Jacobian through a dense
//! matrix and SUNDIALS' dense LU, or through a compressed-sparse-column
//! matrix of the Jacobian's pattern and KLU. The right-hand side and the
//! Jacobian are the Rust functions of the system behind `extern "C"`
//! callbacks, so the equations are exactly the ones orrery integrates.
//!
//! The only `unsafe` code of orrery-bench: hand-written declarations of the
//! few SUNDIALS calls used (checked against Debian's SUNDIALS 6.4.1 headers:
//! `sunrealtype` = `double`, `sunindextype` = `int64_t`), one owner
//! ([`Cvodes`]) that frees every SUNDIALS object on drop, and the two
//! callbacks. The including target opts out of the crate's `deny(unsafe_code)`
//! for this module alone (`#[allow(unsafe_code)] mod cvodes;`). Only built
//! with the `cvodes` feature, which links `libsundials_cvodes.so.6` (it
//! contains the serial vector, the dense and sparse matrices and the dense
//! solver) and `libsundials_sunlinsolklu.so.4.4.1` (Debian's soname for the
//! KLU solver) by their file names: the sonames pin the SUNDIALS 6 ABI these
//! declarations describe (SUNDIALS 7 changed `SUNContext_Create`).
#![allow(clippy::needless_range_loop, dead_code)]

use std::ffi::{c_int, c_long, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use orrery::runtime::System;

/// `sunindextype` of Debian's build (`SUNDIALS_INT64_T` in
/// `sundials_config.h`).
type SunIndex = i64;

/// Opaque SUNDIALS objects (only ever handled through pointers).
#[repr(C)]
struct SunContextT {
    _opaque: [u8; 0],
}
#[repr(C)]
struct NVectorT {
    _opaque: [u8; 0],
}
#[repr(C)]
struct SunMatrixT {
    _opaque: [u8; 0],
}
#[repr(C)]
struct SunLinSolT {
    _opaque: [u8; 0],
}

type SunContext = *mut SunContextT;
type NVector = *mut NVectorT;
type SunMatrix = *mut SunMatrixT;
type SunLinSol = *mut SunLinSolT;

/// `CVRhsFn` (cvodes.h).
type CvRhsFn = unsafe extern "C" fn(t: f64, y: NVector, ydot: NVector, user: *mut c_void) -> c_int;
/// `CVLsJacFn` (cvodes_ls.h).
type CvLsJacFn = unsafe extern "C" fn(
    t: f64,
    y: NVector,
    fy: NVector,
    jac: SunMatrix,
    user: *mut c_void,
    tmp1: NVector,
    tmp2: NVector,
    tmp3: NVector,
) -> c_int;

const CV_BDF: c_int = 2;
const CV_ONE_STEP: c_int = 2;
const CV_SUCCESS: c_int = 0;
const CV_TSTOP_RETURN: c_int = 1;
const CSC_MAT: c_int = 0;

#[link(
    name = "libsundials_cvodes.so.6",
    kind = "dylib",
    modifiers = "+verbatim"
)]
unsafe extern "C" {
    fn SUNContext_Create(comm: *mut c_void, ctx: *mut SunContext) -> c_int;
    fn SUNContext_Free(ctx: *mut SunContext) -> c_int;

    fn N_VNew_Serial(length: SunIndex, ctx: SunContext) -> NVector;
    fn N_VGetArrayPointer(v: NVector) -> *mut f64;
    fn N_VDestroy(v: NVector);

    fn SUNDenseMatrix(m: SunIndex, n: SunIndex, ctx: SunContext) -> SunMatrix;
    fn SUNDenseMatrix_Data(a: SunMatrix) -> *mut f64;
    fn SUNDenseMatrix_Rows(a: SunMatrix) -> SunIndex;
    fn SUNDenseMatrix_Columns(a: SunMatrix) -> SunIndex;
    fn SUNSparseMatrix(
        m: SunIndex,
        n: SunIndex,
        nnz: SunIndex,
        sparsetype: c_int,
        ctx: SunContext,
    ) -> SunMatrix;
    fn SUNSparseMatrix_Data(a: SunMatrix) -> *mut f64;
    fn SUNSparseMatrix_IndexValues(a: SunMatrix) -> *mut SunIndex;
    fn SUNSparseMatrix_IndexPointers(a: SunMatrix) -> *mut SunIndex;
    fn SUNSparseMatrix_NNZ(a: SunMatrix) -> SunIndex;
    fn SUNSparseMatrix_Columns(a: SunMatrix) -> SunIndex;
    fn SUNMatDestroy(a: SunMatrix);
    fn SUNMatZero(a: SunMatrix) -> c_int;
    fn SUNMatMatvec(a: SunMatrix, x: NVector, y: NVector) -> c_int;

    fn SUNLinSol_Dense(y: NVector, a: SunMatrix, ctx: SunContext) -> SunLinSol;
    fn SUNLinSolFree(s: SunLinSol) -> c_int;

    fn CVodeCreate(lmm: c_int, ctx: SunContext) -> *mut c_void;
    fn CVodeInit(mem: *mut c_void, f: CvRhsFn, t0: f64, y0: NVector) -> c_int;
    fn CVodeSStolerances(mem: *mut c_void, rtol: f64, atol: f64) -> c_int;
    fn CVodeSetUserData(mem: *mut c_void, user: *mut c_void) -> c_int;
    fn CVodeSetMaxNumSteps(mem: *mut c_void, mxsteps: c_long) -> c_int;
    fn CVodeSetStopTime(mem: *mut c_void, tstop: f64) -> c_int;
    fn CVodeSetLinearSolver(mem: *mut c_void, ls: SunLinSol, a: SunMatrix) -> c_int;
    fn CVodeSetJacFn(mem: *mut c_void, jac: CvLsJacFn) -> c_int;
    fn CVode(mem: *mut c_void, tout: f64, yout: NVector, tret: *mut f64, itask: c_int) -> c_int;
    fn CVodeGetDky(mem: *mut c_void, t: f64, k: c_int, dky: NVector) -> c_int;
    fn CVodeGetNumSteps(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeGetNumRhsEvals(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeGetNumLinSolvSetups(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeGetNumErrTestFails(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeGetNumNonlinSolvIters(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeGetNumNonlinSolvConvFails(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeGetNumJacEvals(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeGetNumLinRhsEvals(mem: *mut c_void, n: *mut c_long) -> c_int;
    fn CVodeFree(mem: *mut *mut c_void);
}

#[link(
    name = "libsundials_sunlinsolklu.so.4.4.1",
    kind = "dylib",
    modifiers = "+verbatim"
)]
unsafe extern "C" {
    fn SUNLinSol_KLU(y: NVector, a: SunMatrix, ctx: SunContext) -> SunLinSol;
}

/// Which linear solver CVODES's Newton iteration uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Linear {
    /// `SUNDenseMatrix` + `SUNLinSol_Dense` (SUNDIALS' own dense LU with
    /// partial pivoting).
    Dense,
    /// `SUNSparseMatrix` (CSC) of the Jacobian pattern plus the diagonal +
    /// `SUNLinSol_KLU`.
    Klu,
}

/// What CVODES reports about one run (its own counters).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CvodesStats {
    /// Internal steps taken (accepted; failed attempts are counted below).
    pub steps: u64,
    /// Local error test failures (rejected attempts).
    pub err_test_fails: u64,
    /// Calls of the right-hand side by the integrator.
    pub rhs: u64,
    /// Right-hand side calls for difference-quotient Jacobians (0 with the
    /// analytic one).
    pub lin_rhs: u64,
    /// Jacobian evaluations.
    pub jac: u64,
    /// Linear solver setups: one LU factorization of I − γJ each.
    pub lin_setups: u64,
    /// Newton iterations.
    pub newton_iters: u64,
    /// Newton convergence failures.
    pub newton_conv_fails: u64,
}

/// What a run needs besides the system and the initial state.
#[derive(Clone, Copy, Debug)]
pub struct CvodesOptions<'a> {
    /// Scalar relative tolerance.
    pub rtol: f64,
    /// Scalar absolute tolerance.
    pub atol: f64,
    /// Step budget (`CVodeSetMaxNumSteps`).
    pub max_steps: u64,
    /// The linear solver.
    pub linear: Linear,
    /// The Jacobian's structural non-zeros (i, j), for [`Linear::Klu`]; the
    /// diagonal is added.
    pub pattern: &'a [(usize, usize)],
}

/// The callbacks' data: the system and the scratch Jacobian.
struct UserData<S, const D: usize> {
    sys: S,
    jac: Box<[[f64; D]; D]>,
    /// CSC of the sparse pattern: column pointers, row indices, and for
    /// every stored entry its (row, column).
    col_ptr: Vec<SunIndex>,
    row_idx: Vec<SunIndex>,
    entries: Vec<(usize, usize)>,
}

/// The state vector behind an N_Vector of length D.
///
/// SAFETY (for callers): `v` must be a live serial N_Vector of length D
/// whose data no other reference aliases for `'a`.
unsafe fn slice_mut<'a, const D: usize>(v: NVector) -> &'a mut [f64; D] {
    // SAFETY: the caller guarantees a serial vector of length D; its data
    // pointer is then valid, aligned for f64 and D elements long.
    unsafe { &mut *N_VGetArrayPointer(v).cast::<[f64; D]>() }
}

/// `CVRhsFn`: ydot = f(t, y).
unsafe extern "C" fn rhs_cb<S: System<D>, const D: usize>(
    t: f64,
    y: NVector,
    ydot: NVector,
    user: *mut c_void,
) -> c_int {
    // SAFETY: `user` is the `UserData<S, D>` that `Cvodes::new` registered
    // and keeps alive until after `CVodeFree`; CVODES calls back on this
    // thread only, inside `CVode`, while nothing else touches it. `y` and
    // `ydot` are distinct serial vectors of length D cloned from y0 (CVODES
    // never passes the same vector as both).
    let (data, y, ydot) = unsafe {
        (
            &*user.cast::<UserData<S, D>>(),
            &*slice_mut::<D>(y),
            slice_mut::<D>(ydot),
        )
    };
    match catch_unwind(AssertUnwindSafe(|| data.sys.rhs(t, y, ydot))) {
        Ok(()) => 0,
        // A panic must not unwind into C: an unrecoverable failure instead.
        Err(_) => -1,
    }
}

/// `CVLsJacFn` for the dense matrix: column-major, `data[j·D + i] = J_ij`.
unsafe extern "C" fn jac_dense_cb<S: System<D>, const D: usize>(
    t: f64,
    y: NVector,
    _fy: NVector,
    jac: SunMatrix,
    user: *mut c_void,
    _tmp1: NVector,
    _tmp2: NVector,
    _tmp3: NVector,
) -> c_int {
    // SAFETY: as in `rhs_cb` for `user` and `y` (here the only reference to
    // the user data, so `&mut` is exclusive); `jac` is the D × D dense
    // matrix registered with `CVodeSetLinearSolver`, whose D² column-major
    // values do not overlap any vector.
    let (data, y, m) = unsafe {
        (
            &mut *user.cast::<UserData<S, D>>(),
            &*slice_mut::<D>(y),
            std::slice::from_raw_parts_mut(SUNDenseMatrix_Data(jac), D * D),
        )
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        data.sys.jacobian(t, y, &mut data.jac);
        for j in 0..D {
            for i in 0..D {
                m[j * D + i] = data.jac[i][j];
            }
        }
    }));
    if r.is_ok() { 0 } else { -1 }
}

/// `CVLsJacFn` for the CSC matrix: CVODES zeroes it (index pointers too)
/// before every call, so the structure is written each time.
unsafe extern "C" fn jac_sparse_cb<S: System<D>, const D: usize>(
    t: f64,
    y: NVector,
    _fy: NVector,
    jac: SunMatrix,
    user: *mut c_void,
    _tmp1: NVector,
    _tmp2: NVector,
    _tmp3: NVector,
) -> c_int {
    // SAFETY: as in `jac_dense_cb`; `jac` is the CSC matrix created with
    // D columns and `entries.len()` non-zeros (checked in `Cvodes::new`;
    // CVODES's copies keep that capacity), so its index-pointer array has
    // D + 1 elements and its value and index arrays `entries.len()`.
    let (data, y, vals, rows, cols) = unsafe {
        let data = &mut *user.cast::<UserData<S, D>>();
        let nnz = data.entries.len();
        (
            data,
            &*slice_mut::<D>(y),
            std::slice::from_raw_parts_mut(SUNSparseMatrix_Data(jac), nnz),
            std::slice::from_raw_parts_mut(SUNSparseMatrix_IndexValues(jac), nnz),
            std::slice::from_raw_parts_mut(SUNSparseMatrix_IndexPointers(jac), D + 1),
        )
    };
    let r = catch_unwind(AssertUnwindSafe(|| {
        data.sys.jacobian(t, y, &mut data.jac);
        cols.copy_from_slice(&data.col_ptr);
        rows.copy_from_slice(&data.row_idx);
        for (v, &(i, j)) in vals.iter_mut().zip(&data.entries) {
            *v = data.jac[i][j];
        }
    }));
    if r.is_ok() { 0 } else { -1 }
}

/// The CSC structure of `pattern` ∪ diagonal: (column pointers, row
/// indices, (row, column) of every stored entry), rows sorted in each
/// column.
pub fn csc_pattern<const D: usize>(
    pattern: &[(usize, usize)],
) -> (Vec<SunIndex>, Vec<SunIndex>, Vec<(usize, usize)>) {
    let mut s = vec![[false; D]; D];
    for &(i, j) in pattern {
        s[j][i] = true;
    }
    for (k, col) in s.iter_mut().enumerate() {
        col[k] = true;
    }
    let (mut col_ptr, mut row_idx, mut entries) = (vec![0], Vec::new(), Vec::new());
    for (j, col) in s.iter().enumerate() {
        for (i, &nz) in col.iter().enumerate() {
            if nz {
                row_idx.push(i as SunIndex);
                entries.push((i, j));
            }
        }
        col_ptr.push(row_idx.len() as SunIndex);
    }
    (col_ptr, row_idx, entries)
}

/// Receives samples (t, x(t)).
pub type SinkFn<'a, const D: usize> = &'a mut dyn FnMut(f64, &[f64; D]);

/// Where [`Cvodes::advance`] hands out samples: every `dt`, `next` the
/// index of the next sample time.
pub struct Sampler<'a, const D: usize> {
    /// Receives (t, x(t)).
    pub f: SinkFn<'a, D>,
    /// The sample interval.
    pub dt: f64,
    /// The next sample is at `next · dt`.
    pub next: usize,
}

/// One CVODES integrator and everything it owns; dropping it frees them
/// (integrator memory, linear solver, matrix, vectors, context, then the
/// callbacks' data).
pub struct Cvodes<S, const D: usize> {
    ctx: SunContext,
    y: NVector,
    tmp: NVector,
    a: SunMatrix,
    ls: SunLinSol,
    mem: *mut c_void,
    /// From `Box::into_raw`; freed last in `drop`.
    data: *mut UserData<S, D>,
    t: f64,
}

impl<S, const D: usize> Drop for Cvodes<S, D> {
    fn drop(&mut self) {
        // SAFETY: every pointer is null or the live object its constructor
        // returned, owned by this value alone and freed exactly once here,
        // in dependency order (CVodeFree first: it may still refer to the
        // solver and matrix; the context last of the SUNDIALS objects;
        // the callbacks' data after CVODES can no longer call back).
        unsafe {
            if !self.mem.is_null() {
                CVodeFree(&mut self.mem);
            }
            if !self.ls.is_null() {
                SUNLinSolFree(self.ls);
            }
            if !self.a.is_null() {
                SUNMatDestroy(self.a);
            }
            for v in [self.y, self.tmp] {
                if !v.is_null() {
                    N_VDestroy(v);
                }
            }
            if !self.ctx.is_null() {
                SUNContext_Free(&mut self.ctx);
            }
            if !self.data.is_null() {
                drop(Box::from_raw(self.data));
            }
        }
    }
}

fn check(what: &str, flag: c_int) -> Result<(), String> {
    if flag < 0 {
        Err(format!("{what} failed: flag {flag}"))
    } else {
        Ok(())
    }
}

fn non_null<T>(what: &str, p: *mut T) -> Result<*mut T, String> {
    if p.is_null() {
        Err(format!("{what} returned NULL"))
    } else {
        Ok(p)
    }
}

impl<S: System<D>, const D: usize> Cvodes<S, D> {
    /// A BDF/Newton integrator of `sys` from `x0` at t = 0 with the
    /// analytic Jacobian and `opts`.
    pub fn new(sys: S, x0: &[f64; D], opts: &CvodesOptions<'_>) -> Result<Self, String> {
        let (col_ptr, row_idx, entries) = match opts.linear {
            Linear::Dense => (Vec::new(), Vec::new(), Vec::new()),
            Linear::Klu => csc_pattern::<D>(opts.pattern),
        };
        if opts.linear == Linear::Klu
            && let Some(&(i, j)) = opts.pattern.iter().find(|&&(i, j)| i >= D || j >= D)
        {
            return Err(format!("pattern entry ({i}, {j}) outside {D} × {D}"));
        }
        let data = Box::new(UserData {
            sys,
            jac: Box::new([[0.0; D]; D]),
            col_ptr,
            row_idx,
            entries,
        });
        let mut me = Cvodes {
            ctx: std::ptr::null_mut(),
            y: std::ptr::null_mut(),
            tmp: std::ptr::null_mut(),
            a: std::ptr::null_mut(),
            ls: std::ptr::null_mut(),
            mem: std::ptr::null_mut(),
            data: Box::into_raw(data),
            t: 0.0,
        };
        let n = D as SunIndex;
        // SAFETY: plain constructor calls with valid arguments; every result
        // is checked for NULL / a negative flag before it is used, and is
        // stored in `me` at once, so `Drop` frees it on every error path.
        // `me.data` is a live heap allocation that outlives the integrator
        // memory (`Drop` frees it last). The vectors have length D, as the
        // callbacks assume.
        unsafe {
            check(
                "SUNContext_Create",
                SUNContext_Create(std::ptr::null_mut(), &mut me.ctx),
            )?;
            non_null("SUNContext_Create", me.ctx)?;
            me.y = non_null("N_VNew_Serial", N_VNew_Serial(n, me.ctx))?;
            me.tmp = non_null("N_VNew_Serial", N_VNew_Serial(n, me.ctx))?;
            slice_mut::<D>(me.y).copy_from_slice(x0);
            me.mem = non_null("CVodeCreate", CVodeCreate(CV_BDF, me.ctx))?;
            check("CVodeInit", CVodeInit(me.mem, rhs_cb::<S, D>, 0.0, me.y))?;
            check(
                "CVodeSStolerances",
                CVodeSStolerances(me.mem, opts.rtol, opts.atol),
            )?;
            check("CVodeSetUserData", CVodeSetUserData(me.mem, me.data.cast()))?;
            let max_steps = c_long::try_from(opts.max_steps).map_err(|e| e.to_string())?;
            check(
                "CVodeSetMaxNumSteps",
                CVodeSetMaxNumSteps(me.mem, max_steps),
            )?;
            match opts.linear {
                Linear::Dense => {
                    me.a = non_null("SUNDenseMatrix", SUNDenseMatrix(n, n, me.ctx))?;
                    if SUNDenseMatrix_Rows(me.a) != n || SUNDenseMatrix_Columns(me.a) != n {
                        return Err("SUNDenseMatrix has the wrong shape".into());
                    }
                    me.ls = non_null("SUNLinSol_Dense", SUNLinSol_Dense(me.y, me.a, me.ctx))?;
                }
                Linear::Klu => {
                    let nnz = (*me.data).entries.len() as SunIndex;
                    me.a = non_null(
                        "SUNSparseMatrix",
                        SUNSparseMatrix(n, n, nnz, CSC_MAT, me.ctx),
                    )?;
                    if SUNSparseMatrix_NNZ(me.a) != nnz || SUNSparseMatrix_Columns(me.a) != n {
                        return Err("SUNSparseMatrix has the wrong shape".into());
                    }
                    me.ls = non_null("SUNLinSol_KLU", SUNLinSol_KLU(me.y, me.a, me.ctx))?;
                }
            }
            check(
                "CVodeSetLinearSolver",
                CVodeSetLinearSolver(me.mem, me.ls, me.a),
            )?;
            let jac: CvLsJacFn = match opts.linear {
                Linear::Dense => jac_dense_cb::<S, D>,
                Linear::Klu => jac_sparse_cb::<S, D>,
            };
            check("CVodeSetJacFn", CVodeSetJacFn(me.mem, jac))?;
        }
        Ok(me)
    }

    /// The system (for counters kept inside it).
    pub fn system(&self) -> &S {
        // SAFETY: `data` is live until drop; outside `CVode` no callback
        // holds a reference to it.
        unsafe { &(*self.data).sys }
    }

    /// Integrates to `stop` exactly (`CVodeSetStopTime`, one step at a
    /// time); after every step, `sink` gets the interpolated state
    /// (`CVodeGetDky`) at each of the times `k·dt` passed by the step that
    /// has not been handed out yet, never an extra step. The state at `stop`.
    pub fn advance(
        &mut self,
        stop: f64,
        mut sink: Option<&mut Sampler<'_, D>>,
    ) -> Result<[f64; D], String> {
        // SAFETY: `mem`, `y` and `tmp` are live (constructed in `new`);
        // `tret` is a valid out-pointer; the callbacks' data is not
        // borrowed here while CVODES runs (`&mut self`). The vectors have
        // length D.
        unsafe {
            check("CVodeSetStopTime", CVodeSetStopTime(self.mem, stop))?;
            loop {
                let mut tret = self.t;
                let flag = CVode(self.mem, stop, self.y, &mut tret, CV_ONE_STEP);
                if flag < 0 {
                    return Err(format!("CVode failed at t = {tret}: flag {flag}"));
                }
                self.t = tret;
                if let Some(smp) = sink.as_mut() {
                    loop {
                        let ts = smp.next as f64 * smp.dt;
                        if ts > tret * (1.0 + 1e-14) || ts > stop + 1e-12 {
                            break;
                        }
                        check("CVodeGetDky", CVodeGetDky(self.mem, ts, 0, self.tmp))?;
                        (smp.f)(ts, slice_mut::<D>(self.tmp));
                        smp.next += 1;
                    }
                }
                if flag == CV_TSTOP_RETURN {
                    return Ok(*slice_mut::<D>(self.y));
                }
                if flag != CV_SUCCESS {
                    return Err(format!("CVode returned {flag} at t = {tret}"));
                }
            }
        }
    }

    /// CVODES's counters so far.
    pub fn stats(&self) -> Result<CvodesStats, String> {
        let get = |what: &str, f: unsafe extern "C" fn(*mut c_void, *mut c_long) -> c_int| {
            let mut n: c_long = 0;
            // SAFETY: `mem` is live; `n` is a valid out-pointer.
            check(what, unsafe { f(self.mem, &mut n) })?;
            u64::try_from(n).map_err(|e| e.to_string())
        };
        Ok(CvodesStats {
            steps: get("CVodeGetNumSteps", CVodeGetNumSteps)?,
            err_test_fails: get("CVodeGetNumErrTestFails", CVodeGetNumErrTestFails)?,
            rhs: get("CVodeGetNumRhsEvals", CVodeGetNumRhsEvals)?,
            lin_rhs: get("CVodeGetNumLinRhsEvals", CVodeGetNumLinRhsEvals)?,
            jac: get("CVodeGetNumJacEvals", CVodeGetNumJacEvals)?,
            lin_setups: get("CVodeGetNumLinSolvSetups", CVodeGetNumLinSolvSetups)?,
            newton_iters: get("CVodeGetNumNonlinSolvIters", CVodeGetNumNonlinSolvIters)?,
            newton_conv_fails: get(
                "CVodeGetNumNonlinSolvConvFails",
                CVodeGetNumNonlinSolvConvFails,
            )?,
        })
    }
}

impl<S: System<D>, const D: usize> Cvodes<S, D> {
    /// The Jacobian of the system at (t, x) as CVODES receives it: the
    /// callback of `opts.linear` fills this integrator's matrix as CVODES
    /// would call it (after zeroing it, as CVODES does), then each column
    /// j is read back as A·e_j through SUNDIALS' own `SUNMatMatvec`, so the
    /// storage layout is the library's, not this module's assumption.
    pub fn jacobian_as_cvodes_sees_it(
        &mut self,
        linear: Linear,
        t: f64,
        x: &[f64; D],
    ) -> Result<[[f64; D]; D], String> {
        let mut out = [[0.0; D]; D];
        let cb: CvLsJacFn = match linear {
            Linear::Dense => jac_dense_cb::<S, D>,
            Linear::Klu => jac_sparse_cb::<S, D>,
        };
        // SAFETY: `a`, `y`, `tmp` and `data` are live and of the shapes
        // the callbacks assume (`linear` must be the one this integrator was
        // built with: checked by the caller through `opts`); no callback
        // runs concurrently. `y` and `tmp` are distinct vectors of length D.
        unsafe {
            check("SUNMatZero", SUNMatZero(self.a))?;
            slice_mut::<D>(self.y).copy_from_slice(x);
            check(
                "jacobian callback",
                cb(
                    t,
                    self.y,
                    self.tmp,
                    self.a,
                    self.data.cast(),
                    self.tmp,
                    self.tmp,
                    self.tmp,
                ),
            )?;
            for j in 0..D {
                let e = slice_mut::<D>(self.y);
                *e = [0.0; D];
                e[j] = 1.0;
                check("SUNMatMatvec", SUNMatMatvec(self.a, self.y, self.tmp))?;
                let col = slice_mut::<D>(self.tmp);
                for i in 0..D {
                    out[i][j] = col[i];
                }
            }
        }
        Ok(out)
    }
}

/// Integrates `sys` from `x0` at t = 0 through `stops` (increasing; the
/// last is the end), stopping exactly at each; `sink`, if any, receives
/// the interpolated state every `dt` from t = 0 on. The end state and
/// CVODES's counters.
pub fn integrate<S: System<D>, const D: usize>(
    sys: S,
    x0: &[f64; D],
    stops: &[f64],
    opts: &CvodesOptions<'_>,
    sink: Option<(SinkFn<'_, D>, f64)>,
) -> Result<([f64; D], CvodesStats), String> {
    let mut cv = Cvodes::new(sys, x0, opts)?;
    let mut sampler = sink.map(|(f, dt)| {
        f(0.0, x0);
        Sampler { f, dt, next: 1 }
    });
    let mut x = *x0;
    for &stop in stops {
        x = cv.advance(stop, sampler.as_mut())?;
    }
    Ok((x, cv.stats()?))
}
