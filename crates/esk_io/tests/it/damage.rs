//! Truncation and byte mutation of real files: a reader must return an error naming a place,
//! with no clause said twice, never panic. Files under 20 kB are cut at every offset, larger
//! ones at 2,000 seeded offsets; then 10,000 seeded mutations of 1–4 bytes each.

/// Deterministic 64-bit LCG.
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

pub fn check<T, E: std::error::Error>(
    name: &str,
    bytes: &[u8],
    parse: impl Fn(&[u8]) -> Result<T, E>,
    names_a_place: impl Fn(&E, &[u8]) -> bool,
) {
    let mut rng = Lcg(7);
    let cuts: Vec<usize> = if bytes.len() < 20_000 {
        (0..bytes.len()).collect()
    } else {
        (0..2000).map(|_| rng.below(bytes.len())).collect()
    };
    for cut in cuts {
        if let Err(error) = parse(&bytes[..cut]) {
            assert!(names_a_place(&error, &bytes[..cut]), "{name} cut at {cut}: {error}");
            crate::messages::assert_each_clause_once(&format!("{name} cut at {cut}"), &error);
        }
    }
    for _ in 0..10_000 {
        let mut mutated = bytes.to_vec();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(mutated.len());
            mutated[at] = rng.below(256) as u8;
        }
        if let Err(error) = parse(&mutated) {
            assert!(names_a_place(&error, &mutated), "{name} mutated: {error}");
            crate::messages::assert_each_clause_once(name, &error);
        }
    }
}
