//! The fuzz targets without instrumentation, under the capped allocator: every input AFL++
//! once failed on (`fuzz/corpus/<target>/`) replays cleanly, and a minute of in-process
//! mutation of the seeds (`ESK_FUZZ_SECONDS` to change it) finds no panic, hang or runaway
//! allocation.

#[path = "../../../support/testdata.rs"]
#[allow(dead_code)] // the data lookup only, not the validator
mod testdata;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use esk_fuzz::{CappedAlloc, HANG_S, Mutator, Target, seeds, watch_input};

#[global_allocator]
static ALLOC: CappedAlloc = CappedAlloc;

/// `bytes` as a Rust byte string, to paste into a corpus file or a test.
fn escaped(bytes: &[u8]) -> String {
    bytes.iter().flat_map(|&b| std::ascii::escape_default(b)).map(char::from).collect()
}

/// Runs one input; a panic or a hang fails with the input printed.
fn run(target: Target, input: &[u8], what: &str) {
    watch_input(input);
    let start = Instant::now();
    let outcome = std::panic::catch_unwind(|| target.run(input));
    let took = start.elapsed().as_secs_f64();
    if outcome.is_err() || took > HANG_S {
        // Kept for `fuzz/corpus/<target>/` once fixed.
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-failures");
        let _ = std::fs::create_dir_all(&dir);
        let _ = std::fs::write(
            dir.join(format!("{}-{}", target.name(), what.replace(' ', "-"))),
            input,
        );
    }
    if let Err(panic) = outcome {
        let why = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_default();
        panic!("{} {what} panicked: {why}\ninput: b\"{}\"", target.name(), escaped(input));
    }
    assert!(
        took <= HANG_S,
        "{} {what} ran {took:.2} s (a hang past {HANG_S} s)\ninput: b\"{}\"",
        target.name(),
        escaped(input)
    );
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus")
}

#[test]
fn every_saved_failure_replays_cleanly() {
    let mut replayed = 0;
    for target in Target::ALL {
        let Ok(entries) = std::fs::read_dir(corpus_dir().join(target.name())) else { continue };
        for entry in entries.flatten() {
            let bytes = std::fs::read(entry.path()).expect("corpus file");
            run(target, &bytes, &entry.file_name().to_string_lossy());
            replayed += 1;
        }
    }
    eprintln!("replayed {replayed} saved inputs");
}

#[test]
fn every_seed_runs_and_some_are_accepted() {
    let Some(data) = testdata::data_dir("every_seed_runs_and_some_are_accepted") else {
        return;
    };
    for target in Target::ALL {
        let seeds = seeds(target, Some(&data));
        let sizes: Vec<String> = seeds.iter().map(|(n, b)| format!("{n} {} B", b.len())).collect();
        eprintln!("{:>8}: {}", target.name(), sizes.join(", "));
        assert!(!seeds.is_empty(), "{}: no seed", target.name());
        // Every seed runs; the whole real files among them are accepted (a `.glb`'s JSON
        // chunk alone lacks its buffer).
        let accepted = seeds.iter().filter(|(_, bytes)| target.run(bytes)).count();
        assert!(accepted > 0, "{}: every seed is refused", target.name());
    }
}

#[test]
fn a_minute_of_in_process_mutation_finds_nothing() {
    let Some(data) = testdata::data_dir("a_minute_of_in_process_mutation_finds_nothing") else {
        return;
    };
    let seconds: f64 =
        std::env::var("ESK_FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(60.0);
    let share = Duration::from_secs_f64(seconds / Target::ALL.len() as f64);
    let mut mutator = Mutator::new(0x5eed);
    for target in Target::ALL {
        let seeds: Vec<Vec<u8>> = seeds(target, Some(&data)).into_iter().map(|(_, b)| b).collect();
        let start = Instant::now();
        let mut runs = 0usize;
        while start.elapsed() < share {
            let mut input = seeds[mutator.below(seeds.len())].clone();
            let other = &seeds[mutator.below(seeds.len())];
            mutator.mutate(&mut input, other);
            run(target, &input, &format!("mutation {runs}"));
            runs += 1;
        }
        let rate = runs as f64 / start.elapsed().as_secs_f64();
        eprintln!("{:>8}: {runs} inputs, {rate:.0}/s", target.name());
    }
}
