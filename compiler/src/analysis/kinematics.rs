//! Kinematics of a gear: degrees of freedom, member speeds, the ratio, and
//! which engaged elements are idle.
//!
//! For the kinematic analysis every gear set is rigid: its speed discrepancy
//! of eq. (1) vanishes, Δω = n·(ω_a, ω_b, ω_c) = 0 with n from
//! [`GearSetData::discrepancy_coefficients`](crate::topology::GearSetData::discrepancy_coefficients),
//! and every engaged clutch `from X to Y` sticks, ω_X − ω_Y = 0 (a brake on Y:
//! −ω_Y = 0). These rows form the constraint matrix A over the member speeds
//! (the unknowns of system (2)); a gear has members − rank(A) degrees of
//! freedom, and with one degree of freedom the null space of A, scaled to
//! ω_in = 1, gives every member's speed.

use super::linalg;
use crate::diagnostic::Diagnostic;
use crate::elements::ROW_ORDER;
pub use crate::elements::member::fixed_members;
use crate::topology::{Element, Topology};
use nalgebra::{DMatrix, DVector};

/// Kinematics of one combination of engaged shift elements.
#[derive(Clone, Debug, PartialEq)]
pub struct GearKinematics {
    /// Degrees of freedom: members − rank of the constraint matrix.
    pub dof: usize,
    /// Speed of every member (indexed like [`Topology::members`]) with
    /// ω_in = 1, when `dof == 1` and the input is not held at rest.
    pub speeds: Option<Vec<f64>>,
    /// ω_in / ω_out for the first output, when `speeds` exist and the output
    /// turns.
    pub ratio: Option<f64>,
    /// Engaged shift elements (indices into [`Topology::shift_elements`]) that
    /// carry no torque: releasing them does not free the input/output motion —
    /// they fix only internal members that no path to the output loads (2nd
    /// and 6th gear of the nine-speed), or they repeat a constraint the others
    /// already impose. Chosen greedily in the order given, so of two elements
    /// that duplicate each other only the first is idle.
    pub idle: Vec<usize>,
}

/// The engaged elements that exist, each once, in the order given.
pub(crate) fn sanitize(topo: &Topology, engaged: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(engaged.len());
    for &e in engaged {
        if e < topo.shift_elements.len() && !out.contains(&e) {
            out.push(e);
        }
    }
    out
}

/// Constraint rows: every gear set, then the given shift elements, then every
/// fixed member (ground in every gear), then every torque converter — for
/// the rigid analyses a 1:1 coupling of pump and turbine in every gear (its
/// steady state as SR → 1, or locked up), so ratios and statics are the
/// gearbox's. Each kind answers for its own rows (`Kind::rows`, asked in
/// [`ROW_ORDER`]); [`labelled_rows`] keeps the element of each.
pub fn constraint_rows(topo: &Topology, elements: &[usize]) -> Vec<Vec<f64>> {
    labelled_rows(topo, elements)
        .into_iter()
        .map(|(_, row)| row)
        .collect()
}

/// [`constraint_rows`] with the element each row belongs to.
pub fn labelled_rows(topo: &Topology, elements: &[usize]) -> Vec<(Element, Vec<f64>)> {
    (ROW_ORDER.into_iter())
        .flat_map(|kind| kind.rows(topo, elements))
        .collect()
}

/// The member indices whose motion defines "the ratio": input and outputs.
fn terminals(topo: &Topology) -> Vec<usize> {
    let n = topo.members.len();
    std::iter::once(topo.input)
        .chain(topo.outputs.iter().copied())
        .filter(|&m| m < n)
        .collect()
}

/// Dimension of the motions the input and outputs can make with `elements`
/// engaged: rank of the null space of A restricted to the terminal members.
fn terminal_freedom(topo: &Topology, elements: &[usize]) -> Option<usize> {
    let n = topo.members.len();
    let a = linalg::matrix_from_rows(&constraint_rows(topo, elements), n);
    let basis = linalg::null_space(&a)?;
    let terminals = terminals(topo);
    let restricted = DMatrix::from_fn(terminals.len(), basis.len(), |i, j| basis[j][terminals[i]]);
    linalg::rank_abs(&restricted)
}

/// Greedy choice of idle elements: an element is idle if, with the elements
/// kept so far minus it, the input/output motion is as constrained as with
/// all of them.
fn idle_elements(topo: &Topology, engaged: &[usize]) -> Vec<usize> {
    let Some(reference) = terminal_freedom(topo, engaged) else {
        return Vec::new();
    };
    let mut kept = engaged.to_vec();
    let mut idle = Vec::new();
    for &e in engaged {
        let without: Vec<usize> = kept.iter().copied().filter(|&x| x != e).collect();
        if terminal_freedom(topo, &without) == Some(reference) {
            kept = without;
            idle.push(e);
        }
    }
    idle
}

/// Degrees of freedom, member speeds (ω_in = 1) and the ratio ω_in/ω_out of
/// the transmission with the shift elements `engaged` (indices into
/// [`Topology::shift_elements`]; unknown indices and repeats are ignored).
///
/// dof = members − rank(A), the rank from an SVD with a relative tolerance.
pub fn kinematics(topo: &Topology, engaged: &[usize]) -> GearKinematics {
    let engaged = sanitize(topo, engaged);
    let n = topo.members.len();
    let a = linalg::matrix_from_rows(&constraint_rows(topo, &engaged), n);
    let rank = linalg::rank(&a).unwrap_or(n);
    let dof = n - rank.min(n);
    let idle = idle_elements(topo, &engaged);
    let mut kin = GearKinematics {
        dof,
        speeds: None,
        ratio: None,
        idle,
    };
    if dof != 1 {
        return kin;
    }
    let Some(v) = linalg::null_space(&a).and_then(|ns| ns.into_iter().next()) else {
        return kin;
    };
    let Some(&v_in) = v.as_slice().get(topo.input) else {
        return kin;
    };
    if v_in.abs() <= linalg::BASIS_TOL {
        return kin;
    }
    let mut speeds: DVector<f64> = v / v_in;
    // The null space leaves rounding on a held member; it is ground exactly.
    for m in fixed_members(topo) {
        speeds[m] = 0.0;
    }
    kin.ratio = topo
        .outputs
        .first()
        .and_then(|&out| speeds.as_slice().get(out).copied())
        .filter(|w| w.abs() * v_in.abs() > linalg::BASIS_TOL)
        .map(|w| 1.0 / w);
    kin.speeds = Some(speeds.as_slice().to_vec());
    kin
}

/// One row of a ratio table.
#[derive(Clone, Debug, PartialEq)]
pub struct GearRatio {
    /// Gear name from the shift matrix, or the element list (`FC1 FC2 FC4`)
    /// for a combination that is not in it.
    pub name: String,
    /// Names of the engaged shift elements.
    pub elements: Vec<String>,
    /// ω_in / ω_out, if defined (see [`GearKinematics::ratio`]).
    pub ratio: Option<f64>,
    /// Degrees of freedom.
    pub dof: usize,
    /// Names of the idle engaged elements (see [`GearKinematics::idle`]).
    pub idle: Vec<String>,
}

/// Largest number of element combinations [`ratio_table`] examines.
pub const MAX_COMBINATIONS: usize = 100_000;

fn element_names(topo: &Topology, elements: &[usize]) -> Vec<String> {
    elements
        .iter()
        .filter_map(|&e| topo.shift_elements.get(e))
        .map(|s| s.name.clone())
        .collect()
}

fn gear_ratio(topo: &Topology, name: String, elements: &[usize]) -> GearRatio {
    let elements = sanitize(topo, elements);
    let kin = kinematics(topo, &elements);
    GearRatio {
        name,
        elements: element_names(topo, &elements),
        ratio: kin.ratio,
        dof: kin.dof,
        idle: element_names(topo, &kin.idle),
    }
}

/// The next k-combination of 0..n after `c` in lexicographic order.
fn next_combination(c: &mut [usize], n: usize) -> bool {
    let k = c.len();
    for i in (0..k).rev() {
        if c[i] < n - k + i {
            c[i] += 1;
            for j in i + 1..k {
                c[j] = c[j - 1] + 1;
            }
            return true;
        }
    }
    false
}

/// The ratio table.
///
/// Without `all_combinations`: the gears of the shift matrix, in order.
///
/// With `all_combinations`: every combination of members − rank(gear-set
/// constraints) − 1 shift elements (the number that can leave exactly one
/// degree of freedom without a redundant element) that does leave one degree
/// of freedom, named by its element list, sorted by ratio (ascending; those
/// without a ratio — output or input held — last). The number of such
/// combinations is the length of the result; at most [`MAX_COMBINATIONS`]
/// combinations are examined.
pub fn ratio_table(topo: &Topology, all_combinations: bool) -> Vec<GearRatio> {
    if !all_combinations {
        return topo
            .gears
            .iter()
            .map(|g| gear_ratio(topo, g.name.clone(), &g.elements))
            .collect();
    }
    let n = topo.members.len();
    let sets = linalg::matrix_from_rows(&constraint_rows(topo, &[]), n);
    let Some(set_rank) = linalg::rank(&sets) else {
        return Vec::new();
    };
    // The elements a gear can name (converters are last and in every gear).
    let elements = topo.shift_elements.len() - topo.converters().count();
    let Some(k) = n.checked_sub(set_rank + 1).filter(|&k| k <= elements) else {
        return Vec::new();
    };
    let mut table = Vec::new();
    let mut combination: Vec<usize> = (0..k).collect();
    for _ in 0..MAX_COMBINATIONS {
        let row = gear_ratio(topo, String::new(), &combination);
        if row.dof == 1 {
            table.push(GearRatio {
                name: row.elements.join(" "),
                ..row
            });
        }
        if !next_combination(&mut combination, elements) {
            break;
        }
    }
    table.sort_by(|a, b| match (a.ratio, b.ratio) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });
    table
}

/// Errors for gears of the shift matrix that leave other than one degree of
/// freedom, one per gear, at the gear's span:
/// ``gear `2` leaves 2 degrees of freedom (expected 1) with FC1 FC4 engaged``,
/// ``gear `X` locks the transmission: 0 degrees of freedom (expected 1) with … engaged``.
pub fn gear_diagnostics(topo: &Topology) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for gear in &topo.gears {
        let kin = kinematics(topo, &gear.elements);
        if kin.dof == 1 {
            continue;
        }
        let names = element_names(topo, &sanitize(topo, &gear.elements));
        let engaged = if names.is_empty() {
            "no shift element engaged".to_string()
        } else {
            format!("{} engaged", names.join(" "))
        };
        let message = if kin.dof == 0 {
            format!(
                "gear `{}` locks the transmission: 0 degrees of freedom (expected 1) with {engaged}",
                gear.name
            )
        } else {
            format!(
                "gear `{}` leaves {} degrees of freedom (expected 1) with {engaged}",
                gear.name, kin.dof
            )
        };
        out.push(Diagnostic::new(gear.span, message));
    }
    out
}
