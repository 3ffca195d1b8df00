//! `irfront-sim SCENARIO OUTDIR`: renders a flight-data bundle with known truth.
fn main() {
    eprintln!("irfront-sim: not yet implemented");
    std::process::exit(2);
}
