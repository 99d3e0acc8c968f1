//! Every kind of declaration mistake is a compile error pointing at the
//! offending tokens, and a declaration with several mistakes reports all of
//! them. The expected compiler output is checked in next to each case
//! (`tests/ui/*.stderr`) and was reviewed by hand.

#[test]
fn declaration_mistakes_are_spanned_compile_errors() {
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
