//! The interpreted model (a `.gear` file compiled at run time, no toolchain)
//! and the generated code of the same declaration give the same run: the
//! nine-speed take-off through `orrery::sim::simulate` on both, every
//! sample of every column within 1e-9 of that column's range, and the same
//! events.

use orrery::models::nine_speed_audit::{self, NineSpeedAudit};
use orrery::sim::{Results, Scenario, simulate};

fn take_off<M: orrery::runtime::Model>(model: &M) -> Results {
    let scenario = Scenario::built_in("take-off").expect("built-in scenario");
    simulate(model, &scenario, &mut |_| {}).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn interpreted_and_compiled_nine_speed_take_off_agree_to_1e_9() {
    let compiled = take_off(&NineSpeedAudit::new([0.0; nine_speed_audit::M]));
    let declaration = orrery::compiler::compile_str(orrery::models::NINE_SPEED_SOURCE)
        .expect("the built-in declaration compiles");
    let interpreted = take_off(&declaration.audited().model());
    assert_eq!(
        compiled.columns.iter().map(|c| &c.name).collect::<Vec<_>>(),
        interpreted
            .columns
            .iter()
            .map(|c| &c.name)
            .collect::<Vec<_>>()
    );
    assert_eq!(compiled.len(), interpreted.len());
    assert!(compiled.len() > 2000, "{} samples", compiled.len());
    let mut worst = (0.0f64, String::new());
    for ((c, a), b) in compiled
        .columns
        .iter()
        .zip(&compiled.data)
        .zip(&interpreted.data)
    {
        let lo = a.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        // A constant column is compared relative to its magnitude.
        let range = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            let d = (x - y).abs() / range;
            assert!(
                d <= 1e-9 || (x.is_nan() && y.is_nan()),
                "column `{}` sample {k} (t = {}): compiled {x}, interpreted {y} ({d:.2e} of the range {range})",
                c.name,
                compiled.time()[k]
            );
            if d > worst.0 {
                worst = (d, c.name.clone());
            }
        }
    }
    eprintln!(
        "largest difference: {:.2e} of the range of `{}`",
        worst.0, worst.1
    );
    assert_eq!(compiled.events, interpreted.events);
}
