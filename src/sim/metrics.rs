//! Shift-quality metrics of a finished run (issue 14 item 1): for every
//! shift, its phases, the driven side's acceleration and jerk, the output
//! torque's dip and lock-up overshoot, and the energy each shift element
//! dissipates.
//!
//! `orrery simulate` writes them into `summary.json` (`shifts`); a sweep
//! takes [`ShiftMetrics::fields`] as columns. A scenario sets them up in
//! its `[metrics]` table:
//!
//! ```toml
//! [metrics]
//! sync_threshold_rpm = 10          # default
//! friction_area_m2 = { FC2 = 0.03 } # for the specific energy and power
//! ```
//!
//! # Which shifts
//!
//! With a shift controller, every `shift_start` event is a shift: its
//! subject is the gear it goes to, it comes from the gear of the shift
//! before (the first from the gear whose elements are commanded on just
//! before it). Without a controller (plain pressure profiles such as
//! `scenarios/shift-4-5.toml`), shifts are found in the commanded
//! pressures: an element whose command rises from about zero (≤ 0.05 bar,
//! [`COMMAND_OFF_PA`]) above it is on-coming, one whose command falls to
//! about zero is off-going. Each such change runs from the command's
//! departure from its previous level (a profile corner, found between
//! samples by extending the ramp back to that level) to its threshold
//! crossing; changes whose runs overlap form one shift. The gears before
//! and after are the gears of the table whose elements are the elements
//! commanded on before and after (`FC1+FC3+FC6` when no gear matches).
//! In both cases the on-coming elements are those of the new gear not in
//! the old one, the off-going ones those of the old gear not in the new.
//!
//! # Phases
//!
//! The boundaries, each found between samples by linear interpolation:
//!
//! - t_cmd, the **command**: the `shift_start` event, or the first
//!   departure of a command of the shift (`command_time_s`, absolute time);
//! - t_fill, the end of the **fill**: every on-coming element's clamp force
//!   is positive (its piston has overcome the return spring; the clamp
//!   force's rise is extended back to zero from its first two positive
//!   samples). `fill_delay_s` = t_fill − t_cmd; without an on-coming
//!   element there is no fill (`None`, and t_fill = t_cmd below);
//! - t_free, the end of the **torque phase**: every off-going element
//!   carries no torque (its torque has reached zero or changed sign: in a
//!   power-on upshift the on-coming element has taken over the load);
//!   without an off-going element t_free = t_fill;
//! - t_sync, the end of the **inertia phase**, *synchronisation*: the input
//!   speed is within `sync_threshold_rpm` of the new gear's kinematic speed
//!   (gear ratio × output speed), approached from the side it started on.
//!
//! `shift_time_s` = t_sync − t_cmd; `torque_phase_s` and `inertia_phase_s`
//! are the intervals between t_fill, t_free and t_sync, each boundary
//! clamped between its neighbours, so fill + torque + inertia = shift time
//! whenever the on-coming element fills before synchronisation (any
//! upshift; a power-on downshift that synchronises before the fill has an
//! inertia phase of t_sync − t_cmd and no torque phase before it).
//!
//! # The window
//!
//! Acceleration, jerk, torque and energies are taken over the shift window
//! [t_cmd, t_end], t_end = max(t_sync, t_open) + [`POST_SYNC_S`], where
//! t_open is when every off-going element's clamp force is zero (it no
//! longer dissipates): the window holds the lock-up shock and the
//! driveline's ringing after it. It is cut at the next shift's command and
//! at the end of the run; a shift that does not synchronise runs to there.
//! Signals are interpolated linearly at the window's ends; integrals are
//! trapezoids over the samples.
//!
//! # The quantities
//!
//! - `accel_min_m_s2`, `accel_max_m_s2`, `peak_jerk_m_s3` (max |jerk|),
//!   `rms_jerk_m_s3` (√(∫jerk² dt / window length)): the vehicle's
//!   acceleration `a_vehicle` and jerk `jerk_vehicle` — columns the
//!   simulator records from the model's own derivative, not differences of
//!   samples (see [`super::Layout::jerk`]). A model without a vehicle
//!   reports its output member's `alpha_out`, rad/s², and `jerk_out`,
//!   rad/s³, under the same names (their suffixes then read rad/s², rad/s³:
//!   a sweep's columns depend only on the shift elements;
//!   [`ShiftMetrics::motion`] says which).
//! - `torque_dip_Nm`: the gearbox's output torque — what the gear sets and
//!   shift elements exert on the output member, the torque the driveline
//!   sees — at t_cmd minus its minimum over [t_cmd, t_sync] (over the whole
//!   window without synchronisation): how far the drive torque sags in
//!   the torque phase (positive: a dip).
//! - `lockup_overshoot_Nm`: the output torque's maximum over
//!   [t_sync, t_end] minus its value at t_end (the new gear's level): the
//!   shock of the lock-up. `None` without synchronisation.
//! - per element, `energy_<EL>_J` = ∫ T·ω_slip dt over the window (every
//!   element of the model, in model order); `specific_energy_<EL>_J_m2`
//!   and `peak_specific_power_<EL>_W_m2` (max |T·ω_slip| over the window)
//!   per the element's friction area from the scenario's
//!   `[metrics] friction_area_m2` (all its friction faces together, m²;
//!   `None` for elements not named there);
//! - `peak_temperature_<EL>_K`: the highest plate-pack temperature over the
//!   window, in kelvin, for an element with a thermal model
//!   (`heat_capacity`); `None` for one without.

use super::Results;
use super::plan::RPM;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A command at or below this is "off" (about zero), Pa (0.05 bar).
pub const COMMAND_OFF_PA: f64 = 5e3;

/// How long the shift window runs on after synchronisation (and after the
/// off-going elements have opened), s: the lock-up shock and the
/// driveline's first oscillations.
pub const POST_SYNC_S: f64 = 0.1;

/// 0 °C in kelvin: pack temperatures are declared and output in °C, the
/// metric is in K.
const CELSIUS_TO_KELVIN: f64 = 273.15;

/// Settings of the metrics (the scenario's `[metrics]` table).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MetricOptions {
    /// Synchronisation: input speed within this of the new gear's, rpm.
    #[serde(default = "default_sync_rpm")]
    pub sync_threshold_rpm: f64,
    /// Friction area of shift elements by name, m² (specific energy and
    /// power are reported for the elements named here).
    #[serde(default)]
    pub friction_area_m2: BTreeMap<String, f64>,
}

fn default_sync_rpm() -> f64 {
    10.0
}

impl Default for MetricOptions {
    fn default() -> Self {
        MetricOptions {
            sync_threshold_rpm: default_sync_rpm(),
            friction_area_m2: BTreeMap::new(),
        }
    }
}

/// What one shift element did during a shift.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ElementMetrics {
    /// The element's name.
    pub name: String,
    /// Energy dissipated, ∫ T·ω_slip dt over the window, J.
    #[serde(rename = "energy_J")]
    pub energy_j: f64,
    /// Energy per friction area, J/m² (`None` without an area).
    #[serde(rename = "specific_energy_J_m2")]
    pub specific_energy_j_m2: Option<f64>,
    /// Peak dissipated power per friction area, W/m² (`None` without an
    /// area).
    #[serde(rename = "peak_specific_power_W_m2")]
    pub peak_specific_power_w_m2: Option<f64>,
    /// Peak plate-pack temperature over the window, K (`None` without a
    /// thermal model).
    #[serde(rename = "peak_temperature_K")]
    pub peak_temperature_k: Option<f64>,
}

/// The metrics of one shift (see the module docs for every definition).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ShiftMetrics {
    /// Gear before the shift.
    pub from: String,
    /// Gear after the shift.
    pub to: String,
    /// Off-going elements.
    pub off_going: Vec<String>,
    /// On-coming elements.
    pub on_coming: Vec<String>,
    /// Whose acceleration and jerk: `vehicle` (m/s², m/s³) or `output`
    /// (the output member's, rad/s², rad/s³).
    pub motion: String,
    /// The shift window [t_cmd, t_end], s.
    pub window_s: [f64; 2],
    /// Time of the shift command t_cmd, s.
    pub command_time_s: f64,
    /// t_fill − t_cmd, s.
    pub fill_delay_s: Option<f64>,
    /// t_free − t_fill (clamped), s.
    pub torque_phase_s: Option<f64>,
    /// t_sync − t_free (clamped), s.
    pub inertia_phase_s: Option<f64>,
    /// t_sync − t_cmd, s.
    pub shift_time_s: Option<f64>,
    /// Least acceleration over the window.
    #[serde(rename = "accel_min_m_s2")]
    pub accel_min: Option<f64>,
    /// Greatest acceleration over the window.
    #[serde(rename = "accel_max_m_s2")]
    pub accel_max: Option<f64>,
    /// Greatest |jerk| over the window.
    #[serde(rename = "peak_jerk_m_s3")]
    pub peak_jerk: Option<f64>,
    /// RMS jerk over the window.
    #[serde(rename = "rms_jerk_m_s3")]
    pub rms_jerk: Option<f64>,
    /// Output torque at t_cmd minus its minimum before synchronisation, N·m.
    #[serde(rename = "torque_dip_Nm")]
    pub torque_dip: Option<f64>,
    /// Output torque's maximum after synchronisation minus its value at the
    /// window's end, N·m.
    #[serde(rename = "lockup_overshoot_Nm")]
    pub lockup_overshoot: Option<f64>,
    /// Every shift element of the model, model order.
    pub elements: Vec<ElementMetrics>,
}

/// The names of the shift-level metrics, in `fields()` order.
const SHIFT_FIELDS: [&str; 11] = [
    "command_time_s",
    "fill_delay_s",
    "torque_phase_s",
    "inertia_phase_s",
    "shift_time_s",
    "accel_min_m_s2",
    "accel_max_m_s2",
    "peak_jerk_m_s3",
    "rms_jerk_m_s3",
    "torque_dip_Nm",
    "lockup_overshoot_Nm",
];

/// The names of an element's metrics, in `fields()` order.
fn element_fields(name: &str) -> [String; 4] {
    [
        format!("energy_{name}_J"),
        format!("specific_energy_{name}_J_m2"),
        format!("peak_specific_power_{name}_W_m2"),
        format!("peak_temperature_{name}_K"),
    ]
}

impl ShiftMetrics {
    /// Every metric as (name with unit suffix, value; `None` where the run
    /// or model has no such quantity), in a fixed order for a given model:
    /// the shift-level metrics (`command_time_s`, …, `lockup_overshoot_Nm`),
    /// then per element in model order `energy_<EL>_J`,
    /// `specific_energy_<EL>_J_m2`, `peak_specific_power_<EL>_W_m2`,
    /// `peak_temperature_<EL>_K` — the names [`metric_names`] gives.
    pub fn fields(&self) -> Vec<(String, Option<f64>)> {
        let values = [
            Some(self.command_time_s),
            self.fill_delay_s,
            self.torque_phase_s,
            self.inertia_phase_s,
            self.shift_time_s,
            self.accel_min,
            self.accel_max,
            self.peak_jerk,
            self.rms_jerk,
            self.torque_dip,
            self.lockup_overshoot,
        ];
        let mut out: Vec<(String, Option<f64>)> = SHIFT_FIELDS
            .iter()
            .zip(values)
            .map(|(n, v)| (n.to_string(), v))
            .collect();
        for e in &self.elements {
            let values = [
                Some(e.energy_j),
                e.specific_energy_j_m2,
                e.peak_specific_power_w_m2,
                e.peak_temperature_k,
            ];
            out.extend(element_fields(&e.name).into_iter().zip(values));
        }
        out
    }
}

/// The names [`ShiftMetrics::fields`] gives for a model with these shift
/// elements (model order): a sweep's columns before any run.
pub fn metric_names(element_names: &[String]) -> Vec<String> {
    let mut names: Vec<String> = SHIFT_FIELDS.iter().map(|s| s.to_string()).collect();
    for e in element_names {
        names.extend(element_fields(e));
    }
    names
}

// ---------------------------------------------------------------------------
// Signal functions (pure, on sampled signals: `t` increasing, `y` of the
// same length).

/// y at time `at`, interpolated linearly between samples (held beyond the
/// ends).
pub fn interpolate(t: &[f64], y: &[f64], at: f64) -> f64 {
    let k = t.partition_point(|&ti| ti <= at);
    if k == 0 {
        return y[0];
    }
    if k >= t.len() {
        return y[t.len() - 1];
    }
    let (t0, t1) = (t[k - 1], t[k]);
    let s = if t1 > t0 { (at - t0) / (t1 - t0) } else { 1.0 };
    y[k - 1] + s * (y[k] - y[k - 1])
}

/// The samples of y within [t0, t1], with the values at t0 and t1
/// interpolated as the first and last points: (times, values).
pub fn window(t: &[f64], y: &[f64], t0: f64, t1: f64) -> (Vec<f64>, Vec<f64>) {
    let mut ts = vec![t0];
    let mut ys = vec![interpolate(t, y, t0)];
    let (a, b) = (
        t.partition_point(|&ti| ti <= t0),
        t.partition_point(|&ti| ti < t1),
    );
    for k in a..b {
        ts.push(t[k]);
        ys.push(y[k]);
    }
    if t1 > t0 {
        ts.push(t1);
        ys.push(interpolate(t, y, t1));
    }
    (ts, ys)
}

/// ∫ y dt by the trapezoid rule over the samples.
pub fn trapezoid(t: &[f64], y: &[f64]) -> f64 {
    t.windows(2)
        .zip(y.windows(2))
        .map(|(t, y)| 0.5 * (y[0] + y[1]) * (t[1] - t[0]))
        .sum()
}

/// The first time at or after sample `from` at which y reaches `level`,
/// coming from the side y is on at `from` (interpolated linearly between
/// the two samples around the crossing; `from`'s time if y is at the level
/// there), or `None` if it never does.
pub fn crossing(t: &[f64], y: &[f64], level: f64, from: usize) -> Option<f64> {
    let start = *y.get(from)?;
    if start == level {
        return Some(t[from]);
    }
    let above = start > level;
    for k in from + 1..y.len() {
        let reached = if above { y[k] <= level } else { y[k] >= level };
        if reached {
            let (y0, y1) = (y[k - 1], y[k]);
            let s = if y1 != y0 {
                (level - y0) / (y1 - y0)
            } else {
                1.0
            };
            return Some(t[k - 1] + s * (t[k] - t[k - 1]));
        }
    }
    None
}

/// The greatest |jerk| over [t0, t1] (jerk sampled at `t`, the ends
/// interpolated).
pub fn peak_jerk(t: &[f64], jerk: &[f64], t0: f64, t1: f64) -> f64 {
    let (_, j) = window(t, jerk, t0, t1);
    j.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// The RMS jerk over [t0, t1]: √(∫ jerk² dt / (t1 − t0)), the integral a
/// trapezoid over the samples; 0 for an empty window.
pub fn rms_jerk(t: &[f64], jerk: &[f64], t0: f64, t1: f64) -> f64 {
    if t1 <= t0 {
        return 0.0;
    }
    let (ts, j) = window(t, jerk, t0, t1);
    let sq: Vec<f64> = j.iter().map(|v| v * v).collect();
    (trapezoid(&ts, &sq) / (t1 - t0)).sqrt()
}

/// The energy a shift element dissipates over [t0, t1]: ∫ T·ω_slip dt, the
/// trapezoid over the samples of the product (J for N·m and rad/s).
pub fn dissipated_energy(t: &[f64], torque: &[f64], slip: &[f64], t0: f64, t1: f64) -> f64 {
    let p: Vec<f64> = torque.iter().zip(slip).map(|(a, b)| a * b).collect();
    let (ts, ps) = window(t, &p, t0, t1);
    trapezoid(&ts, &ps)
}

/// The time a command left the level it held before sample `k` (where it
/// crossed the off threshold), rising or falling towards `k`: the last
/// sample at that level, refined between it and the next sample by
/// extending the ramp's first two samples back to the level (exact for a
/// linear ramp from a profile corner).
fn departure(t: &[f64], c: &[f64], k: usize, rising: bool) -> f64 {
    let scale = c.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    let eps = 1e-9 * scale;
    // Back over the monotone run that ends at k.
    let mut j = k;
    while j > 0
        && if rising {
            c[j - 1] <= c[j] + eps
        } else {
            c[j - 1] >= c[j] - eps
        }
    {
        j -= 1;
    }
    let level = c[j];
    // The last sample still at that level.
    let mut d = j;
    while d < k && (c[d + 1] - level).abs() <= eps {
        d += 1;
    }
    let t_d = t[d];
    if d + 2 < c.len() && d + 1 < t.len() {
        let (t1, t2, c1, c2) = (t[d + 1], t[d + 2], c[d + 1], c[d + 2]);
        let slope = (c2 - c1) / (t2 - t1);
        if slope.abs() > 0.0 && slope.is_finite() {
            let back = t1 - (c1 - level) / slope;
            return back.clamp(t_d, t1);
        }
    }
    t_d
}

/// The first time in [t[from], …) at which a clamp force becomes positive:
/// `None` if it never does; t[from] if it is already; otherwise its rise
/// extended back to zero from its first two positive samples (clamped to
/// the interval before the first positive sample).
fn first_positive(t: &[f64], f: &[f64], from: usize, to: usize) -> Option<f64> {
    let k = (from..to.min(f.len())).find(|&k| f[k] > 0.0)?;
    if k == from {
        return Some(t[from]);
    }
    if k + 1 < f.len() && f[k + 1] > f[k] {
        let slope = (f[k + 1] - f[k]) / (t[k + 1] - t[k]);
        return Some((t[k] - f[k] / slope).clamp(t[k - 1], t[k]));
    }
    Some(t[k - 1] + (t[k] - t[k - 1]) * 0.5)
}

/// The first time in [t[from], t[to]) at which a torque is zero or has
/// changed sign (interpolated), `None` if it does not.
fn torque_free(t: &[f64], y: &[f64], from: usize, to: usize) -> Option<f64> {
    if y[from] == 0.0 {
        return Some(t[from]);
    }
    let to = to.min(y.len());
    let hit = crossing(&t[..to], &y[..to], 0.0, from)?;
    Some(hit)
}

/// The first time in [t[from], t[to]) at which a clamp force is zero
/// (sample resolution: when it stops dissipating).
fn first_zero(t: &[f64], f: &[f64], from: usize, to: usize) -> Option<f64> {
    (from..to.min(f.len())).find(|&k| f[k] <= 0.0).map(|k| t[k])
}

// ---------------------------------------------------------------------------
// Finding the shifts.

/// A shift found in the results: its command time, gears and elements.
#[derive(Clone, Debug)]
struct Found {
    t_cmd: f64,
    from: String,
    to: String,
    off: Vec<usize>,
    on: Vec<usize>,
}

/// The elements commanded on at sample k.
fn commanded_on(r: &Results, k: usize) -> Vec<usize> {
    r.layout
        .elements
        .iter()
        .enumerate()
        .filter(|(_, e)| r.data[e.command][k] > COMMAND_OFF_PA)
        .map(|(i, _)| i)
        .collect()
}

/// The gear with exactly these elements, or the elements joined by `+`.
fn gear_name(r: &Results, set: &[usize]) -> String {
    let mut set = set.to_vec();
    set.sort_unstable();
    r.layout
        .gears
        .iter()
        .find(|(_, els)| {
            let mut e = els.clone();
            e.sort_unstable();
            e == set
        })
        .map_or_else(
            || {
                set.iter()
                    .map(|&e| r.layout.elements[e].name.as_str())
                    .collect::<Vec<_>>()
                    .join("+")
            },
            |(n, _)| n.clone(),
        )
}

fn gear_elements(r: &Results, name: &str) -> Option<Vec<usize>> {
    r.layout
        .gears
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, e)| e.clone())
}

fn difference(a: &[usize], b: &[usize]) -> Vec<usize> {
    a.iter().filter(|e| !b.contains(e)).copied().collect()
}

/// The controller's shifts: one per `shift_start` event.
fn controller_shifts(r: &Results) -> Vec<Found> {
    let t = r.time();
    let mut out: Vec<Found> = Vec::new();
    let mut previous: Option<(String, Vec<usize>)> = None;
    for e in r.events_of("shift_start") {
        let (from, from_set) = previous.take().unwrap_or_else(|| {
            // The sample before the command: what the gearbox was in.
            let k = t.partition_point(|&ti| ti < e.t).saturating_sub(1);
            let set = commanded_on(r, k);
            (gear_name(r, &set), set)
        });
        let to_set = gear_elements(r, &e.subject).unwrap_or_default();
        out.push(Found {
            t_cmd: e.t,
            from,
            to: e.subject.clone(),
            off: difference(&from_set, &to_set),
            on: difference(&to_set, &from_set),
        });
        previous = Some((e.subject.clone(), to_set));
    }
    out
}

/// A command's change between off and on: (departure, crossing, element,
/// rising).
type Change = (f64, f64, usize, bool);

/// The shifts of a run without a controller, from the commanded pressures.
fn command_shifts(r: &Results) -> Vec<Found> {
    let t = r.time();
    let mut changes: Vec<Change> = Vec::new();
    for (i, e) in r.layout.elements.iter().enumerate() {
        let c = &r.data[e.command];
        for k in 1..c.len() {
            let (was, is) = (c[k - 1] > COMMAND_OFF_PA, c[k] > COMMAND_OFF_PA);
            if was != is {
                let rising = is;
                let cross = crossing(t, c, COMMAND_OFF_PA, k - 1).unwrap_or(t[k]);
                changes.push((departure(t, c, k, rising), cross, i, rising));
            }
        }
    }
    changes.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Changes whose runs [departure, crossing] overlap are one shift.
    let mut groups: Vec<Vec<Change>> = Vec::new();
    let mut end = f64::NEG_INFINITY;
    for ch in changes {
        match groups.last_mut() {
            Some(g) if ch.0 <= end => {
                g.push(ch);
                end = end.max(ch.1);
            }
            _ => {
                groups.push(vec![ch]);
                end = ch.1;
            }
        }
    }
    groups
        .into_iter()
        .map(|g| {
            let t_cmd = g.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
            let k = t.partition_point(|&ti| ti < t_cmd).saturating_sub(1);
            let from_set = commanded_on(r, k);
            let on: Vec<usize> = g.iter().filter(|c| c.3).map(|c| c.2).collect();
            let off: Vec<usize> = g.iter().filter(|c| !c.3).map(|c| c.2).collect();
            let mut to_set = difference(&from_set, &off);
            let new: Vec<usize> = difference(&on, &to_set);
            to_set.extend(new);
            Found {
                t_cmd,
                from: gear_name(r, &from_set),
                to: gear_name(r, &to_set),
                off,
                on,
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------
// The metrics.

/// The torque the gear sets and shift elements exert on the output member
/// (+T on an element's `to` member, −T on its `from` member), per sample;
/// `None` if nothing acts on it.
fn output_torque(r: &Results) -> Option<Vec<f64>> {
    let l = &r.layout;
    let on_output = |m: &(String, usize)| {
        if l.output_member.is_empty() {
            m.1 == l.output_speed
        } else {
            m.0 == l.output_member
        }
    };
    let mut terms: Vec<(usize, f64)> = Vec::new();
    for set in &l.gear_sets {
        for (k, m) in set.members.iter().enumerate() {
            if on_output(m) {
                terms.push((set.torques[k], 1.0));
            }
        }
    }
    for e in &l.elements {
        if on_output(&e.to) {
            terms.push((e.torque, 1.0));
        }
        if e.from.as_ref().is_some_and(on_output) {
            terms.push((e.torque, -1.0));
        }
    }
    if terms.is_empty() {
        return None;
    }
    Some(
        (0..r.len())
            .map(|k| terms.iter().map(|&(c, s)| s * r.data[c][k]).sum())
            .collect(),
    )
}

/// min and max of y over [t0, t1].
fn extremes(t: &[f64], y: &[f64], t0: f64, t1: f64) -> (f64, f64) {
    let (_, w) = window(t, y, t0, t1);
    w.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

/// The latest of the times, `None` if any is missing; `empty` if there are
/// none.
fn latest(times: impl Iterator<Item = Option<f64>>, empty: Option<f64>) -> Option<f64> {
    let mut any = false;
    let mut m = f64::NEG_INFINITY;
    for t in times {
        any = true;
        m = m.max(t?);
    }
    if any { Some(m) } else { empty }
}

/// The metrics of every shift of `results`, in time order (see the module
/// docs for the definitions).
pub fn shift_metrics(results: &Results, options: &MetricOptions) -> Vec<ShiftMetrics> {
    let r = results;
    if r.len() < 2 {
        return Vec::new();
    }
    let found = if r.events_of("shift_start").next().is_some() {
        controller_shifts(r)
    } else {
        command_shifts(r)
    };
    let t = r.time();
    let t_last = t[t.len() - 1];
    let torque_out = output_torque(r);
    let l = &r.layout;
    let threshold = options.sync_threshold_rpm * RPM;
    let motion = if l.vehicle_velocity.is_some() {
        "vehicle"
    } else {
        "output"
    };
    let mut out = Vec::with_capacity(found.len());
    for (i, s) in found.iter().enumerate() {
        let t_limit = found.get(i + 1).map_or(t_last, |n| n.t_cmd.min(t_last));
        let k_cmd = t.partition_point(|&ti| ti < s.t_cmd).min(t.len() - 1);
        let k_limit = t.partition_point(|&ti| ti <= t_limit);
        let t_cmd = s.t_cmd;
        let t_fill = latest(
            s.on.iter()
                .map(|&e| first_positive(t, &r.data[l.elements[e].clamp_force], k_cmd, k_limit)),
            None,
        );
        let fill_delay = if s.on.is_empty() {
            None
        } else {
            t_fill.map(|tf| tf - t_cmd)
        };
        let t_fill_chain = if s.on.is_empty() { Some(t_cmd) } else { t_fill };
        let t_free = latest(
            s.off
                .iter()
                .map(|&e| torque_free(t, &r.data[l.elements[e].torque], k_cmd, k_limit)),
            t_fill_chain,
        );
        let t_open = latest(
            s.off
                .iter()
                .map(|&e| first_zero(t, &r.data[l.elements[e].clamp_force], k_cmd, k_limit)),
            Some(t_cmd),
        );
        let ratio = l.gear_ratios.iter().find(|g| g.0 == s.to).map(|g| g.1);
        let t_sync = ratio.and_then(|ratio| {
            let w_in = &r.data[l.input_speed];
            let w_out = &r.data[l.output_speed];
            if k_cmd >= k_limit {
                return None;
            }
            let d0 = w_in[k_cmd] - ratio * w_out[k_cmd];
            let side = if d0 < 0.0 { -1.0 } else { 1.0 };
            let d: Vec<f64> = (0..k_limit)
                .map(|k| side * (w_in[k] - ratio * w_out[k]))
                .collect();
            if d[k_cmd] <= threshold {
                return Some(t[k_cmd].max(t_cmd));
            }
            crossing(&t[..k_limit], &d, threshold, k_cmd).map(|ts| ts.max(t_cmd))
        });
        let shift_time = t_sync.map(|ts| ts - t_cmd);
        let (torque_phase, inertia_phase) = match (t_fill_chain, t_free, t_sync) {
            (Some(tf), Some(tz), Some(ts)) => {
                let tf = tf.min(ts);
                let tz = tz.clamp(tf, ts);
                (Some(tz - tf), Some(ts - tz))
            }
            (Some(tf), Some(tz), None) => (Some((tz - tf).max(0.0)), None),
            _ => (None, None),
        };
        let t_end = match t_sync {
            Some(ts) => (ts.max(t_open.unwrap_or(ts)) + POST_SYNC_S).min(t_limit),
            None => t_limit,
        };
        let (accel_min, accel_max) = match l.acceleration {
            Some(c) => {
                let (lo, hi) = extremes(t, &r.data[c], t_cmd, t_end);
                (Some(lo), Some(hi))
            }
            None => (None, None),
        };
        let (peak, rms) = match l.jerk {
            Some(c) => (
                Some(peak_jerk(t, &r.data[c], t_cmd, t_end)),
                Some(rms_jerk(t, &r.data[c], t_cmd, t_end)),
            ),
            None => (None, None),
        };
        let (torque_dip, lockup_overshoot) = match &torque_out {
            Some(tq) => {
                let before = interpolate(t, tq, t_cmd);
                let (lo, _) = extremes(t, tq, t_cmd, t_sync.unwrap_or(t_end));
                let overshoot = t_sync.map(|ts| {
                    let (_, hi) = extremes(t, tq, ts, t_end.max(ts));
                    hi - interpolate(t, tq, t_end)
                });
                (Some(before - lo), overshoot)
            }
            None => (None, None),
        };
        let elements = l
            .elements
            .iter()
            .map(|e| {
                let (torque, slip) = (&r.data[e.torque], &r.data[e.slip]);
                let energy = dissipated_energy(t, torque, slip, t_cmd, t_end);
                let area = options.friction_area_m2.get(&e.name).copied();
                let power: Vec<f64> = torque.iter().zip(slip).map(|(a, b)| a * b).collect();
                let (_, pw) = window(t, &power, t_cmd, t_end);
                let peak_power = pw.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                ElementMetrics {
                    name: e.name.clone(),
                    energy_j: energy,
                    specific_energy_j_m2: area.map(|a| energy / a),
                    peak_specific_power_w_m2: area.map(|a| peak_power / a),
                    peak_temperature_k: e.temperature.map(|c| {
                        let (_, tw) = window(t, &r.data[c], t_cmd, t_end);
                        tw.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v)) + CELSIUS_TO_KELVIN
                    }),
                }
            })
            .collect();
        let names = |v: &[usize]| -> Vec<String> {
            v.iter().map(|&e| l.elements[e].name.clone()).collect()
        };
        out.push(ShiftMetrics {
            from: s.from.clone(),
            to: s.to.clone(),
            off_going: names(&s.off),
            on_coming: names(&s.on),
            motion: motion.to_string(),
            window_s: [t_cmd, t_end],
            command_time_s: t_cmd,
            fill_delay_s: fill_delay,
            torque_phase_s: torque_phase,
            inertia_phase_s: inertia_phase,
            shift_time_s: shift_time,
            accel_min,
            accel_max,
            peak_jerk: peak,
            rms_jerk: rms,
            torque_dip,
            lockup_overshoot,
            elements,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(t0: f64, t1: f64, h: f64) -> Vec<f64> {
        let n = ((t1 - t0) / h).round() as usize;
        (0..=n).map(|k| t0 + k as f64 * h).collect()
    }

    #[test]
    fn a_linear_fall_of_the_acceleration_has_its_closed_form_jerk() {
        // a falls linearly 2.0 → 1.0 m/s² over [0.2, 0.3] s; the window is
        // [0.0, 0.5] s: jerk −10 m/s³ for 0.1 s, zero elsewhere (the right
        // derivative at the corners, as the simulator records it).
        let t = grid(0.0, 0.6, 1e-3);
        let jerk: Vec<f64> = t
            .iter()
            .map(|&t| {
                if (0.2 - 1e-9..0.3 - 1e-9).contains(&t) {
                    -10.0
                } else {
                    0.0
                }
            })
            .collect();
        assert!((peak_jerk(&t, &jerk, 0.0, 0.5) - 10.0).abs() < 1e-12);
        let rms = rms_jerk(&t, &jerk, 0.0, 0.5);
        assert!((rms - 20f64.sqrt()).abs() < 1e-9, "{rms}");
        // The window's length is the divisor: over [0, 0.4] s the mean of
        // jerk² is 100·0.1/0.4 = 25, RMS 5 m/s³.
        let rms = rms_jerk(&t, &jerk, 0.0, 0.4);
        assert!((rms - 5.0).abs() < 1e-9, "{rms}");
    }

    #[test]
    fn constant_torque_on_a_linearly_falling_slip_dissipates_its_triangle() {
        // 300 N·m, slip 150 → 0 rad/s in 0.4 s: ½·300·150·0.4 = 9000 J.
        let t = grid(0.0, 0.5, 1e-3);
        let torque = vec![300.0; t.len()];
        let slip: Vec<f64> = t
            .iter()
            .map(|&t| (150.0 * (1.0 - t / 0.4)).max(0.0))
            .collect();
        let e = dissipated_energy(&t, &torque, &slip, 0.0, 0.5);
        assert!((e - 9000.0).abs() < 1e-6, "{e}");
        // A window that starts between samples is interpolated there: the
        // rest of the triangle after t0 is ½·300·ω(t0)·(0.4 − t0).
        let t0 = 0.1005;
        let rest = 0.5 * 300.0 * 150.0 * (0.4 - t0) / 0.4 * (0.4 - t0);
        let e = dissipated_energy(&t, &torque, &slip, t0, 0.5);
        assert!((e - rest).abs() < 1e-6, "{e} vs {rest}");
    }

    #[test]
    fn crossings_are_interpolated_between_samples() {
        let t = grid(0.0, 1.0, 0.1);
        let y: Vec<f64> = t.iter().map(|&t| 5.0 - 10.0 * t).collect();
        let c = crossing(&t, &y, 1.0, 0).unwrap();
        assert!((c - 0.4).abs() < 1e-12, "{c}");
        let c = crossing(&t, &y, -2.5, 3).unwrap();
        assert!((c - 0.75).abs() < 1e-12, "{c}");
        assert_eq!(crossing(&t, &y, 9.0, 0), None);
        assert_eq!(crossing(&t, &y, 5.0, 0), Some(0.0));
    }

    #[test]
    fn a_ramp_departs_at_its_corner_between_samples() {
        // 0 until 0.95 s, then 40 bar/s: sampled every 4 ms (0.95 is not a
        // sample time).
        let t = grid(0.0, 1.2, 4e-3);
        let c: Vec<f64> = t.iter().map(|&t| (t - 0.95).max(0.0) * 4e6).collect();
        let k = c.iter().position(|&v| v > COMMAND_OFF_PA).unwrap();
        let d = departure(&t, &c, k, true);
        assert!((d - 0.95).abs() < 1e-9, "{d}");
        // Falling from a plateau: 20 bar until 0.9 s, then −140 bar/s, a
        // hold at 6 bar, then down to 0.
        let c: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 0.9 {
                    2e6
                } else if t < 1.0 {
                    2e6 - (t - 0.9) * 1.4e7
                } else if t < 1.05 {
                    6e5
                } else {
                    (6e5 - (t - 1.05) * 6e6).max(0.0)
                }
            })
            .collect();
        let k = c.iter().position(|&v| v <= COMMAND_OFF_PA).unwrap();
        let d = departure(&t, &c, k, false);
        assert!((d - 0.9).abs() < 1e-9, "{d}");
    }

    #[test]
    fn names_are_the_fields_in_order() {
        let els = vec!["A".to_string(), "B2".to_string()];
        let names = metric_names(&els);
        assert_eq!(names.len(), 11 + 8);
        assert_eq!(names[0], "command_time_s");
        assert_eq!(names[7], "peak_jerk_m_s3");
        assert_eq!(names[11], "energy_A_J");
        assert_eq!(names[18], "peak_temperature_B2_K");
        let m = ShiftMetrics {
            from: "1".into(),
            to: "2".into(),
            off_going: vec!["A".into()],
            on_coming: vec!["B2".into()],
            motion: "output".into(),
            window_s: [0.0, 1.0],
            command_time_s: 0.5,
            fill_delay_s: None,
            torque_phase_s: None,
            inertia_phase_s: None,
            shift_time_s: None,
            accel_min: None,
            accel_max: None,
            peak_jerk: None,
            rms_jerk: None,
            torque_dip: None,
            lockup_overshoot: None,
            elements: els
                .iter()
                .map(|n| ElementMetrics {
                    name: n.clone(),
                    energy_j: 1.0,
                    specific_energy_j_m2: None,
                    peak_specific_power_w_m2: None,
                    peak_temperature_k: None,
                })
                .collect(),
        };
        let fields: Vec<String> = m.fields().into_iter().map(|f| f.0).collect();
        assert_eq!(fields, names);
        assert_eq!(m.fields()[0].1, Some(0.5));
        assert_eq!(m.fields()[11].1, Some(1.0));
    }
}
