fn main() {
    for n in [1_000usize, 20_000, 100_000, 1_000_000] {
        let t = std::time::Instant::now();
        let d = fractional::SoeDesign::new(0.5, 1e-9, n).unwrap();
        println!("horizon {n}: {} modes in {:?}", d.modes.len(), t.elapsed());
    }
}
