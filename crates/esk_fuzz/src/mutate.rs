//! A small in-process mutator for the test suite's minute of fuzzing (AFL++ does the real
//! campaign): bit flips, byte sets to boundary values, inserts, deletes, block copies, splices
//! with another seed, and numbers in text turned into extreme ones.

/// Deterministic mutations from a seed.
#[derive(Debug, Clone)]
pub struct Mutator(u64);

impl Mutator {
    /// A mutator whose choices follow from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x9e37_79b9_7f4a_7c15)
    }

    fn next(&mut self) -> u64 {
        // SplitMix64.
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A number in `0..n` (0 when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 { 0 } else { (self.next() % n as u64) as usize }
    }

    /// Applies one to eight mutations to `input`; `other` is a second seed to splice from.
    pub fn mutate(&mut self, input: &mut Vec<u8>, other: &[u8]) {
        for _ in 0..1 + self.below(8) {
            let len = input.len();
            match self.below(8) {
                0 if len > 0 => {
                    let at = self.below(len);
                    input[at] ^= 1 << self.below(8);
                }
                1 if len > 0 => {
                    let at = self.below(len);
                    input[at] = [0, 0xff, 0x7f, 0x80, b'0', b'9', b'-', b'"'][self.below(8)];
                }
                2 => {
                    let at = self.below(len + 1);
                    input.insert(at, self.below(256) as u8);
                }
                3 if len > 0 => {
                    let at = self.below(len);
                    let n = 1 + self.below((len - at).min(64));
                    input.drain(at..at + n);
                }
                4 if len > 1 => {
                    let from = self.below(len);
                    let n = 1 + self.below((len - from).min(256));
                    let block = input[from..from + n].to_vec();
                    let at = self.below(len + 1);
                    input.splice(at..at, block);
                }
                5 if !other.is_empty() => {
                    let cut = self.below(len + 1);
                    let from = self.below(other.len());
                    input.truncate(cut);
                    input.extend_from_slice(&other[from..]);
                }
                6 => self.extreme_number(input),
                _ if len > 0 => input.truncate(self.below(len)),
                _ => input.push(self.below(256) as u8),
            }
        }
    }

    /// Replaces a run of digits with a huge, negative, fractional or non-finite number.
    fn extreme_number(&mut self, input: &mut Vec<u8>) {
        let starts: Vec<usize> = (0..input.len())
            .filter(|&i| input[i].is_ascii_digit() && (i == 0 || !input[i - 1].is_ascii_digit()))
            .collect();
        if starts.is_empty() {
            return;
        }
        let start = starts[self.below(starts.len())];
        let end = (start..input.len()).find(|&i| !input[i].is_ascii_digit()).unwrap_or(input.len());
        const EXTREMES: [&[u8]; 8] = [
            b"4294967296",
            b"18446744073709551615",
            b"-1",
            b"0",
            b"1e308",
            b"NaN",
            b"999999999",
            b"0.0000001",
        ];
        let with = EXTREMES[self.below(EXTREMES.len())];
        input.splice(start..end, with.iter().copied());
    }
}
