//! What a simulation run produces: samples of every state, input and named
//! output at a fixed interval (dense output, not step points), the events,
//! and the integrator's statistics.

use serde::Serialize;
use std::io::{self, Write};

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
    /// Plate-pack temperature, °C, for an element with a thermal model.
    pub temperature: Option<usize>,
}

/// The columns of one freewheel.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FreewheelColumns {
    /// The freewheel's name.
    pub name: String,
    /// The member on its `from` side and that member's speed column (`None`:
    /// the housing).
    pub from: Option<(String, usize)>,
    /// The member on its `to` side and that member's speed column.
    pub to: (String, usize),
    /// +1: it blocks backward rotation of `to` relative to `from`; −1: forward.
    pub lock: f64,
    /// Slip in its locking frame, lock·(ω_from − ω_to), rad/s (negative
    /// while it overruns).
    pub slip: usize,
    /// Torque in its locking frame, N·m (lock·T acts on `to`).
    pub torque: usize,
}

/// The columns of one torque converter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConverterColumns {
    /// The converter's name.
    pub name: String,
    /// The pump's member and its speed column.
    pub pump: (String, usize),
    /// The turbine's member and its speed column.
    pub turbine: (String, usize),
    /// Torque the pump absorbs, N·m (−T on the pump).
    pub pump_torque: usize,
    /// Torque the turbine delivers, N·m (+T on the turbine).
    pub turbine_torque: usize,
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
    /// Freewheels, in model order.
    pub freewheels: Vec<FreewheelColumns>,
    /// Torque converters, in model order.
    pub converters: Vec<ConverterColumns>,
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
    /// sample (through [`CsvRows`], the writer `orrery simulate` streams its
    /// rows into while the run goes on, so both write the same bytes).
    pub fn write_csv<W: Write>(&self, out: W) -> Result<(), csv::Error> {
        let mut w = CsvRows::new(out, &self.columns)?;
        let mut row = vec![0.0; self.data.len()];
        for k in 0..self.len() {
            for (v, col) in row.iter_mut().zip(&self.data) {
                *v = col[k];
            }
            w.row(&row)?;
        }
        w.finish()?;
        Ok(())
    }

    /// Events of one kind.
    pub fn events_of(&self, kind: &str) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(move |e| e.kind == kind)
    }
}

/// Writes samples as CSV rows as they come: the header through the `csv`
/// crate (a column name may need quoting), then each row's numbers as their
/// shortest round-tripping decimals (`ryu`), comma-separated, `\n`-ended —
/// the bytes `csv::Writer` writes for them, as a `ryu` number never
/// contains a delimiter, quote or line break, so it is never quoted
/// (checked against `csv::Writer` in the tests below).
///
/// Formatting a long run's 1.4 M numbers was most of `orrery simulate`'s
/// time after the integration; a number that repeats the previous row's in
/// its column (constant inputs, the gear, a locked element's zero slip:
/// about a fifth of them in the full-throttle run) is copied instead of
/// formatted again, and every row is assembled in one reused buffer.
pub struct CsvRows<W: Write> {
    out: W,
    /// Bytes written so far (header included).
    written: u64,
    /// The row being assembled: a [`Slot`]'s width of room per column.
    line: Vec<u8>,
    ryu: ryu::Buffer,
    /// Per column: its previous number and that number's text.
    last: Vec<Slot>,
}

/// Room for a number's text (at most 24 bytes, the size of `ryu::Buffer`)
/// and the comma after it, rounded up so that a slot is copied into the
/// row as one fixed-size block.
const SLOT: usize = 32;

/// A column's previous number (its bits) and that number's text followed
/// by a comma; `len` 0 until the column has had a number.
#[derive(Clone, Copy)]
struct Slot {
    bits: u64,
    len: usize,
    text: [u8; SLOT],
}

impl<W: Write> CsvRows<W> {
    /// Writes the header row of `columns` to `out`.
    pub fn new(mut out: W, columns: &[Column]) -> io::Result<CsvRows<W>> {
        let mut header = csv::Writer::from_writer(Vec::new());
        header
            .write_record(columns.iter().map(|c| c.name.as_str()))
            .map_err(io::Error::other)?;
        let header = header.into_inner().map_err(|e| e.into_error())?;
        out.write_all(&header)?;
        let empty = Slot {
            bits: 0,
            len: 0,
            text: [0; SLOT],
        };
        Ok(CsvRows {
            out,
            written: header.len() as u64,
            line: vec![0; columns.len() * SLOT + 1],
            ryu: ryu::Buffer::new(),
            last: vec![empty; columns.len()],
        })
    }

    /// Writes one row: a number per column, in column order.
    pub fn row(&mut self, values: &[f64]) -> io::Result<()> {
        debug_assert_eq!(values.len(), self.last.len(), "one number per column");
        let mut end = 0;
        for (&v, slot) in values.iter().zip(&mut self.last) {
            if v.to_bits() != slot.bits || slot.len == 0 {
                let text = self.ryu.format(v).as_bytes();
                slot.bits = v.to_bits();
                slot.len = text.len() + 1;
                slot.text[..text.len()].copy_from_slice(text);
                slot.text[text.len()] = b',';
            }
            self.line[end..end + SLOT].copy_from_slice(&slot.text);
            end += slot.len;
        }
        // The last comma ends the line instead (every run has the column
        // `t`; a row of no columns would be an empty line).
        let end = if end == 0 {
            self.line[0] = b'\n';
            1
        } else {
            self.line[end - 1] = b'\n';
            end
        };
        self.out.write_all(&self.line[..end])?;
        self.written += end as u64;
        Ok(())
    }

    /// Bytes written to the output so far.
    pub fn bytes_written(&self) -> u64 {
        self.written
    }

    /// The output, to flush or sync it between rows.
    pub fn get_mut(&mut self) -> &mut W {
        &mut self.out
    }

    /// Flushes the output and returns it.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns(names: &[&str]) -> Vec<Column> {
        names
            .iter()
            .map(|n| Column {
                name: n.to_string(),
                unit: String::new(),
            })
            .collect()
    }

    /// What `csv::Writer` writes for these rows, every number formatted by
    /// `ryu` into a field of its own (how results.csv was written before
    /// [`CsvRows`]).
    fn by_csv_writer(names: &[&str], rows: &[Vec<f64>]) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(names).unwrap();
        for row in rows {
            w.write_record(
                row.iter()
                    .map(|v| ryu::Buffer::new().format(*v).to_string()),
            )
            .unwrap();
        }
        w.into_inner().unwrap()
    }

    #[test]
    fn rows_are_the_bytes_of_the_csv_writer() {
        // Names that must be quoted, and numbers of every shape ryu has:
        // zero and −0, integers, exponents both ways, subnormals, extremes,
        // NaN and ±∞; repeated numbers (the cache) and a repeat that differs
        // only in sign or NaN-ness.
        let names = ["t", "a,b", "say \"hi\"", "line\nbreak", "x"];
        let specials = [
            0.0,
            -0.0,
            1.0,
            -3.0,
            0.1,
            1e-7,
            123456789012345680.0,
            1e16,
            1.5e300,
            -2.5e-300,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            std::f64::consts::PI,
        ];
        let mut rows = Vec::new();
        for (k, &s) in specials.iter().enumerate() {
            rows.push(vec![k as f64 * 0.01, s, 1.0, -s, s * 3.0]);
            rows.push(vec![k as f64 * 0.01 + 0.005, s, 1.0, s, -s]);
        }
        let mut w = CsvRows::new(Vec::new(), &columns(&names)).unwrap();
        for row in &rows {
            w.row(row).unwrap();
        }
        assert_eq!(w.bytes_written(), by_csv_writer(&names, &rows).len() as u64);
        let ours = w.finish().unwrap();
        assert_eq!(
            String::from_utf8(ours).unwrap(),
            String::from_utf8(by_csv_writer(&names, &rows)).unwrap()
        );
    }

    #[test]
    fn results_write_the_same_bytes() {
        let names = ["t", "v"];
        let r = Results {
            scenario: "s".into(),
            model: "m".into(),
            columns: columns(&names),
            data: vec![vec![0.0, 0.5, 1.0], vec![2.0, 2.0, -0.0]],
            events: Vec::new(),
            stats: RunStats::default(),
            layout: Layout::default(),
        };
        let mut out = Vec::new();
        r.write_csv(&mut out).unwrap();
        assert_eq!(out, b"t,v\n0.0,2.0\n0.5,2.0\n1.0,-0.0\n");
        let rows = vec![vec![0.0, 2.0], vec![0.5, 2.0], vec![1.0, -0.0]];
        assert_eq!(out, by_csv_writer(&names, &rows));
    }
}
