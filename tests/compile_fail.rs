//! Every kind of declaration mistake is a compile error pointing at the
//! offending tokens, and a declaration with several mistakes reports all of
//! them — and nothing else: code using the model's module adds no errors
//! after them (`unknown_member.rs`, see `orrery_compiler::placeholder`), and
//! a mistake does not hide independent checks (`unknown_member_and_gear_dof.rs`).
//! The expected compiler output is checked in next to each case
//! (`tests/ui/*.stderr`) and was reviewed by hand.

#[test]
fn declaration_mistakes_are_spanned_compile_errors() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
