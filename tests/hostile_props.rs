//! Property test: no mutation of a good file makes reading, key events or cyclification panic,
//! and whatever reads is a valid clip with finite joint positions.
//!
//! A few hundred cases run with the suite; the long run (many thousands of mutated files) is
//! on demand:
//!
//!     cargo test --release --test hostile_props -- --ignored
//!
//! (`PROPTEST_CASES` sets the number of cases; the default long run is 20,000.)

mod common;

use cyclify::cyclify::{Cyclifier, CyclifyOptions};
use cyclify::events::{EventOptions, analyse};
use cyclify::formats::{read_bvh, write_bvh};
use cyclify::kinematics::forward_kinematics;
use proptest::prelude::*;
use std::sync::LazyLock;

static WALKER: LazyLock<String> =
    LazyLock::new(|| write_bvh(&common::Walker { frames: 60, ..Default::default() }.clip()));

/// One change to a file.
#[derive(Clone, Debug)]
enum Mutation {
    /// A byte replaced.
    Byte(usize, u8),
    /// A number replaced by another (an extreme, a non-number).
    Number(usize, String),
    /// A line removed or repeated.
    Line(usize, bool),
    /// The file cut short.
    Cut(usize),
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "0", "-0", "1e38", "-3.4e38", "1e39", "1e308", "1e-45", "4e-320", "nan", "inf", "999999", "1000001",
            "3599999", "3600001", "1e-300", "1e-4", "10", "11", ".", "-", "1e", "0x10", "1,5", "+7", "",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|v| v.to_string()),
        (-1e7f64..1e7).prop_map(|v| format!("{v:.3}")),
    ]
}

fn mutation(len: usize) -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0..len, any::<u8>()).prop_map(|(i, b)| Mutation::Byte(i, b)),
        (0usize..4000, value()).prop_map(|(i, v)| Mutation::Number(i, v)),
        (0usize..200, any::<bool>()).prop_map(|(i, d)| Mutation::Line(i, d)),
        (0..len).prop_map(Mutation::Cut),
    ]
}

fn apply(text: &str, mutations: &[Mutation]) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    for m in mutations {
        match m {
            Mutation::Byte(i, b) => {
                if let Some(x) = bytes.get_mut(*i) {
                    *x = *b;
                }
            }
            Mutation::Number(i, v) => {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let mut k = 0;
                let words: Vec<String> = text
                    .split_inclusive(char::is_whitespace)
                    .map(|w| {
                        let core = w.trim_end();
                        let numeric = core.parse::<f64>().is_ok();
                        if numeric {
                            k += 1;
                            if k - 1 == *i {
                                return format!("{v}{}", &w[core.len()..]);
                            }
                        }
                        w.to_string()
                    })
                    .collect();
                bytes = words.concat().into_bytes();
            }
            Mutation::Line(i, double) => {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let mut lines: Vec<&str> = text.split_inclusive('\n').collect();
                if *i < lines.len() {
                    if *double {
                        lines.insert(*i, lines[*i]);
                    } else {
                        lines.remove(*i);
                    }
                }
                bytes = lines.concat().into_bytes();
            }
            Mutation::Cut(n) => bytes.truncate(*n),
        }
    }
    bytes
}

/// Everything a user's command does with a file, in process: no panic anywhere, and a clip
/// that reads has finite joint positions.
fn exercise(bytes: &[u8]) -> Result<(), TestCaseError> {
    let Ok(file) = read_bvh(bytes) else { return Ok(()) };
    let clip = file.clip;
    let poses = forward_kinematics(&clip);
    prop_assert!(poses.positions().iter().all(|p| p.is_finite()), "non-finite joint positions");
    let options = EventOptions::default();
    if analyse(&clip, &poses, &options).is_err() {
        return Ok(());
    }
    if let Ok(c) = Cyclifier::new(&clip, &options, None) {
        let _ = c.run(&CyclifyOptions::default());
    }
    let _ = write_bvh(&clip);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn no_mutated_file_panics(mutations in prop::collection::vec(mutation(WALKER.len()), 1..4)) {
        exercise(&apply(&WALKER, &mutations))?;
    }
}

/// The long run, on demand (see the module comment).
#[test]
#[ignore]
fn no_mutated_file_panics_long_run() {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(20_000);
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig { cases, ..ProptestConfig::default() });
    runner
        .run(&prop::collection::vec(mutation(WALKER.len()), 1..6), |m| exercise(&apply(&WALKER, &m)))
        .unwrap_or_else(|e| panic!("{e}"));
}
