//! placeholder
#[test]
fn placeholder() {
    let _ = gearsim::case::parse("", std::path::Path::new("x.toml"));
}
