//! The `enbeam` command-line interface.
fn main() {
    println!("enbeam {}", env!("CARGO_PKG_VERSION"));
}
