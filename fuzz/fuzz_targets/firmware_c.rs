//! Call sequences on the firmware's C interface (`firmware/src/ffi.rs`,
//! `orrery_fw_*`), in-process: init, parameters, the whole state, throttle
//! and pressures, 1 ms steps, reading time, states, outputs, names and
//! lookups, with any indices, counts and numbers, null pointers and a
//! handle that was never initialised. Every call must return a status code
//! and nothing may panic. The documented promises are checked too: a
//! refused call changes nothing, and a failed step leaves the state and the
//! time as they were.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use orrery_firmware::N;
use orrery_firmware::ffi::*;
use std::ffi::{CStr, CString};

/// Calls per input.
const MAX_CALLS: usize = 64;
/// 1 ms steps per input (each is one Rodas4 step of the nine-speed model).
const MAX_STEPS: usize = 200;

#[derive(Arbitrary, Debug)]
enum Call {
    Init,
    SetParam {
        index: u16,
        value: f64,
    },
    GetParam {
        index: u16,
        null: bool,
    },
    SetState {
        x: Vec<f64>,
        n: u8,
        null: bool,
    },
    /// One state changed (from the current one), the rest kept.
    Nudge {
        index: u8,
        value: f64,
    },
    SetThrottle(f64),
    SetPressure {
        element: u8,
        pressure: f64,
    },
    Step {
        times: u8,
    },
    Time {
        null: bool,
    },
    State {
        index: u8,
        null: bool,
    },
    Output {
        index: u16,
        null: bool,
    },
    Count(u8),
    Name {
        kind: u8,
        index: u16,
    },
    Lookup {
        kind: u8,
        name: Vec<u8>,
        known: Option<u16>,
    },
}

/// The caller's state: the storage (heap here, 8-byte aligned by its type)
/// and whether it was initialised.
struct Caller {
    fw: Box<OrreryFw>,
    init: bool,
    steps: usize,
}

/// The whole observable state: time and every state variable.
fn observe(fw: *mut OrreryFw) -> (f64, [f64; N]) {
    let mut t = f64::NAN;
    assert_eq!(orrery_fw_time(fw, &mut t), ORRERY_FW_OK);
    let mut x = [f64::NAN; N];
    for (i, v) in x.iter_mut().enumerate() {
        assert_eq!(orrery_fw_state(fw, i as u32, v), ORRERY_FW_OK);
    }
    (t, x)
}

fn same(a: &(f64, [f64; N]), b: &(f64, [f64; N])) -> bool {
    a.0.to_bits() == b.0.to_bits()
        && a.1
            .iter()
            .zip(&b.1)
            .all(|(p, q)| p.to_bits() == q.to_bits())
}

impl Caller {
    fn call(&mut self, call: Call) {
        let fw: *mut OrreryFw = &mut *self.fw;
        let expected = if self.init {
            ORRERY_FW_OK
        } else {
            ORRERY_FW_ERR_UNINIT
        };
        let before = self.init.then(|| observe(fw));
        let mut state_may_change = false;
        match call {
            Call::Init => {
                assert_eq!(orrery_fw_init(fw), ORRERY_FW_OK);
                self.init = true;
                return;
            }
            Call::SetParam { index, value } => {
                let r = orrery_fw_set_param(fw, u32::from(index), value);
                if r == ORRERY_FW_OK {
                    let mut back = f64::NAN;
                    assert_eq!(
                        orrery_fw_get_param(fw, u32::from(index), &mut back),
                        ORRERY_FW_OK
                    );
                    assert_eq!(
                        back.to_bits(),
                        value.to_bits(),
                        "parameter {index} not stored"
                    );
                }
                // A non-finite value is refused as such, once the index is
                // valid: the index is checked first (an out-of-range index
                // with a NaN is ERR_INDEX).
                let valid = u32::from(index) < orrery_fw_count(ORRERY_FW_PARAM);
                if !value.is_finite() && self.init && valid {
                    assert_eq!(r, ORRERY_FW_ERR_NON_FINITE);
                }
                if self.init && !valid {
                    assert_eq!(r, ORRERY_FW_ERR_INDEX);
                }
            }
            Call::GetParam { index, null } => {
                let mut v = 0.0;
                let out = if null {
                    std::ptr::null_mut()
                } else {
                    &mut v as *mut f64
                };
                let r = orrery_fw_get_param(fw, u32::from(index), out);
                if null {
                    assert_ne!(r, ORRERY_FW_OK);
                }
            }
            Call::SetState { mut x, n, null } => {
                // The array holds `n` doubles, as the contract requires.
                x.resize(usize::from(n), 0.0);
                let p = if null { std::ptr::null() } else { x.as_ptr() };
                let r = orrery_fw_set_state(fw, p, u32::from(n));
                state_may_change = r == ORRERY_FW_OK;
                if r == ORRERY_FW_OK {
                    assert_eq!(usize::from(n), N);
                }
            }
            Call::Nudge { index, value } => {
                if let Some((_, mut x)) = before {
                    x[usize::from(index) % N] = value;
                    let r = orrery_fw_set_state(fw, x.as_ptr(), N as u32);
                    assert_eq!(r == ORRERY_FW_OK, value.is_finite());
                    state_may_change = true;
                }
            }
            Call::SetThrottle(v) => {
                let r = orrery_fw_set_throttle(fw, v);
                if self.init {
                    assert_eq!(r == ORRERY_FW_OK, (0.0..=1.0).contains(&v));
                }
            }
            Call::SetPressure { element, pressure } => {
                let r = orrery_fw_set_pressure(fw, u32::from(element), pressure);
                if self.init && r == ORRERY_FW_OK {
                    assert!(element < 6 && pressure >= 0.0 && pressure.is_finite());
                }
            }
            Call::Step { times } => {
                for _ in 0..usize::from(times % 16) + 1 {
                    if self.steps >= MAX_STEPS {
                        break;
                    }
                    self.steps += 1;
                    let pre = self.init.then(|| observe(fw));
                    let r = orrery_fw_step(fw);
                    assert!(
                        r == expected || r == ORRERY_FW_ERR_STEP,
                        "step returned {r}"
                    );
                    if r == ORRERY_FW_ERR_STEP {
                        let post = observe(fw);
                        assert!(
                            same(pre.as_ref().unwrap(), &post),
                            "a failed step changed the state"
                        );
                    }
                    if r == ORRERY_FW_OK {
                        state_may_change = true;
                    }
                }
            }
            Call::Time { null } => {
                let mut t = 0.0;
                let out = if null {
                    std::ptr::null_mut()
                } else {
                    &mut t as *mut f64
                };
                let r = orrery_fw_time(fw, out);
                assert!(
                    r == if null && self.init {
                        ORRERY_FW_ERR_NULL
                    } else {
                        expected
                    }
                );
            }
            Call::State { index, null } => {
                let mut v = 0.0;
                let out = if null {
                    std::ptr::null_mut()
                } else {
                    &mut v as *mut f64
                };
                let r = orrery_fw_state(fw, u32::from(index), out);
                if self.init && !null && usize::from(index) < N {
                    assert_eq!(r, ORRERY_FW_OK);
                }
            }
            Call::Output { index, null } => {
                let mut v = 0.0;
                let out = if null {
                    std::ptr::null_mut()
                } else {
                    &mut v as *mut f64
                };
                let r = orrery_fw_output(fw, u32::from(index), out);
                let count = orrery_fw_count(ORRERY_FW_OUTPUT);
                if self.init && !null && u32::from(index) < count {
                    assert_eq!(r, ORRERY_FW_OK);
                }
            }
            Call::Count(kind) => {
                let n = orrery_fw_count(u32::from(kind));
                if u32::from(kind) == ORRERY_FW_STATE {
                    assert_eq!(n as usize, N);
                }
            }
            Call::Name { kind, index } => {
                let p = orrery_fw_name(u32::from(kind), u32::from(index));
                let count = orrery_fw_count(u32::from(kind));
                assert_eq!(p.is_null(), u32::from(index) >= count);
                if !p.is_null() {
                    // SAFETY: a non-null name is a static NUL-terminated string.
                    let name = unsafe { CStr::from_ptr(p) };
                    let mut back = u32::MAX;
                    let r = orrery_fw_lookup(u32::from(kind), name.as_ptr(), &mut back);
                    assert_eq!(r, ORRERY_FW_OK);
                    // Names are unique: the lookup finds this index.
                    assert_eq!(
                        back,
                        u32::from(index),
                        "name {name:?} found at another index"
                    );
                }
            }
            Call::Lookup { kind, name, known } => {
                let kind = u32::from(kind % 5);
                let name = match known {
                    Some(i) => {
                        let p = orrery_fw_name(kind, u32::from(i));
                        if p.is_null() {
                            CString::default()
                        } else {
                            // SAFETY: as above.
                            unsafe { CStr::from_ptr(p) }.to_owned()
                        }
                    }
                    None => CString::new(name.into_iter().filter(|&b| b != 0).collect::<Vec<u8>>())
                        .unwrap_or_default(),
                };
                let mut index = u32::MAX;
                orrery_fw_lookup(kind, name.as_ptr(), &mut index);
                orrery_fw_lookup(kind, std::ptr::null(), &mut index);
            }
        }
        if let Some(before) = before.filter(|_| !state_may_change) {
            assert!(
                same(&before, &observe(fw)),
                "a call that is not a step or a state write changed the state"
            );
        }
    }
}

fuzz_target!(|calls: Vec<Call>| {
    // Zeroed storage: not initialised, so every handle call must be refused.
    // SAFETY: `OrreryFw` is plain words; all-zero is a valid value of it.
    let fw: Box<OrreryFw> = unsafe { Box::new(std::mem::zeroed()) };
    let mut caller = Caller {
        fw,
        init: false,
        steps: 0,
    };
    assert!(orrery_fw_storage_size() == std::mem::size_of::<OrreryFw>());
    assert_eq!(orrery_fw_init(std::ptr::null_mut()), ORRERY_FW_ERR_NULL);
    for call in calls.into_iter().take(MAX_CALLS) {
        if orrery_fuzz::print_inputs() {
            eprintln!("{call:?}");
        }
        caller.call(call);
    }
});
