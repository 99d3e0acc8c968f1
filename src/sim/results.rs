//! What a simulation run produces: samples of every state, input and named
//! output at a fixed interval (dense output, not step points), the events,
//! and the integrator's statistics.

use serde::Serialize;
use std::io::Write;

/// A sampled quantity.
#[derive(Clone, Debug, Serialize)]
pub struct Column {
    /// Name (`t`, `omega_in`, `T_FC1`, `P_a2`, `v_vehicle`, `rpm_in`, …).
    pub name: String,
    /// Unit (SI, or `rpm`, `bar`, `km/h` for the derived display columns).
    pub unit: String,
}

/// Something that happened at a time.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Event {
    /// Time, s.
    pub t: f64,
    /// `lock`, `unlock`, `shift_start`, `shift_end`, `gear`, `0-100 km/h`.
    pub kind: String,
    /// The shift element or gear it concerns, if any.
    pub subject: String,
    /// A sentence for people.
    pub detail: String,
}

/// Integrator statistics of the run.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct RunStats {
    /// Steps attempted.
    pub steps: usize,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub f_evals: usize,
    /// Jacobian evaluations.
    pub jac_evals: usize,
    /// LU decompositions.
    pub lu_decomps: usize,
    /// LU decompositions the sparse plan handed to the dense pivoted LU (a
    /// static pivot failed its threshold check).
    pub sparse_fallbacks: usize,
    /// Wall time of the integration, s.
    pub wall_time_s: f64,
}

/// A finished run.
#[derive(Clone, Debug, Serialize)]
pub struct Results {
    /// Scenario name.
    pub scenario: String,
    /// Model name.
    pub model: String,
    /// Columns, `t` first.
    pub columns: Vec<Column>,
    /// Column-major samples: `data[c][k]` is column c at sample k.
    #[serde(skip)]
    pub data: Vec<Vec<f64>>,
    /// Events in time order.
    pub events: Vec<Event>,
    /// Integrator statistics.
    pub stats: RunStats,
    /// Which columns hold which quantity of the model (for plots, power
    /// flow and metrics, which must not rebuild column names).
    #[serde(skip)]
    pub layout: Layout,
}

/// The columns of one shift element.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ElementColumns {
    /// The element's name.
    pub name: String,
    /// Whether it is a brake (slip 0 − ω: μ and torque are negative while
    /// the member turns forward).
    pub brake: bool,
    /// The member on its `from` side and that member's speed column
    /// (`None` for a brake: the housing).
    pub from: Option<(String, usize)>,
    /// The member on its `to` side and that member's speed column.
    pub to: (String, usize),
    /// Commanded pressure (input), Pa.
    pub command: usize,
    /// Booster pressure (state), Pa.
    pub pressure: usize,
    /// Clamp (normal) force on the plates, N: zero until the piston has
    /// overcome its return spring (the end of the fill).
    pub clamp_force: usize,
    /// Slip speed, rad/s.
    pub slip: usize,
    /// Friction coefficient.
    pub friction_coefficient: usize,
    /// Friction torque, N·m.
    pub torque: usize,
    /// Dissipated power, W.
    pub power: usize,
}

/// The columns of one gear set.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GearSetColumns {
    /// The set's name.
    pub name: String,
    /// Power delivered to the sun, carrier and ring members, W.
    pub powers: [usize; 3],
    /// Torque on the sun, carrier and ring members, N·m.
    pub torques: [usize; 3],
    /// The members on the sun, carrier and ring, with their speed columns.
    pub members: [(String, usize); 3],
}

/// Column indices of the quantities every figure and analysis reads, built
/// by the simulator from the model's description.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Layout {
    /// Speed of the input member, rad/s.
    pub input_speed: usize,
    /// Name of the input member.
    pub input_member: String,
    /// Speed of the (first) output member, rad/s.
    pub output_speed: usize,
    /// Name of the output member.
    pub output_member: String,
    /// Speed of every member (`(name, column)`), in member order.
    pub member_speeds: Vec<(String, usize)>,
    /// Vehicle velocity, m/s, if the load side is a vehicle.
    pub vehicle_velocity: Option<usize>,
    /// The gear the controller is in (number; R = −1).
    pub gear: usize,
    /// Engine torque, N·m, if the model has an engine.
    pub engine_torque: Option<usize>,
    /// The acceleration of what the gearbox drives, from the model's own
    /// derivative ẋ at each sample: the vehicle's `a_vehicle`, m/s², or
    /// without a vehicle the output member's `alpha_out`, rad/s². `None` in
    /// results not made by the simulator.
    pub acceleration: Option<usize>,
    /// Its jerk, d(ẋ_v)/dt = Σ_j J_vj·ẋ_j + ∂f_v/∂t from the model's analytic
    /// Jacobian and input rates (not a difference of samples): the
    /// vehicle's `jerk_vehicle`, m/s³, or the output member's `jerk_out`,
    /// rad/s³.
    pub jerk: Option<usize>,
    /// Shift elements, in model order.
    pub elements: Vec<ElementColumns>,
    /// Gear sets, in model order.
    pub gear_sets: Vec<GearSetColumns>,
    /// Kinematic input/output speed ratio of every gear of the shift matrix
    /// that has one (`(gear name, ratio)`, table order).
    pub gear_ratios: Vec<(String, f64)>,
    /// Every gear of the shift matrix with its elements (indices into
    /// [`Layout::elements`]), table order: which gear a set of engaged
    /// elements is, for the shift metrics.
    pub gears: Vec<(String, Vec<usize>)>,
}

impl Results {
    /// The samples of the column called `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .position(|c| c.name == name)
            .map(|i| self.data[i].as_slice())
    }

    /// Sample times.
    pub fn time(&self) -> &[f64] {
        &self.data[0]
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of the last sample at or before t.
    pub fn index_at(&self, t: f64) -> usize {
        self.time().partition_point(|&ti| ti <= t).saturating_sub(1)
    }

    /// Writes all samples as CSV: a header row `t,omega_in,…`, one row per
    /// sample.
    pub fn write_csv<W: Write>(&self, out: W) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(self.columns.iter().map(|c| c.name.as_str()))?;
        // Shortest round-tripping decimals (ryu), written straight into the
        // CSV writer: formatting through `Display` and a String per field
        // was most of the time of a long run's `orrery simulate`.
        let mut buf = ryu::Buffer::new();
        for k in 0..self.len() {
            for col in &self.data {
                w.write_field(buf.format(col[k]))?;
            }
            w.write_record(None::<&[u8]>)?;
        }
        w.flush()?;
        Ok(())
    }

    /// Events of one kind.
    pub fn events_of(&self, kind: &str) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |e| e.kind == kind)
    }
}
