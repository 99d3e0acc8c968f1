//! Declarations shared by the front-end tests (`mod frontend_models;`), and a
//! small independent degree-of-freedom count used to make sure the test
//! models are kinematically sound (one DOF in every gear).
#![allow(dead_code)]
// Dense linear algebra on small matrices reads best with index loops.
#![allow(clippy::needless_range_loop)]

use orrery_compiler::topology::Topology;

/// The paper's nine-speed gearbox with its driveline (see
/// `docs/reference/nine-speed.md`).
pub const NINE_SPEED: &str = r#"
/// Nine-speed gearbox of the paper, system (2).
pub model NineSpeed;

// Engineering estimates (see docs/reference/nine-speed.md), kept in one place.
const C_B = 5e5;
const BAR = 1e5;

/// Input shaft = sun a2, engine lumped in.
input member r#in { inertia: 0.30 }
member b2   { inertia: 0.010 }
member b1c2 { inertia: 0.020 }
member a1   { inertia: 0.004 }
member c1a3 { inertia: 0.015 }
member b3c4 { inertia: 0.025 }
member a4   { inertia: 0.005 }
/// Output member.
output member c3b4 { inertia: 0.035 }

gearset EG1: simple { sun: a1,   carrier: b1c2, ring: c1a3, teeth: 46 / 86 }
gearset EG2: simple { sun: r#in, carrier: b2,   ring: b1c2, teeth: 42 / 122, stiffness: C_B }
gearset EG3: simple { sun: c1a3, carrier: b3c4, ring: c3b4, teeth: 47 / 139 }
gearset EG4: simple { sun: a4,   carrier: c3b4, ring: b3c4, teeth: 45 / 91, damping: 120 }

friction paper_steel {
    curve: [0 => 0.100, 0.5 => 0.110, 2 => 0.120, 10 => 0.125, 50 => 0.125, 200 => 0.123, 500 => 0.120],
    sigma0: 5000,
}

brake  FC1 on b2             { friction: paper_steel, plates: 8, radius: 0.09, piston: 0.016, spring: 1500 }
brake  FC2 on a1             { friction: paper_steel, plates: 4, radius: 0.08, piston: 0.010, spring: 1.0 * BAR * 0.010 }
clutch FC3 from b2 to c1a3   { friction: paper_steel, plates: 6, radius: 0.1, piston: 0.012, spring: 1200, valve_lag: 0.03 }
brake  FC4 on b3c4           { friction: paper_steel, plates: 10, radius: 0.12, piston: 0.02, spring: 2000, max_pressure: 18 * BAR }
clutch FC5 from r#in to b3c4 { friction: paper_steel, plates: 6, radius: 0.1, piston: 0.012, spring: 1200, sigma1: 0.5 }
clutch FC6 from r#in to a4   { friction: paper_steel, plates: 6, radius: 0.1, piston: 0.012, spring: 1200 }

engine on r#in {
    torque: [800 => 350, 1000 => 450, 1500 => 620, 2000 => 700, 4500 => 700,
             5000 => 650, 5500 => 600, 6000 => 520, 6500 => 0],
}

shaft shaft_1 from c3b4 to front { stiffness: 1e4, damping: 50, ratio: 3.07 }
shaft shaft_2 from c3b4 to rear  { stiffness: 1e4, damping: 50, ratio: 3.07 }
wheel front { inertia: 3.0, radius: 0.37, rolling: 0.012, tire: { b: 10, c: 1.9, d: 1.0, e: 0.97, v_min: 0.5 } }
wheel rear  { inertia: 3.0, radius: 0.37, rolling: 0.012, tire: { b: 10, c: 1.9, d: 1.0, e: 0.97, v_min: 0.5 } }
vehicle body {
    mass: 3500, wheelbase: 3.3, cg_to_front: 1.6, cg_height: 0.65,
    drag: 0.5 * 1.2 * 0.35 * 2.8, front: front, rear: rear,
}

gears {
    R: FC2 FC3 FC4,
    1: FC1 FC2 FC4,
    2: FC1 FC4 FC6,
    3: FC1 FC2 FC6,
    4: FC1 FC3 FC6,
    5: FC2 FC3 FC6,
    6: FC3 FC5 FC6,
    7: FC2 FC3 FC5,
    8: FC1 FC3 FC5,
    9: FC1 FC2 FC5,
}
"#;

/// A Simpson-type three-speed: two simple sets sharing a sun; the front
/// carrier and the rear ring form the output.
pub const SIMPSON: &str = "
/// Simpson three-speed.
model Simpson;

input member inp { inertia: 0.1 }
member ring1 { inertia: 0.02 }
member sun { inertia: 0.01 }
output member carrier_ring { inertia: 0.05 }
member carrier2 { inertia: 0.03 }

gearset PG1: simple { sun: sun, carrier: carrier_ring, ring: ring1, teeth: 30 / 72 }
gearset PG2: simple { ring: carrier_ring, sun: sun, carrier: carrier2, teeth: 30 / 72 }

friction wet { curve: [0 => 0.12], sigma0: 2000 }

clutch forward from inp to ring1 { friction: wet, plates: 4, radius: 0.08, piston: 0.008, spring: 800 }
clutch direct from inp to sun { friction: wet, plates: 4, radius: 0.08, piston: 0.008, spring: 800 }
brake second on sun { friction: wet, plates: 2, radius: 0.1, piston: 0.01, spring: 1000 }
brake low on carrier2 { friction: wet, plates: 6, radius: 0.1, piston: 0.01, spring: 1000 }

engine on inp { torque: [1000 => 200, 5000 => 250] }
load drag on carrier_ring { viscous: 2.0 }

gears { 1: forward low, 2: forward second, 3: forward direct, R: direct low }
";

/// Kinematic degrees of freedom of the members with the elements of gear
/// `gear` engaged: members minus the rank of the rigid constraints (each gear
/// set's Willis relation, each engaged clutch ω_from = ω_to, each engaged
/// brake ω_to = 0). Independent of the analysis module on purpose.
pub fn dof(topo: &Topology, gear: usize) -> usize {
    let n = topo.members.len();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for set in &topo.gearsets {
        let mut row = vec![0.0; n];
        for (c, &m) in set.discrepancy_coefficients().iter().zip(&set.ports) {
            row[m] += c;
        }
        rows.push(row);
    }
    for &s in &topo.gears[gear].elements {
        let shift = &topo.shift_elements[s];
        let mut row = vec![0.0; n];
        row[shift.to] += 1.0;
        if let Some(from) = shift.from {
            row[from] -= 1.0;
        }
        rows.push(row);
    }
    n - rank(rows, n)
}

fn rank(mut rows: Vec<Vec<f64>>, n: usize) -> usize {
    let mut rank = 0;
    for col in 0..n {
        let Some(pivot) =
            (rank..rows.len()).max_by(|&a, &b| rows[a][col].abs().total_cmp(&rows[b][col].abs()))
        else {
            break;
        };
        if rows[pivot][col].abs() < 1e-9 {
            continue;
        }
        rows.swap(rank, pivot);
        let p = rows[rank].clone();
        for row in rows.iter_mut().skip(rank + 1) {
            let f = row[col] / p[col];
            for (x, y) in row.iter_mut().zip(&p) {
                *x -= f * y;
            }
        }
        rank += 1;
    }
    rank
}

/// Speed ratio ω_input / ω_output of gear `gear` (a one-DOF gear), from the
/// null space of the constraints: fix ω_input = 1 and solve.
pub fn ratio(topo: &Topology, gear: usize) -> f64 {
    let n = topo.members.len();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    for set in &topo.gearsets {
        let mut row = vec![0.0; n];
        for (c, &m) in set.discrepancy_coefficients().iter().zip(&set.ports) {
            row[m] += c;
        }
        rows.push(row);
        rhs.push(0.0);
    }
    for &s in &topo.gears[gear].elements {
        let shift = &topo.shift_elements[s];
        let mut row = vec![0.0; n];
        row[shift.to] += 1.0;
        if let Some(from) = shift.from {
            row[from] -= 1.0;
        }
        rows.push(row);
        rhs.push(0.0);
    }
    let mut row = vec![0.0; n];
    row[topo.input] = 1.0;
    rows.push(row);
    rhs.push(1.0);
    // Least squares via normal equations (the system is consistent).
    let mut a = vec![vec![0.0; n]; n];
    let mut b = vec![0.0; n];
    for (r, &y) in rows.iter().zip(&rhs) {
        for i in 0..n {
            b[i] += r[i] * y;
            for j in 0..n {
                a[i][j] += r[i] * r[j];
            }
        }
    }
    let x = solve(a, b);
    1.0 / x[topo.outputs[0]]
}

fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap_or(col);
        a.swap(col, pivot);
        b.swap(col, pivot);
        for r in col + 1..n {
            let f = a[r][col] / a[col][col];
            for c in col..n {
                a[r][c] -= f * a[col][c];
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// 1-based (line, column) of a span.
pub fn pos(span: proc_macro2::Span) -> (usize, usize) {
    let start = span.start();
    (start.line, start.column + 1)
}

/// 1-based (line, column) of the `nth` (1-based) occurrence of `needle` in
/// `src`, counting only occurrences that do not continue a word (`out` does
/// not match inside `output`). The expected position of an error, computed
/// from the source so the tests stay readable.
pub fn loc(src: &str, needle: &str, nth: usize) -> (usize, usize) {
    let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
    let starts_word = needle.chars().next().is_some_and(|c| word(Some(c)));
    let ends_word = needle.chars().last().is_some_and(|c| word(Some(c)));
    let mut seen = 0;
    for (i, _) in src.match_indices(needle) {
        let before = src[..i].chars().last();
        let after = src[i + needle.len()..].chars().next();
        if (starts_word && word(before)) || (ends_word && word(after)) {
            continue;
        }
        seen += 1;
        if seen == nth {
            let line = src[..i].matches('\n').count() + 1;
            let line_start = src[..i].rfind('\n').map_or(0, |nl| nl + 1);
            let col = src[line_start..i].chars().count() + 1;
            return (line, col);
        }
    }
    panic!("`{needle}` occurs fewer than {nth} times");
}
