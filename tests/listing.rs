//! The equation listing of the paper's gearbox: its member section is the
//! paper's system (2), term by term, signs included; the whole listing and the
//! generated code of the small Simpson gearbox are pinned as reviewed
//! snapshots.

use orrery::compiler::compile_str;

/// System (2) of the paper (Dubrovsky et al. 2025), transcribed by hand, with
/// −ΣT_shaft,i written out for the two prop shafts.
const SYSTEM_2: &str = "\
J_in · ω̇_in = T_in + T_a2 − T_FC5 − T_FC6
J_b2 · ω̇_b2 = T_b2 + T_FC1 − T_FC3
J_b1c2 · ω̇_b1c2 = T_b1 + T_c2
J_a1 · ω̇_a1 = T_a1 + T_FC2
J_c1a3 · ω̇_c1a3 = T_c1 + T_a3 + T_FC3
J_b3c4 · ω̇_b3c4 = T_b3 + T_c4 + T_FC4 + T_FC5
J_a4 · ω̇_a4 = T_a4 + T_FC6
J_c3b4 · ω̇_c3b4 = T_c3 + T_b4 − T_shaft_1 − T_shaft_2
";

fn nine_speed_listing() -> String {
    compile_str(orrery::models::NINE_SPEED_SOURCE)
        .expect("the shipped model compiles")
        .listing()
}

#[test]
fn member_section_is_system_2() {
    let listing = nine_speed_listing();
    let section: String = listing
        .lines()
        .skip_while(|l| !l.starts_with("# Member balances"))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(section, SYSTEM_2);
}

#[test]
fn generated_listing_constant_is_the_listing() {
    assert_eq!(orrery::models::nine_speed::LISTING, nine_speed_listing());
}

#[test]
fn nine_speed_listing_snapshot() {
    insta::assert_snapshot!("nine_speed_listing", nine_speed_listing());
}

#[test]
fn simpson_generated_code_snapshot() {
    let compiled = compile_str(orrery::models::SIMPSON_SOURCE).expect("the shipped model compiles");
    let tokens = compiled.generate(&orrery::compiler::CodegenOptions::default());
    let code = orrery::compiler::codegen::format_file(&tokens, "models/simpson.gear")
        .expect("generated code parses");
    insta::assert_snapshot!("simpson_generated_code", code);
}
