//! The C interface: the firmware loop behind `extern "C"` functions, for
//! controller software written in C (header: `firmware/include/orrery_fw.h`,
//! checked against the archive's symbols by `tests/firmware_symbols.rs`).
//!
//! The caller owns the storage: an [`OrreryFw`] (about 20 KB, 8-byte
//! aligned: a static, or a stack or pool object), set up by
//! [`orrery_fw_init`]. Nothing allocates. Every function returns a status
//! code ([`ORRERY_FW_OK`] or a negative `ORRERY_FW_ERR_*`) and writes
//! results through out-pointers; none panics on any argument (null
//! pointers, indices out of range, non-finite numbers and integration
//! failures are codes), so nothing unwinds across the boundary.
//!
//! This is the crate's only module with `unsafe` code: the exported symbols
//! (`#[unsafe(no_mangle)]`) and the dereferences of the caller's pointers,
//! each in one small function below with the reason it is sound. The
//! contract the caller keeps (as for any C API): pointers are either null
//! or valid for the access (a handle: `sizeof(orrery_fw_t)` bytes, 8-byte
//! aligned; a name: NUL-terminated; an array: `n` doubles), and a handle is
//! not used from two threads at once.

// The entry points are safe `extern "C"` functions although they take raw
// pointers: they are called from C, which has no `unsafe`, and their
// contract (null or valid pointers) is the module's, above; every pointer is
// checked for null and dereferenced in one commented `unsafe` block.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use crate::{Commands, Drive, DriveError, N, OUTPUTS_CNAMES, PARAMS_CNAMES, STATES_CNAMES};
use crate::{INPUTS_CNAMES, nine_speed, param_bound, param_mut, take_off_state};
use core::ffi::{CStr, c_char};
use core::mem::{align_of, size_of};

/// Success.
pub const ORRERY_FW_OK: i32 = 0;
/// A pointer argument was null.
pub const ORRERY_FW_ERR_NULL: i32 = -1;
/// The handle was not set up by [`orrery_fw_init`].
pub const ORRERY_FW_ERR_UNINIT: i32 = -2;
/// An index (state, output, parameter, element) or a count is out of range.
pub const ORRERY_FW_ERR_INDEX: i32 = -3;
/// A number argument is NaN or infinite.
pub const ORRERY_FW_ERR_NON_FINITE: i32 = -4;
/// A command is out of its range (throttle outside 0..1, negative
/// pressure), or a parameter out of its bound (an inertia, stiffness or
/// area not > 0, a damping below 0: `orrery_runtime::model::Bound`; the
/// caller has the index, and the name through [`orrery_fw_name`]).
pub const ORRERY_FW_ERR_RANGE: i32 = -5;
/// The integration step failed (non-finite stage values or a singular
/// matrix); the state and time are those before the step.
pub const ORRERY_FW_ERR_STEP: i32 = -6;
/// No variable of that kind has that name.
pub const ORRERY_FW_ERR_NAME: i32 = -7;

/// Kinds of named variables, for [`orrery_fw_count`], [`orrery_fw_name`]
/// and [`orrery_fw_lookup`]: the states x.
pub const ORRERY_FW_STATE: u32 = 0;
/// The inputs u (throttle, then the commanded pressures of FC1 … FC6).
pub const ORRERY_FW_INPUT: u32 = 1;
/// The named outputs (torques, slips, clamp forces, powers, …).
pub const ORRERY_FW_OUTPUT: u32 = 2;
/// The parameters.
pub const ORRERY_FW_PARAM: u32 = 3;

/// Words (8 bytes) of caller-owned storage behind one handle.
pub const ORRERY_FW_STORAGE_WORDS: usize = 2560;

/// The caller-owned storage of one firmware instance (`orrery_fw_t` in C):
/// opaque, 8-byte aligned, [`ORRERY_FW_STORAGE_WORDS`] words.
#[repr(C, align(8))]
pub struct OrreryFw {
    words: [u64; ORRERY_FW_STORAGE_WORDS],
}

/// What lives in an [`OrreryFw`]: a marker word first (so a handle that was
/// never initialised, e.g. zeroed storage, is refused), then the loop.
#[repr(C)]
struct Handle {
    magic: u64,
    drive: Drive,
    commands: Commands,
}

/// "ORRERYFW".
const MAGIC: u64 = 0x4f52_5245_5259_4657;

// The handle fits the storage C allocates, and its alignment is no more
// than the storage's: the casts below rely on both.
const _: () = assert!(size_of::<Handle>() <= size_of::<OrreryFw>());
const _: () = assert!(align_of::<Handle>() <= align_of::<OrreryFw>());

/// The handle behind `fw`, if it is non-null and initialised.
fn handle<'a>(fw: *mut OrreryFw) -> Result<&'a mut Handle, i32> {
    if fw.is_null() {
        return Err(ORRERY_FW_ERR_NULL);
    }
    let h = fw.cast::<Handle>();
    // SAFETY: `fw` is non-null and, by the caller's contract, points to
    // `size_of::<OrreryFw>()` bytes aligned to 8, which hold a `Handle` (size
    // and alignment checked at compile time above). The marker is read
    // through a raw pointer before any reference to the whole `Handle` is
    // made; only storage written by `orrery_fw_init` carries it, and then
    // the rest is a valid `Handle`. No other reference to the storage exists
    // while the returned one lives (one call at a time per handle).
    unsafe {
        if core::ptr::addr_of!((*h).magic).read() != MAGIC {
            return Err(ORRERY_FW_ERR_UNINIT);
        }
        Ok(&mut *h)
    }
}

/// Writes `v` through `out` if it is non-null.
fn put<T>(out: *mut T, v: T) -> i32 {
    if out.is_null() {
        return ORRERY_FW_ERR_NULL;
    }
    // SAFETY: non-null, and by the caller's contract valid and aligned for
    // one `T`; `write` does not read or drop the old (possibly
    // uninitialised) value.
    unsafe { out.write(v) };
    ORRERY_FW_OK
}

fn status(r: Result<(), i32>) -> i32 {
    match r {
        Ok(()) => ORRERY_FW_OK,
        Err(e) => e,
    }
}

fn finite(v: f64) -> Result<f64, i32> {
    if orrery_runtime::math::is_finite(v) {
        Ok(v)
    } else {
        Err(ORRERY_FW_ERR_NON_FINITE)
    }
}

fn names(kind: u32) -> Option<&'static [&'static CStr]> {
    Some(match kind {
        ORRERY_FW_STATE => &STATES_CNAMES,
        ORRERY_FW_INPUT => &INPUTS_CNAMES,
        ORRERY_FW_OUTPUT => &OUTPUTS_CNAMES,
        ORRERY_FW_PARAM => &PARAMS_CNAMES,
        _ => return None,
    })
}

/// The size of [`OrreryFw`] in bytes, for a C program to check its
/// `sizeof(orrery_fw_t)` against the library it links.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_storage_size() -> usize {
    size_of::<OrreryFw>()
}

/// Sets up the storage at `fw`: the take-off state (engine at 1000 rpm,
/// 1st gear's FC2 and FC4 at 20 bar, vehicle at rest), t = 0, the
/// declaration's parameters, all commands zero.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_init(fw: *mut OrreryFw) -> i32 {
    if fw.is_null() {
        return ORRERY_FW_ERR_NULL;
    }
    let drive = match Drive::new(take_off_state()) {
        Ok(d) => d,
        Err(_) => return ORRERY_FW_ERR_STEP,
    };
    let h = Handle {
        magic: MAGIC,
        drive,
        commands: Commands::default(),
    };
    // SAFETY: `fw` is non-null and by the caller's contract valid for
    // writes of `size_of::<OrreryFw>()` bytes aligned to 8, which hold a
    // `Handle` (checked at compile time). `write` does not read the old
    // contents, which may be uninitialised.
    unsafe { fw.cast::<Handle>().write(h) };
    ORRERY_FW_OK
}

/// Sets parameter `index` (the order of [`orrery_fw_name`] with
/// [`ORRERY_FW_PARAM`]) to `value`: [`ORRERY_FW_ERR_NON_FINITE`] for NaN or
/// ±∞, [`ORRERY_FW_ERR_RANGE`] for a value outside the parameter's bound
/// (zero inertia, negative damping); the parameter is unchanged then.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_set_param(fw: *mut OrreryFw, index: u32, value: f64) -> i32 {
    status((|| {
        let h = handle(fw)?;
        if index as usize >= PARAMS_CNAMES.len() {
            return Err(ORRERY_FW_ERR_INDEX);
        }
        let v = finite(value)?;
        if !param_bound(index as usize).admits(v) {
            return Err(ORRERY_FW_ERR_RANGE);
        }
        let mut params = h.drive.params_mut();
        let p = param_mut(&mut params, index as usize).ok_or(ORRERY_FW_ERR_INDEX)?;
        *p = v;
        Ok(())
    })())
}

/// Reads parameter `index` into `*value`.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_get_param(fw: *mut OrreryFw, index: u32, value: *mut f64) -> i32 {
    status((|| {
        let h = handle(fw)?;
        if index as usize >= PARAMS_CNAMES.len() {
            return Err(ORRERY_FW_ERR_INDEX);
        }
        // Read, not `params_mut`: reading does not make the next step
        // re-check the parameters.
        let p = h.drive.params().get(orrery_runtime::model::ParamId(index));
        match put(value, p) {
            ORRERY_FW_OK => Ok(()),
            e => Err(e),
        }
    })())
}

/// Replaces the whole state by the `n` values at `x` (n must be the number
/// of states); the time is kept.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_set_state(fw: *mut OrreryFw, x: *const f64, n: u32) -> i32 {
    status((|| {
        let h = handle(fw)?;
        if x.is_null() {
            return Err(ORRERY_FW_ERR_NULL);
        }
        if n as usize != N {
            return Err(ORRERY_FW_ERR_INDEX);
        }
        // SAFETY: non-null, and by the caller's contract valid for reads of
        // `n` = N doubles, aligned; copied out at once, not kept.
        let xs: [f64; N] = unsafe { x.cast::<[f64; N]>().read() };
        for v in xs {
            finite(v)?;
        }
        h.drive.set_state(xs);
        Ok(())
    })())
}

/// Sets the throttle (0..1) of the next steps.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_set_throttle(fw: *mut OrreryFw, throttle: f64) -> i32 {
    status((|| {
        let h = handle(fw)?;
        let v = finite(throttle)?;
        if !(0.0..=1.0).contains(&v) {
            return Err(ORRERY_FW_ERR_RANGE);
        }
        h.commands.throttle = v;
        h.drive.set_commands(h.commands);
        Ok(())
    })())
}

/// Sets the commanded booster pressure (Pa, ≥ 0) of shift element
/// `element` (0 = FC1 … 5 = FC6) for the next steps.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_set_pressure(fw: *mut OrreryFw, element: u32, pressure: f64) -> i32 {
    status((|| {
        let h = handle(fw)?;
        let v = finite(pressure)?;
        if v < 0.0 {
            return Err(ORRERY_FW_ERR_RANGE);
        }
        let slot = h
            .commands
            .p_cmd
            .get_mut(element as usize)
            .ok_or(ORRERY_FW_ERR_INDEX)?;
        *slot = v;
        h.drive.set_commands(h.commands);
        Ok(())
    })())
}

/// One control period: one fixed step of 1 ms with the commands held. On
/// [`ORRERY_FW_ERR_STEP`] the state and time are unchanged.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_step(fw: *mut OrreryFw) -> i32 {
    status((|| {
        let h = handle(fw)?;
        h.drive.step().map(|_| ()).map_err(|e| match e {
            // The setters check every value, so these cannot happen through
            // this interface; mapped for completeness.
            DriveError::Command { value, .. } | DriveError::Param { value, .. } => {
                if orrery_runtime::math::is_finite(value) {
                    ORRERY_FW_ERR_RANGE
                } else {
                    ORRERY_FW_ERR_NON_FINITE
                }
            }
            DriveError::Step(_) => ORRERY_FW_ERR_STEP,
        })
    })())
}

/// The simulated time (s) into `*t`.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_time(fw: *mut OrreryFw, t: *mut f64) -> i32 {
    match handle(fw) {
        Ok(h) => put(t, h.drive.time()),
        Err(e) => e,
    }
}

/// State `index` into `*value`.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_state(fw: *mut OrreryFw, index: u32, value: *mut f64) -> i32 {
    match handle(fw) {
        Ok(h) => match h.drive.state().get(index as usize) {
            Some(&v) => put(value, v),
            None => ORRERY_FW_ERR_INDEX,
        },
        Err(e) => e,
    }
}

/// Named output `index` at the current time and state into `*value`.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_output(fw: *mut OrreryFw, index: u32, value: *mut f64) -> i32 {
    match handle(fw) {
        Ok(h) => {
            if index as usize >= nine_speed::OUTPUTS {
                return ORRERY_FW_ERR_INDEX;
            }
            let out = h.drive.outputs().to_array();
            match out.get(index as usize) {
                Some(&v) => put(value, v),
                None => ORRERY_FW_ERR_INDEX,
            }
        }
        Err(e) => e,
    }
}

/// The number of variables of `kind` (0 for an unknown kind).
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_count(kind: u32) -> u32 {
    names(kind).map_or(0, |n| n.len() as u32)
}

/// The NUL-terminated name of variable `index` of `kind` (static storage),
/// or null if either is out of range.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_name(kind: u32, index: u32) -> *const c_char {
    match names(kind).and_then(|n| n.get(index as usize)) {
        Some(name) => name.as_ptr(),
        None => core::ptr::null(),
    }
}

/// The index of the variable of `kind` called `name` (NUL-terminated) into
/// `*index`.
#[unsafe(no_mangle)]
pub extern "C" fn orrery_fw_lookup(kind: u32, name: *const c_char, index: *mut u32) -> i32 {
    let Some(list) = names(kind) else {
        return ORRERY_FW_ERR_INDEX;
    };
    if name.is_null() {
        return ORRERY_FW_ERR_NULL;
    }
    // SAFETY: non-null and, by the caller's contract, a NUL-terminated string
    // that stays unchanged during this call; only compared, not kept.
    let wanted = unsafe { CStr::from_ptr(name) };
    match list.iter().position(|n| *n == wanted) {
        Some(i) => put(index, i as u32),
        None => ORRERY_FW_ERR_NAME,
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::boxed::Box;

    fn init() -> Box<OrreryFw> {
        let mut fw = Box::new(OrreryFw {
            words: [0; ORRERY_FW_STORAGE_WORDS],
        });
        assert_eq!(orrery_fw_init(&mut *fw), ORRERY_FW_OK);
        fw
    }

    #[test]
    fn set_param_refuses_values_outside_the_bound_and_keeps_the_old_one() {
        let mut fw = init();
        let fw = &mut *fw;
        let d = &nine_speed::DESCRIPTION;
        let inertia = d.members[0].inertia.index() as u32;
        let damping = d.gear_sets[0].damping.index() as u32;
        let get = |fw: *mut OrreryFw, i: u32| {
            let mut v = f64::NAN;
            assert_eq!(orrery_fw_get_param(fw, i, &mut v), ORRERY_FW_OK);
            v
        };
        let j = get(fw, inertia);
        assert!(j > 0.0);
        assert_eq!(orrery_fw_set_param(fw, inertia, 0.0), ORRERY_FW_ERR_RANGE);
        assert_eq!(orrery_fw_set_param(fw, inertia, -j), ORRERY_FW_ERR_RANGE);
        assert_eq!(
            orrery_fw_set_param(fw, inertia, f64::NAN),
            ORRERY_FW_ERR_NON_FINITE
        );
        assert_eq!(orrery_fw_set_param(fw, damping, -1.0), ORRERY_FW_ERR_RANGE);
        assert_eq!(
            orrery_fw_set_param(fw, PARAMS_CNAMES.len() as u32, 1.0),
            ORRERY_FW_ERR_INDEX
        );
        assert_eq!(get(fw, inertia), j, "unchanged by the refused calls");
        assert_eq!(orrery_fw_set_param(fw, damping, 0.0), ORRERY_FW_OK);
        assert_eq!(orrery_fw_set_param(fw, inertia, 1.5 * j), ORRERY_FW_OK);
        assert_eq!(get(fw, inertia), 1.5 * j);
        assert_eq!(orrery_fw_set_throttle(fw, 1.0), ORRERY_FW_OK);
        assert_eq!(orrery_fw_step(fw), ORRERY_FW_OK);
    }
}
