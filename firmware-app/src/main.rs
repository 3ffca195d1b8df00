//! `irfront`: the on-aircraft processor.
fn main() {
    eprintln!("irfront: not yet implemented");
    std::process::exit(2);
}
